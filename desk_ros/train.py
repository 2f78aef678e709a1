# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros train``: the study's experiments, a report, and the online model.

With no ``--data`` it runs on synthetic YuMi-like recordings it writes
itself (the embedded default); point ``--data`` at ``../shared/desk/yumi``
for the real files, or at a folder of a lab's own bags (one sub-folder per
operator, annotations as ``<bag>.csv`` beside each bag or written into it by
``annotate``), their topics mapped by ``--robot`` or ``--topic``. The options
are :mod:`desk_ros.train_options`; the run is :func:`desk_ros.study.run.train`.
"""

from __future__ import annotations

import sys
from typing import Optional

from desk_ros.errors import DONE, NOT_DONE, DeskError
from desk_ros.io.stopping import stops_cleanly
from desk_ros.train_options import parse_args


@stops_cleanly('train')
def main(argv: Optional[list[str]] = None) -> int:
    """Entry point of the ``train`` executable."""
    config = parse_args(argv)  # plain data: ``--help`` and a bad option import no study
    from desk_ros.study.run import train  # scikit-learn and joblib, once there is a run

    try:
        report = train(config).report
    except DeskError as exc:
        print(f'train: {exc}', file=sys.stderr)
        return NOT_DONE
    print(f'report: {report}')
    print(report.read_text(encoding='utf-8'))
    return DONE


if __name__ == '__main__':
    sys.exit(main())
