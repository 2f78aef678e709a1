#!/usr/bin/env bash
# Build another commit of desk_ros beside today's, for `benchmark.py --baseline`:
#   bash bench/baseline.sh REV      ->  prints the install prefix to pass as --baseline
# The commit is checked out as a git worktree under .work/baseline/REV and built with the main
# leg's venv (make build first).
set -euo pipefail
rev=$(git rev-parse --short "${1:?usage: baseline.sh REV}")
root=$(pwd)/.work/baseline/$rev
if [ ! -f "$root/install/desk_ros/.built" ]; then
  rm -rf "$root"
  git worktree add --force --detach "$root/src" "$rev" > /dev/null
  .work/venv/bin/colcon --log-base "$root/log" build --base-paths "$root/src" \
    --build-base "$root/build" --install-base "$root/install" > "$root/colcon.log" 2>&1 \
    || { cat "$root/colcon.log"; exit 1; }
  touch "$root/install/desk_ros/.built"
fi
echo "$root/install/desk_ros"
