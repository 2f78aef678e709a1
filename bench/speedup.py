# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Parallel speed-up of the default study: ``--jobs 1`` against two workers, same results.

Runs the same ``train`` command (every default protocol, by default on the real YuMi trials)
in turn with ``--jobs 1``, ``--jobs 2`` (loky) and ``--jobs 2 --backend dask`` on a
``distributed.LocalCluster`` of two single-threaded worker processes that this script starts
(its start is not timed; ``train`` reaches it through ``DASK_SCHEDULER_ADDRESS``). Prints one
row per setting: wall time, speed-up over ``--jobs 1``, the CPU seconds of ``train``'s own
process (what it does beside its workers: on two cores, time they do not have), peak RSS of
the process tree (the Dask workers are not ``train``'s children and are not in it), and
whether ``results.csv`` is byte for byte the one of ``--jobs 1``; then where the time went,
stage by stage, from the runs' progress lines.

    python bench/speedup.py                       # the 29 real YuMi trials (about 45 min)
    python bench/speedup.py --data DIR --settings 1 2
    python bench/speedup.py --worker-profile on   # Dask's default: sample every worker's stack
    python bench/speedup.py --settings 1 2 --baseline $(bash bench/baseline.sh REV)

``--baseline PREFIX``: another commit's install (``bench/baseline.sh``) runs every setting too,
in turn with this one (baseline, then this, setting by setting), so that both meet the same
machine; each install's speed-up is over its own first setting, and its ``results.csv`` is
compared with its own first.

The cluster's workers run with Dask's statistical profiler off by default
(``distributed.worker.profile.enabled``): it samples each worker's threads every 10 ms, which
costs CPU-bound fits a few per cent, and a training run does not read its profiles.

Needs the installed package (``make build``) and, for the dask row, ``distributed``.
"""

from __future__ import annotations

import argparse
from contextlib import ExitStack, contextmanager
import os
from pathlib import Path
from typing import Iterator, Optional

from scale import DEFAULT_DESK, ROOT, Timed, stage_seconds, stage_table, timed  # bench/

SETTINGS = {
    '1': ['--jobs', '1'],
    '2': ['--jobs', '2'],
    'dask': ['--jobs', '2', '--backend', 'dask'],
}
# own CPU: train's own process, which reads, builds rows and hands work on (not its workers')
HEADER = (
    '| --jobs | install | wall, s | speed-up | own CPU, s | peak RSS, MB | same results.csv |\n'
    '|---|---|---|---|---|---|---|'
)


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--data', type=Path, default=DEFAULT_DESK)
    parser.add_argument('--settings', nargs='+', choices=list(SETTINGS), default=list(SETTINGS))
    parser.add_argument('--out', type=Path, default=ROOT / 'reports' / 'bench' / 'speedup')
    parser.add_argument('--prefix', type=Path, help='install prefix (default: the ament index)')
    parser.add_argument(
        '--worker-profile',
        choices=('on', 'off'),
        default='off',
        help="the Dask workers' statistical profiler (default: off)",
    )
    parser.add_argument('train_options', nargs='*', help="more options of train's, after --")
    parser.add_argument(
        '--baseline', type=Path, help="another commit's install prefix, run in turn with this one"
    )
    args = parser.parse_args(argv)
    if args.prefix is None:
        from ament_index_python.packages import get_package_prefix

        args.prefix = Path(get_package_prefix('desk_ros'))
    beside = args.baseline is not None
    installs = {'baseline': args.baseline} if beside else {}
    installs['this'] = args.prefix
    print(f'train --data {args.data} {" ".join(args.train_options)}; {os.cpu_count()} cores')
    if 'dask' in args.settings:
        print(f'Dask workers: 2 processes of 1 thread, profiler {args.worker_profile}')
    print(HEADER)
    rows, stages, first = [], {}, {}
    for setting in args.settings:
        for install, prefix in installs.items():
            name = f'{setting} {install}' if beside else setting
            out = (args.out / install if beside else args.out) / f'jobs_{setting}'
            cost = run_setting(setting, prefix, out, args)
            results = (out / 'results.csv').read_bytes()
            base = first.setdefault(install, (cost.seconds, results))
            same = 'yes' if results == base[1] else 'NO'
            rows.append(
                f'| {setting} | {install} | {cost.seconds:.1f} | {base[0] / cost.seconds:.2f} | '
                f'{cost.own_cpu_s:.0f} | {cost.peak_mb:.0f} | {same} |'
            )
            stages[name] = stage_seconds(out / 'train.log')
            print(rows[-1], flush=True)  # each as it comes: a later setting may fail
    print("\nspeed-up: over the same install's first setting")
    print(HEADER)
    print('\n'.join(rows))
    print('\n' + '\n'.join(stage_table(stages)))
    return 0


def run_setting(setting: str, prefix: Path, out: Path, args: argparse.Namespace) -> Timed:
    """Run ``train`` of the install at ``prefix`` with ``setting`` into ``out``; its cost."""
    train = prefix / 'lib' / 'desk_ros' / 'train'
    out.mkdir(parents=True, exist_ok=True)
    command = [str(train), '--data', str(args.data), '--out', str(out)]
    with ExitStack() as stack:
        if setting == 'dask':
            os.environ['DASK_SCHEDULER_ADDRESS'] = stack.enter_context(
                local_cluster(profile=args.worker_profile == 'on')
            )
            stack.callback(os.environ.pop, 'DASK_SCHEDULER_ADDRESS')
        return timed(
            [*command, *SETTINGS[setting], *args.train_options], out / 'train.log', prefix=prefix
        )


@contextmanager
def local_cluster(*, profile: bool) -> Iterator[str]:
    """Yield the scheduler address of a LocalCluster of two single-threaded worker processes.

    ``profile``: the workers sample their stacks (Dask's default). The workers run this
    interpreter's environment (its ``desk_ros``), not ``--prefix``'s.
    """
    import dask
    from distributed import LocalCluster

    with (
        dask.config.set({'distributed.worker.profile.enabled': profile}),
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as local,
    ):
        yield local.scheduler_address


if __name__ == '__main__':
    raise SystemExit(main())
