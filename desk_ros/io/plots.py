# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Figures shared by the training report and replay evaluation (matplotlib, loaded to draw)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from desk_ros.core.scoring import confusion_matrix


def plot_confusion_matrix(
    y_true: np.ndarray, y_pred: np.ndarray, classes: tuple[str, ...], title: str, path: Path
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
