# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""How training's cost grows with the data: wall time, peak memory and rows against trials.

Writes seeded synthetic YuMi recordings of a fixed number of operators and a growing number of
trials each (SYNTHETIC: the generator's kinematics, not a robot's), runs the same ``train``
command on each, and prints one row per size: trials, rows built, wall time, peak RSS of the
whole process tree (``train`` and every worker it starts, summed, sampled every 0.2 s) and of
``train``'s own process, and last the growth exponent of each figure (the slope of log figure
on log trials, least squares); then each run's seconds per stage of ``train``'s, read from its
progress lines. The real YuMi trials run beside them for reference (not in the fit).

    python bench/scale.py --trials 3 10 30 --protocols online       # 30, 100, 300 trials
    python bench/scale.py --trials 3 10 30 --protocols all --jobs 2  # the full default study
    python bench/scale.py --trials --evaluate 10                     # evaluate of 100 bags

``--baseline PREFIX`` (another commit's install: ``bash bench/baseline.sh REV`` prints it): every
``train`` run runs on the baseline too, in turn on the same data, and a last table sets the two
side by side (time and memory ratios; which result rows differ, timing columns left out, each
printed).

``--evaluate N``: ``convert`` the synthetic recordings of N trials per operator to bags and
time ``evaluate BAGS --mode offline`` with the shipped YuMi model, ``--jobs 1`` and the given
``--jobs`` side by side (each bag's figures identical between the two, checked).

Needs the installed package (``make build``; the commands as ``ros2 run`` would start them).
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass
import json
import os
from pathlib import Path
import re
import subprocess
import sys
import time
from typing import NamedTuple, Optional

from benchmark import install_env  # bench/, beside this script
import numpy as np
import psutil

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DESK = ROOT.parent / 'shared' / 'desk' / 'yumi'


@dataclass(frozen=True)
class Run:
    """One timed command: what it read, what it built, what it cost."""

    name: str
    trials: int
    rows: int
    seconds: float
    peak_mb: float  # the process tree's
    parent_mb: float  # train's own process (what it keeps between stages)
    stages: dict[str, float]  # seconds of each stage of train's, from its progress lines
    out: Path  # where it wrote its results
    code: str  # 'today' or 'baseline' (another commit's install)


def tree_rss(process: psutil.Process) -> int:
    """Return the resident memory of ``process`` and all its descendants, bytes."""
    total = 0
    for p in [process, *process.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.NoSuchProcess:
            pass
    return total


class Timed(NamedTuple):
    """What one command cost."""

    seconds: float  # wall
    peak_mb: float  # peak RSS of its process tree
    own_mb: float  # peak RSS of its own process
    own_cpu_s: float  # user + system CPU s of its own process (not its workers'), last sampled


def timed(command: list[str], log: Path, *, prefix: Path) -> Timed:
    """Run ``command`` of the install at ``prefix`` (its own modules, not the environment's)."""
    started = time.monotonic()
    with log.open('w') as out:
        env = {**os.environ, **install_env(prefix)}
        child = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, env=env)
        process, peak, own, cpu = psutil.Process(child.pid), 0, 0, 0.0
        while child.poll() is None:
            try:
                own = max(own, process.memory_info().rss)
                peak = max(peak, tree_rss(process))
                times = process.cpu_times()
                cpu = times.user + times.system
            except psutil.NoSuchProcess:
                break
            time.sleep(0.2)
    seconds = time.monotonic() - started
    if child.returncode != 0:
        sys.exit(f'{" ".join(command)} failed ({child.returncode}); see {log}')
    return Timed(seconds, peak / 1e6, own / 1e6, cpu)


def rows_built(out: Path) -> int:
    """Return the rows of the largest row kind a run built (train + test of one fold).

    A run without leave-one-subject-out rows (``--protocols sequence-nested``) built a row per
    segment: the report's count.
    """
    by_kind: dict[str, int] = {}
    with (out / 'results.csv').open() as f:
        for row in csv.DictReader(f):
            if row['scheme'] == 'loso':
                n = int(row['n_train']) + int(row['n_test'])
                by_kind[row['protocol']] = max(by_kind.get(row['protocol'], 0), n)
    if by_kind:
        return max(by_kind.values())
    found = re.search(r', (\d+) segments,', (out / 'report.md').read_text())
    return int(found.group(1)) if found else 0


# a progress line: "experiments [ 81/1225]   50.9s online rf"
PROGRESS = re.compile(r'^experiments \[\s*\d+/\d+\]\s+([\d.]+)s\s+(.*)$')


def stage_of(label: str) -> str:
    """Return the stage a progress label belongs to (its leading words)."""
    words = label.split()
    if not words:
        return 'other'
    if words[0] in ('sequence', 'frame', 'online'):
        return 'sequence-wise nested' if words[1:2] == ['nested'] else 'folds and splits'
    return words[0]


def stage_seconds(log: Path) -> dict[str, float]:
    """Return the seconds of each stage of a ``train`` log, in the order they ran."""
    ends: dict[str, float] = {}
    for line in log.read_text(errors='replace').splitlines():
        found = PROGRESS.match(line.split('\r')[-1])
        if found:
            ends[stage_of(found.group(2))] = float(found.group(1))
    seconds, before = {}, 0.0
    for stage, end in ends.items():
        seconds[stage], before = end - before, end
    return seconds


def stage_table(stages: dict[str, dict[str, float]]) -> list[str]:
    """Return markdown lines: a row per stage, a column per run (``stages``: run -> seconds)."""
    names = list(dict.fromkeys(s for by_stage in stages.values() for s in by_stage))
    lines = ['| stage | ' + ' | '.join(f'{run}, s' for run in stages) + ' |']
    lines.append('|---|' + '---|' * len(stages))
    for name in names:
        cells = [f'{by_stage.get(name, 0.0):.0f}' for by_stage in stages.values()]
        lines.append(f'| {name} | ' + ' | '.join(cells) + ' |')
    return lines


def trials_read(report: Path) -> int:
    """Return how many annotated trials a run's report says it read."""
    found = re.search(r'\(\w+, (\d+) trials,', report.read_text())
    return int(found.group(1)) if found else 0


def train_run(
    name: str, data: Path, bin_dir: Path, *, options: list[str], out: Path, code: str
) -> Run:
    """Time ``train`` of ``bin_dir`` (``code``: today's or the baseline) on ``data``."""
    command = [str(bin_dir / 'train'), '--data', str(data), '--out', str(out), *options]
    out.mkdir(parents=True, exist_ok=True)
    seconds, peak, own, _ = timed(command, out / 'train.log', prefix=bin_dir.parents[1])
    trials = trials_read(out / 'report.md')
    stages = stage_seconds(out / 'train.log')
    return Run(name, trials, rows_built(out), seconds, peak, own, stages, out, code)


# the report's columns of how long something took (not what it found): left out of comparisons
TIMING_COLUMNS = ('fit and predict, s',)


def result_rows(out: Path) -> list[str]:
    """Return what a run found: its results.csv lines and its report's table rows.

    The report's timing columns (:data:`TIMING_COLUMNS`) are left out.
    """
    rows: list[str] = []
    timing: set[int] = set()  # the current table's timing columns
    previous = ''
    for line in (out / 'report.md').read_text().splitlines():
        if not line.startswith('|'):
            previous = line
            continue
        cells = line.split('|')
        if not previous.startswith('|'):  # a table's header
            timing = {i for i, cell in enumerate(cells) if cell.strip() in TIMING_COLUMNS}
        rows.append('|'.join(c for i, c in enumerate(cells) if i not in timing))
        previous = line
    return [*(out / 'results.csv').read_text().splitlines(), *rows]


def versus(pairs: list[tuple[Run, Run]]) -> list[str]:
    """Return markdown lines: each run beside its baseline's, then the result rows that differ."""
    lines = [
        '| data | trials | wall, s | baseline, s | ratio | peak RSS, MB | baseline, MB | ratio '
        '| parent, MB | baseline, MB | ratio | result rows differing |',
        '|---|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    differing = []
    for today, base in pairs:
        ours, theirs = result_rows(today.out), result_rows(base.out)
        changed = [(b, t) for b, t in zip(theirs, ours, strict=True) if b != t]
        n = len(changed) + abs(len(ours) - len(theirs))
        lines.append(
            f'| {today.name} | {today.trials} | {today.seconds:.1f} | {base.seconds:.1f} | '
            f'{today.seconds / base.seconds:.2f} | {today.peak_mb:.0f} | {base.peak_mb:.0f} | '
            f'{today.peak_mb / base.peak_mb:.2f} | {today.parent_mb:.0f} | {base.parent_mb:.0f} | '
            f'{today.parent_mb / base.parent_mb:.2f} | {n} of {len(theirs)} |'
        )
        for b, t in changed:
            differing += [
                f'{run_label(today)}, baseline: {b}',
                f'{run_label(today)}, today:    {t}',
            ]
    return [*lines, *([''] + differing if differing else [])]


def run_label(run: Run) -> str:
    """Return a run's name in the progress lines and the stage table."""
    label = f'{run.trials} trials' if run.name.startswith('synthetic') else run.name
    return label if run.code == 'today' else f'{label} ({run.code})'


def exponent(runs: list[Run], figure: str) -> float:
    """Return the least-squares slope of log ``figure`` on log trials."""
    x = np.log([r.trials for r in runs])
    y = np.log([getattr(r, figure) for r in runs])
    return float(np.polyfit(x, y, 1)[0])


def table(runs: list[Run], every: list[Run]) -> list[str]:
    """Return the cost table of ``every`` run and the exponents of the synthetic ``runs``."""
    lines = ['| data | trials | rows | wall, s | peak RSS, MB | parent, MB |']
    lines.append('|---|---|---|---|---|---|')
    for r in every:
        lines.append(
            f'| {r.name} | {r.trials} | {r.rows} | {r.seconds:.1f} | {r.peak_mb:.0f} | '
            f'{r.parent_mb:.0f} |'
        )
    if len(runs) > 1:
        figures = ('rows', 'seconds', 'peak_mb', 'parent_mb')
        slopes = ' | '.join(f'{exponent(runs, f):.2f}' for f in figures)
        lines.append(f'| growth exponent (synthetic) | 1 | {slopes} |')
    return lines


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--subjects', type=int, default=10, help='synthetic operators')
    parser.add_argument(
        '--trials',
        type=int,
        nargs='*',
        default=[3, 10, 30],
        help='synthetic trials per operator of each train run (none: no train run)',
    )
    parser.add_argument(
        '--protocols',
        nargs='+',
        default=['online'],
        help="train's --protocols ('all': the full default study)",
    )
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--desk', type=Path, default=DEFAULT_DESK, help='real YuMi folder')
    parser.add_argument('--out', type=Path, default=ROOT / 'reports' / 'bench' / 'scale')
    parser.add_argument('--prefix', type=Path, help='install prefix (default: the ament index)')
    parser.add_argument(
        '--baseline',
        type=Path,
        metavar='PREFIX',
        help="another commit's install (bash bench/baseline.sh REV): each train run on it too",
    )
    parser.add_argument(
        '--evaluate', type=int, metavar='N', help='also evaluate N trials per operator as bags'
    )
    args = parser.parse_args(argv)
    if args.prefix is None:
        from ament_index_python.packages import get_package_prefix

        args.prefix = Path(get_package_prefix('desk_ros'))
    bin_dir = args.prefix / 'lib' / 'desk_ros'
    codes = {'today': bin_dir}
    if args.baseline:
        codes['baseline'] = args.baseline / 'lib' / 'desk_ros'
    work = {code: args.out if code == 'today' else args.out / code for code in codes}
    protocols = [] if args.protocols == ['all'] else ['--protocols', *args.protocols]
    options = [*protocols, '--jobs', str(args.jobs)]
    print(f'train {" ".join(options)}; {os.cpu_count()} cores', flush=True)
    runs: dict[str, list[Run]] = {code: [] for code in codes}  # the synthetic sizes, by code
    references: dict[str, list[Run]] = {code: [] for code in codes}  # the real trials, by code
    for per_subject in args.trials:
        n = args.subjects * per_subject
        data = synthetic(args.out, args.subjects, per_subject, bin_dir=bin_dir)
        for code, code_bin in codes.items():  # in turn, on the same data
            name, out = f'synthetic, {args.subjects} operators', work[code] / f'train_{n}'
            run = train_run(name, data, code_bin, options=options, out=out, code=code)
            print(f'{run_label(run)}: {run.seconds:.1f} s, {run.peak_mb:.0f} MB', flush=True)
            runs[code].append(run)
    if args.trials and args.desk.is_dir():
        for code, code_bin in codes.items():
            out = work[code] / 'train_real'
            run = train_run('real YuMi', args.desk, code_bin, options=options, out=out, code=code)
            references[code].append(run)
    if args.trials:
        every = {code: [*runs[code], *references[code]] for code in codes}
        for code in codes:
            print(f'{code}:\n' + '\n'.join(table(runs[code], every[code])) + '\n')
        print('\n'.join(stage_table({run_label(r): r.stages for c in codes for r in every[c]})))
        if args.baseline:
            print(
                '\n' + '\n'.join(versus(list(zip(every['today'], every['baseline'], strict=True))))
            )
    if args.evaluate:
        data = synthetic(args.out, args.subjects, args.evaluate, bin_dir=bin_dir)
        print('\n'.join(evaluate_runs(data, args.out, jobs=args.jobs, bin_dir=bin_dir)))
    return 0


def synthetic(out: Path, subjects: int, per_subject: int, *, bin_dir: Path) -> Path:
    """Return a folder of seeded synthetic YuMi recordings (written unless there already)."""
    data = out / 'data' / f'{subjects * per_subject}_trials'
    if not (data / 'yumi').is_dir():
        subprocess.run(
            [str(bin_dir / 'generate'), '--out', str(data), '--robots', 'yumi']
            + ['--subjects', str(subjects), '--trials', str(per_subject), '--seed', '0'],
            check=True,
            capture_output=True,
        )
    return data / 'yumi'


def evaluate_runs(data: Path, out: Path, *, jobs: int, bin_dir: Path) -> list[str]:
    """Time ``evaluate --mode offline`` of every trial of ``data`` as a bag; markdown lines."""
    bags = out / 'data' / f'{data.parent.name}_bags'
    if not bags.is_dir():
        subprocess.run(
            [str(bin_dir / 'convert'), str(data), str(bags)], check=True, capture_output=True
        )
    every = sorted(p.parent for p in bags.glob('*/metadata.yaml'))
    lines = [
        f'evaluate of {len(every)} bags (SYNTHETIC), offline, the shipped YuMi model',
        '| jobs | wall, s | s per bag | peak RSS, MB |',
        '|---|---|---|---|',
    ]
    figures = {}
    for n in sorted({1, jobs}):
        report = out / f'evaluate_{len(every)}_jobs_{n}'
        command = [str(bin_dir / 'evaluate'), *map(str, every), '--mode', 'offline']
        seconds, peak, _, _ = timed(
            [*command, '--jobs', str(n), '--out', str(report)],
            report.with_suffix('.log'),
            prefix=bin_dir.parents[1],
        )
        evaluated = json.loads((report / 'evaluation.json').read_text())
        for bag in evaluated:
            bag.pop('offline_real_time_factor', None)  # how fast it ran, not what it scored
        figures[n] = evaluated
        lines.append(f'| {n} | {seconds:.1f} | {seconds / len(every):.2f} | {peak:.0f} |')
    same = all(figures[n] == figures[1] for n in figures)
    lines.append(f'every bag scored alike at each --jobs: {"yes" if same else "NO"}')
    return lines


if __name__ == '__main__':
    sys.exit(main())
