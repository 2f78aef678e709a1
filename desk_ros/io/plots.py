# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Figures shared by the training report and replay evaluation (matplotlib, loaded to draw)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from desk_ros.core.scoring import confusion_matrix

__all__ = ['class_colours', 'plot_confusion_matrix', 'plot_offsets', 'plot_timeline']


def plot_confusion_matrix(
    y_true: np.ndarray, y_pred: np.ndarray, *, classes: tuple[str, ...], title: str, path: Path
) -> None:
    """Row-normalised confusion matrix of class indices into ``classes``, as a PNG."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    matrix = confusion_matrix(y_true, y_pred, len(classes)).astype(float)
    matrix /= np.maximum(matrix.sum(axis=1, keepdims=True), 1)
    side = max(4.4, 0.6 * len(classes) + 1)
    fig, ax = plt.subplots(figsize=(side + 0.6, side))
    ax.imshow(matrix, cmap='Blues', vmin=0, vmax=1)
    for i in range(len(classes)):
        for j in range(len(classes)):
            ax.text(
                j,
                i,
                f'{matrix[i, j]:.2f}',
                ha='center',
                va='center',
                fontsize=7,
                color='white' if matrix[i, j] > 0.5 else 'black',
            )
    ax.set_xticks(range(len(classes)), classes)
    ax.set_yticks(range(len(classes)), classes)
    ax.set_xlabel('predicted')
    ax.set_ylabel('annotated')
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def class_colours(n: int) -> list:
    """Return one colour per class, the same in every figure (tab10, then tab20)."""
    import matplotlib

    cmap = matplotlib.colormaps['tab10' if n <= 10 else 'tab20']
    return [cmap(i % cmap.N) for i in range(n)]


def plot_timeline(
    classes: tuple[str, ...],
    ribbons: list[tuple[str, np.ndarray, np.ndarray]],
    *,
    title: str,
    path: Path,
    confidence: Optional[tuple[np.ndarray, np.ndarray]] = None,
    starts: Sequence[float] = (),
    ends: Sequence[float] = (),
    alarms: Sequence[float] = (),
    silent: Sequence[tuple[float, float]] = (),
) -> None:
    """Draw labels over time as colour ribbons, one row each, as a PNG.

    ``ribbons``: (row name, frame stamps, class index per frame; -1 = none). ``confidence``:
    (stamps, the published class's probability) drawn under them; ``starts``/``ends``: segment
    events; ``alarms``: failure alarms; ``silent``: (from, to) spans without labels, shaded.
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    colours = class_colours(len(classes))
    origin = min(float(s[0]) for _, s, _ in ribbons if len(s))
    heights = [1] * len(ribbons) + ([2.2] if confidence is not None else [])
    fig, axes = plt.subplots(
        len(heights),
        1,
        figsize=(12, 0.55 * len(ribbons) + (1.6 if confidence is not None else 0) + 1.4),
        sharex=True,
        gridspec_kw={'height_ratios': heights},
        squeeze=False,
    )
    axes = axes[:, 0]
    for ax, (name, stamps, labels) in zip(axes[: len(ribbons)], ribbons, strict=True):
        _draw_ribbon(
            ax, name, stamps=stamps, labels=labels, colours=colours, origin=origin, silent=silent
        )
    if confidence is not None:
        _draw_confidence(
            axes[-1], confidence, origin=origin, events=(starts, ends, alarms), silent=silent
        )
    axes[-1].set_xlabel('seconds from the first frame')
    handles = _legend(colours, classes, with_events=confidence is not None)
    fig.legend(
        handles=handles,
        loc='lower center',
        ncol=min(len(handles), 6),
        fontsize=8,
        frameon=False,
        bbox_to_anchor=(0.5, 0.0),
    )
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.06 + 0.03 * (len(handles) // 6), 1, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _draw_ribbon(
    ax,
    name: str,
    *,
    stamps: np.ndarray,
    labels: np.ndarray,
    colours: list,
    origin: float,
    silent: Sequence[tuple[float, float]],
) -> None:
    """Draw one row of labels: a bar per frame in its class's colour, silent spans shaded."""
    t = np.asarray(stamps, dtype=float) - origin
    labels = np.asarray(labels)
    if len(t):
        step = np.diff(t, append=t[-1] + (np.median(np.diff(t)) if len(t) > 1 else 0.1))
        for k, colour in enumerate(colours):
            mask = labels == k
            if mask.any():
                ax.broken_barh(
                    list(zip(t[mask], step[mask], strict=True)), (0, 1), facecolors=[colour], lw=0
                )
    _shade(ax, silent, origin)
    ax.set_yticks([0.5], [name])
    ax.set_ylim(0, 1)
    ax.tick_params(axis='y', length=0)
    for side in ('top', 'right', 'left'):
        ax.spines[side].set_visible(False)


def _draw_confidence(
    ax,
    confidence: tuple[np.ndarray, np.ndarray],
    *,
    origin: float,
    events: tuple[Sequence[float], Sequence[float], Sequence[float]],
    silent: Sequence[tuple[float, float]],
) -> None:
    """Draw the published class's probability, with the (starts, ends, alarms) ``events``."""
    starts, ends, alarms = events
    ax.plot(np.asarray(confidence[0]) - origin, confidence[1], color='0.25', lw=0.8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel('top class\nprobability', fontsize=8)
    for v in starts:
        ax.axvline(v - origin, color='tab:green', lw=0.6, ls=':')
    for v in ends:
        ax.axvline(v - origin, color='tab:blue', lw=0.6, ls='--')
    for v in alarms:
        ax.plot([v - origin], [1.02], marker='v', color='tab:red', ms=6)
    _shade(ax, silent, origin)


def _shade(ax, silent: Sequence[tuple[float, float]], origin: float) -> None:
    """Shade each (from, to) span without labels, behind what the axes draw."""
    for start, end in silent:
        ax.axvspan(start - origin, end - origin, color='0.85', zorder=0, lw=0)


def _legend(colours: list, classes: tuple[str, ...], *, with_events: bool) -> list:
    """Return the legend's handles: the classes, the no-label shade, and the events' lines."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Patch(color=colours[k], label=c) for k, c in enumerate(classes)]
    handles += [
        Patch(color='0.85', label='no label (window filling, stale or refused input)'),
    ]
    if with_events:
        handles += [
            Line2D([], [], color='tab:green', ls=':', label='segment start event'),
            Line2D([], [], color='tab:blue', ls='--', label='segment end event'),
            Line2D([], [], color='tab:red', marker='v', ls='', label='failure alarm'),
        ]
    return handles


def plot_offsets(trials: Sequence, operator, path: Path) -> None:
    """One operator's boundary offsets, a row per trial, as a PNG.

    ``trials`` and ``operator`` are :class:`~desk_ros.core.alignment.OffsetEstimate`: each
    boundary a dot, each trial's median a bar, the operator's median a dashed line.
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 1.2 + 0.35 * max(len(trials), 1)))
    for row, trial in enumerate(trials):
        ax.plot(trial.offsets, [row] * len(trial.offsets), 'o', color='tab:blue', alpha=0.6)
        if trial.offset is not None:
            ax.plot([trial.offset] * 2, [row - 0.3, row + 0.3], color='black', lw=2)
    ax.axvline(0.0, color='grey', lw=0.8)
    if operator.offset is not None:
        ax.axvline(operator.offset, color='tab:red', ls='--', lw=1)
    ax.set_yticks(range(len(trials)), [t.name for t in trials], fontsize=7)
    ax.set_xlabel('gripper event - annotated end (s); negative: the annotation trails')
    shown = 'n/a' if operator.offset is None else f'{operator.offset:+.2f} s'
    ax.set_title(
        f'operator {operator.subject}: median {shown} over {operator.boundaries} boundaries',
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
