# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The offset between annotations and gripper events, read from files: tables, plots, copies.

:func:`check_files` reads DESK folders or bags (with their CSV annotations) and times every
annotated trial against its gripper (:mod:`desk_ros.core.alignment`); :func:`offsets_text`
is its table, :func:`write_offsets` its CSV and one plot per operator. :func:`shift_bag`
writes a bag's annotations moved by an offset, given or estimated, into a copy of the bag or a
CSV, saying in the copy by how much and why; the original is never touched.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Optional

from desk_ros.core.alignment import (
    Marker,
    OffsetCheck,
    OffsetEstimate,
    boundary_offsets,
    check_offsets,
    estimate,
    learn_markers,
    markers_of,
    mis_sync_note,
    moved_segments,
)
from desk_ros.core.inputs import InputMapping
from desk_ros.core.trial import Trial
from desk_ros.core.vocabulary import Vocabulary
from desk_ros.io.annotation_csv import AnnotatedSegment, annotations_text
from desk_ros.io.bag import read_bag, write_annotated_copy
from desk_ros.io.errors import InputError
from desk_ros.io.recordings import input_span, read_recording, recording_annotations
from desk_ros.io.sources import input_mapping, load_data

__all__ = ['Shift', 'check_files', 'offsets_text', 'shift_bag', 'write_offsets']


def check_files(
    paths: list[Path],
    *,
    robot: Optional[str] = None,
    mapping: Optional[InputMapping] = None,
    vocabulary: Optional[Vocabulary] = None,
) -> tuple[OffsetCheck, list[str]]:
    """Read every DESK folder or bag in ``paths``; return their offset check and what was read.

    What was read is one line per path: its trials, how many are annotated, what its reader
    skipped or repaired. The markers are the vocabulary's gripper ends where it gives some,
    else learned from every annotated trial read.
    """
    trials: list[Trial] = []
    read = []
    for path in paths:
        loaded = load_data(path, robot, mapping=mapping, vocabulary=vocabulary)
        trials += loaded.trials
        annotated = sum(1 for t in loaded.trials if t.segments)
        repaired = ', '.join(f'{k} {n}' for k, n in sorted(loaded.report.counts.items()))
        read.append(
            f'{path}: {len(loaded.trials)} trials, {annotated} annotated'
            + ''.join(f'; skipped {note}' for note in loaded.skipped)
            + (f'; the reader counted {repaired}' if repaired else '')
        )
    names = [t.name for t in trials]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f'the same trial read twice: {", ".join(twice)}')
    if not any(t.segments for t in trials):
        raise InputError(f'{", ".join(map(str, paths))}: no annotated trials')
    given = markers_of(dict(vocabulary.gripper_ends)) if vocabulary else ()
    return check_offsets(trials, markers=given or None), read


def _seconds(value: Optional[float]) -> str:
    return f'{value:+.2f}' if value is not None else 'n/a'


def _rows(estimates: list[OffsetEstimate], flagged: set[str]) -> list[str]:
    """One Markdown row per estimate; a flagged one says it is probably mis-synced."""
    return [
        f'| {e.name} | {_seconds(e.offset)} | '
        f'{"n/a" if e.spread is None else f"{e.spread:.2f}"} | {e.boundaries} | {e.missed} | '
        f'{"mis-synced?" if e.name in flagged else ""} |'
        for e in estimates
    ]


def offsets_text(check: OffsetCheck) -> str:
    """Return the check as Markdown: the markers, then per trial and per operator."""
    how = 'learned from these trials' if check.learned else 'given in the vocabulary'
    lines = [
        f'markers ({how}): {", ".join(map(str, check.markers)) or "none"}',
        'offset = gripper event - annotated end, s (negative: the annotation trails the '
        'gripper); MAD = median absolute deviation; missed = boundaries with no event within '
        '2.5 s',
        '',
    ]
    if check.learned:
        lines += [
            '| candidate | boundaries | found | median s | MAD s | marker |',
            '|---|---|---|---|---|---|',
            *(
                f'| {f.marker} | {f.boundaries} | {f.found} | '
                f'{f.median:+.2f} | {f.spread:.2f} | '
                f'{"yes" if f.marker in check.markers else ""} |'
                for f in check.fits
                if f.found
            ),
            '',
        ]
    flagged = {e.name for e, _ in check.mis_synced}
    header = ['| {} | offset s | MAD s | boundaries | missed | |', '|---|---|---|---|---|---|']
    lines += [header[0].format('trial'), header[1], *_rows(check.trials, flagged), '']
    lines += [header[0].format('operator'), header[1], *_rows(check.operators, set()), '']
    lines += [mis_sync_note(trial, operator) for trial, operator in check.mis_synced]
    return '\n'.join(lines).rstrip() + '\n'


def write_offsets(check: OffsetCheck, out: Path) -> list[Path]:
    """Write ``offsets.csv`` and one plot per operator into ``out``; return the files."""
    from desk_ros.io.plots import plot_offsets

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = out / 'offsets.csv'
    lines = ['level,name,subject,offset_s,mad_s,boundaries,missed']
    for level, estimates in (('trial', check.trials), ('operator', check.operators)):
        for e in estimates:
            lines.append(
                ','.join(
                    [level, e.name, e.subject]
                    + ['' if v is None else f'{v:.4f}' for v in (e.offset, e.spread)]
                    + [str(e.boundaries), str(e.missed)]
                )
            )
    table.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    written = [table]
    for operator in check.operators:
        path = out / f'offsets_{operator.subject}.png'
        plot_offsets([e for e in check.trials if e.subject == operator.subject], operator, path)
        written.append(path)
    return written


@dataclass(frozen=True)
class Shift:
    """What ``annotate shift`` did: by how much, on what grounds, and what moved."""

    by: float
    estimated: Optional[OffsetEstimate]  # None: the offset was given
    markers: tuple[Marker, ...]
    segments: int
    clipped: int
    dropped: int

    def provenance(self, source: Path) -> dict[str, object]:
        """Return the record a shifted copy keeps of where its annotations came from."""
        grounds: dict[str, object] = {'given': True}
        if self.estimated is not None:
            grounds = {
                'estimated_from': f'{self.estimated.boundaries} gripper events',
                'mad_s': self.estimated.spread,
                'markers': [str(m) for m in self.markers],
            }
        return {
            'annotations_shifted': {
                'by_s': self.by,
                'from': str(source),
                **grounds,
                'segments_clipped': self.clipped,
                'segments_dropped': self.dropped,
            }
        }

    def note(self) -> str:
        """One line saying by how much and on what grounds."""
        grounds = (
            'as given'
            if self.estimated is None
            else f'estimated from {self.estimated.boundaries} gripper events '
            f'(MAD {self.estimated.spread:.2f} s; {", ".join(map(str, self.markers))})'
        )
        return (
            f'{self.segments} segments shifted by {self.by:+.3f} s, {grounds}; '
            f'{self.clipped} clipped to the recording, {self.dropped} dropped'
        )


def shift_bag(
    bag: Path,
    out: Path,
    *,
    by: Optional[float] = None,
    mapping: Optional[InputMapping] = None,
    vocabulary: Optional[Vocabulary] = None,
) -> Shift:
    """Write ``bag``'s annotations moved by ``by`` s (default: its estimated offset) to ``out``.

    The annotations are the CSV beside the bag, else its /desk/annotations. ``out`` ending in
    ``.csv`` gets a CSV (its first line a comment saying how it was made), else a copy of the
    bag; neither may exist yet. The estimate's markers are the vocabulary's gripper ends, else
    learned from the bag itself.
    """
    bag, out = Path(bag), Path(out)
    if out.exists():
        raise InputError(f'{out}: already exists; remove it or choose another')
    mapping = mapping or input_mapping()
    contents = read_bag(bag, mapping)
    rows = recording_annotations(bag, contents, vocabulary)
    if not rows:
        raise InputError(f'{bag}: no annotations (neither {bag.name}.csv nor /desk/annotations)')
    markers: tuple[Marker, ...] = ()
    found = None
    if by is None:
        trial = read_recording(bag, mapping, subject='S0', trial=bag.name, vocabulary=vocabulary)
        given = markers_of(dict(vocabulary.gripper_ends)) if vocabulary else ()
        markers = given or learn_markers([trial])
        found = estimate(trial.name, trial.subject, boundary_offsets(trial, markers))
        if found.offset is None:
            raise InputError(
                f'{bag}: no annotated end lies within 2.5 s of a gripper event '
                f'({", ".join(map(str, markers)) or "no label ends in a consistent event"}): '
                'give the offset with --by SECONDS'
            )
        by = found.offset
    if not math.isfinite(by):
        raise InputError(f'--by {by}: an offset is a finite number of seconds')
    moved, clipped = moved_segments([r.segment for r in rows], by, input_span(contents, bag))
    kept = [
        AnnotatedSegment(s, r.outcome_given)
        for s, r in zip(moved, rows, strict=True)
        if s is not None
    ]
    shift = Shift(by, found, markers, len(kept), clipped, len(rows) - len(kept))
    if out.suffix == '.csv':
        comment = f'# {bag}: {shift.note()}\n'
        out.write_text(comment + annotations_text(kept), encoding='utf-8')
    else:
        write_annotated_copy(bag, out, kept, provenance=shift.provenance(bag))
    return shift
