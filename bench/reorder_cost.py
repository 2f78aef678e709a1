# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What the reorder allowance costs: the installed node with ``reorder_allowance`` 0 and 5 ms.

The benchmark's end-to-end run (``bench/drive.py``: synthetic motion, not DESK data, every
input stamped alike at each tick, the reference arm's pose sent first) at 1 kHz per topic
(``trigger: rate`` at 100 Hz) and 100 Hz (``trigger: reference``), the two allowances in turn
each round. Prints each run, then the medians per case: node CPU, label latency, and how many
samples came late (``late_*``: what the allowance is for).

    python bench/reorder_cost.py --rounds 2 --seconds 20
"""

from __future__ import annotations

import argparse
import statistics

from benchmark import end_to_end  # bench/, beside this script

from desk_ros.core.model import default_model_path

CASES = ((1000.0, {'trigger': 'rate', 'rate_hz': 100.0}), (100.0, {}))
ALLOWANCES = (0.0, 0.005)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=2)
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--domain-id', type=int, default=77)
    args = parser.parse_args()
    runs: dict[tuple[float, float], list[dict]] = {}
    for rate, parameters in CASES:
        for _ in range(args.rounds):
            for allowance in ALLOWANCES:
                rows: list[dict] = []
                end_to_end(
                    default_model_path(),
                    rate,
                    args.seconds,
                    dict(parameters, reorder_allowance=allowance),
                    args.domain_id,
                    rows,
                )
                row = rows[-1]
                runs.setdefault((rate, allowance), []).append(row)
                print(
                    f'{rate:g} Hz, allowance {allowance:g} s: CPU {row["node_cpu_cores"]:.3f} '
                    f'core, label p50 {row["p50_ms"]:.2f} ms, p99 {row["p99_ms"]:.2f} ms, '
                    f'late {row["late_samples"]}',
                    flush=True,
                )
    print('\nmedians')
    for (rate, allowance), rows in runs.items():
        median = {k: statistics.median(r[k] for r in rows) for k in ('node_cpu_cores', 'p50_ms')}
        print(
            f'{rate:g} Hz, allowance {allowance:g} s ({len(rows)} runs): CPU '
            f'{median["node_cpu_cores"]:.3f} core, label p50 {median["p50_ms"]:.2f} ms, p99 '
            f'{statistics.median(r["p99_ms"] for r in rows):.2f} ms, late '
            f'{[r["late_samples"] for r in rows]}'
        )
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
