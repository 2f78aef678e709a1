# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Print the results table of docs/results.md from the training runs archived under docs/results.

Each archived run is a ``train`` output folder: its ``report.md`` names the data and the command,
its ``results.csv`` holds one row per held-out fold. Every figure is a held-out one: random
80/20 splits as mean ± std over the splits, leave-one-out schemes pooled over the held-out rows
(each fold weighted by its rows). Transfer sweeps have their own curves in their reports and
are left out. ``python bench/results_table.py docs/results`` prints the Markdown that
docs/results.md carries between its ``results-table`` markers (tests/test_docs.py holds them
equal).
"""

from __future__ import annotations

import argparse
from collections import defaultdict
import csv
from pathlib import Path
import re
import statistics
import sys

# the archived runs the table shows, in its order, with what each holds out
RUNS = (
    ('yumi_real', 'YuMi, 29 real trials, 5 operators: the default study'),
    ('yumi_sequence', 'YuMi: sequence-wise, extra trees against MiniRocket'),
    ('taurus_study', 'Taurus II, 4 real trials, 1 operator: a fold is a trial'),
)
CLASSIFIERS = ('extra_trees', 'rf', 'svm', 'mlp', 'minirocket')
PROTOCOLS = ('sequence', 'frame', 'online')


def held_out_figures(results_csv: Path) -> dict[tuple[str, str], dict[str, str]]:
    """Return {(protocol, scheme): {classifier: figure}} of one run's results.csv."""
    folds = defaultdict(list)
    with open(results_csv, newline='', encoding='utf-8') as rows:
        for row in csv.DictReader(rows):
            if row['scheme'].startswith(('transfer', 'target only')):
                continue
            key = (row['protocol'], row['scheme'], row['classifier'])
            folds[key].append((float(row['accuracy']), int(row['n_test'])))
    figures = defaultdict(dict)
    for (protocol, scheme, classifier), scored in folds.items():
        accuracies = [a for a, _ in scored]
        if scheme.startswith('random'):
            spread = statistics.pstdev(accuracies)
            figure = f'{100 * statistics.mean(accuracies):.1f} ± {100 * spread:.1f}'
        else:
            pooled = sum(a * n for a, n in scored) / sum(n for _, n in scored)
            figure = f'{100 * pooled:.1f}'
        figures[protocol, scheme][classifier] = figure
    return figures


def provenance(report: Path) -> tuple[str, str]:
    """Return the data line and the command of a run's report.md."""
    text = report.read_text(encoding='utf-8')
    data = re.search(r'^- data: (.*)$', text, re.MULTILINE)
    command = re.search(r'^- command: `([^`]*)`', text, re.MULTILINE)
    return (data.group(1) if data else '?', command.group(1) if command else '?')


def table(results: Path) -> str:
    """Return the Markdown of the results table and the runs it rests on."""
    lines = [
        '| run | protocol, scheme | ' + ' | '.join(CLASSIFIERS) + ' |',
        '|---|---|' + '---|' * len(CLASSIFIERS),
    ]
    sources = []
    for number, (folder, title) in enumerate(RUNS, 1):
        figures = held_out_figures(results / folder / 'results.csv')
        order = sorted(figures, key=lambda k: (PROTOCOLS.index(k[0]), k[1]))
        for protocol, scheme in order:
            cells = [figures[protocol, scheme].get(c, '–') for c in CLASSIFIERS]
            lines.append(f'| {number} | {protocol}, {scheme} | ' + ' | '.join(cells) + ' |')
        data, command = provenance(results / folder / 'report.md')
        sources.append(f'{number}. {title} (`docs/results/{folder}`): {data}; `{command}`')
    return '\n'.join(lines + [''] + sources) + '\n'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('results', type=Path, help='the archive folder (docs/results)')
    args = parser.parse_args(argv)
    sys.stdout.write(table(args.results))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
