# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Windows of the common frame and their mapping to classifier features.

Every front (training, offline replay, the live node) calls these same
functions: a window is a time grid, each arm is linearly interpolated in
time onto it, and :func:`window_features` maps the result through the
feature variant a model bundle names.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from typing import Optional

import numpy as np

from desk_ros.core.compiled import _windows, c_array
from desk_ros.core.errors import CoreError
from desk_ros.core.frames import ANGLE_COLUMNS, FEATURE_CHANNELS, POSITION_COLUMNS
from desk_ros.core.trial import ARMS, Arm, Trial

__all__ = [
    'ANGLE_FEATURE_COLUMNS',
    'FeatureSpec',
    'POSITION_FEATURE_COLUMNS',
    'VARIANTS',
    'causal_features',
    'causal_series_features',
    'domain_calibration',
    'interpolate',
    'sample_arms',
    'segment_features',
    'segment_grid',
    'window_features',
]

VARIANTS = ('rfft_phase', 'rfft_magnitude', 'raw')
ANGLE_FEATURE_COLUMNS = tuple(arm * 7 + c for arm in range(len(ARMS)) for c in ANGLE_COLUMNS)
POSITION_FEATURE_COLUMNS = tuple(arm * 7 + c for arm in range(len(ARMS)) for c in POSITION_COLUMNS)
_ANGLES = np.array(ANGLE_FEATURE_COLUMNS, dtype=np.int64)
_POSITIONS = np.array(POSITION_FEATURE_COLUMNS, dtype=np.int64)


@dataclass(frozen=True)
class FeatureSpec:
    """How a window becomes a feature vector; stored in every model bundle.

    ``variant``:
      - ``rfft_phase``: real and imaginary parts of the real FFT of each
        channel (the imaginary parts of DC and Nyquist, always zero, left
        out); with all coefficients kept this is an invertible map of the
        window, so phase (the direction of motion) survives.
      - ``rfft_magnitude``: the study's |FFT| without DC; loses phase.
      - ``raw``: the resampled window itself.
    ``coefficients`` keeps only the lowest FFT coefficients (None: all).
    ``window_seconds`` is the causal window of online models (None for
    models of whole segments). ``extra_windows`` are further causal windows
    ending at the same time, each ``(seconds, coefficients)``: mapped the
    same way but keeping only their lowest coefficients, their features
    after the main window's. A longer one says where in the task the arms
    are (a context); a shorter one follows a change of movement at once.
    Until a window's history exists, its early part holds the first sample
    (a trial's start and a recognizer's start or reset look the same).
    ``angle_centres`` are the six orientation channels' centres: each angle
    is wrapped into centre +- pi, so an angle that hovers around +-pi stays
    continuous and two trials unwrapped from different starts agree.
    ``position_centres`` and ``position_scales`` standardise the six
    position channels (x, y, z of each arm): the calibration of one robot's
    workspace, so that robots of different scale (or a simulator and its
    robot) give comparable features. The angle centres and the position
    calibration are unsupervised statistics of one domain's recordings
    (:func:`domain_calibration`).
    """

    variant: str = 'rfft_phase'
    frames: int = 40
    coefficients: Optional[int] = None
    window_seconds: Optional[float] = None
    include_duration: bool = False
    angle_centres: tuple[float, ...] = field(default=(0.0,) * 6)
    extra_windows: tuple[tuple[float, int], ...] = ()
    position_centres: tuple[float, ...] = field(default=(0.0,) * 6)
    position_scales: tuple[float, ...] = field(default=(1.0,) * 6)

    def __post_init__(self):
        if self.variant not in VARIANTS:
            raise CoreError(
                f'unknown feature variant {self.variant!r}; known: {", ".join(VARIANTS)}'
            )
        if self.frames < (1 if self.variant == 'raw' else 2):
            raise CoreError(
                f'a {self.variant} window needs at least {1 if self.variant == "raw" else 2} '
                'frames'
            )
        if len(self.angle_centres) != len(ANGLE_FEATURE_COLUMNS):
            raise CoreError(f'angle_centres needs {len(ANGLE_FEATURE_COLUMNS)} values')
        if len(self.position_centres) != len(POSITION_FEATURE_COLUMNS) or len(
            self.position_scales
        ) != len(POSITION_FEATURE_COLUMNS):
            raise CoreError(
                f'position_centres and position_scales need {len(POSITION_FEATURE_COLUMNS)} '
                'values each'
            )
        if not all(s > 0 for s in self.position_scales):
            raise CoreError(f'position_scales must be positive, got {self.position_scales}')
        object.__setattr__(
            self, 'extra_windows', tuple((float(w), int(c)) for w, c in self.extra_windows)
        )
        for seconds, coefficients in self.extra_windows:
            if self.window_seconds is None or not 0 < seconds != self.window_seconds:
                raise CoreError(
                    f'an extra window ({seconds:g} s) needs a main online window of another '
                    f'length beside it (window_seconds is {self.window_seconds})'
                )
            if self.variant == 'raw' or coefficients < 1:
                raise CoreError(
                    'an extra window keeps FFT coefficients: it needs an rfft variant '
                    'and at least one coefficient'
                )

    def to_dict(self) -> dict[str, object]:
        """Plain values, for model cards and comparisons."""
        return asdict(self)

    @property
    def channels(self) -> tuple[str, ...]:
        """Names of the per-frame channels a window holds, in order."""
        return FEATURE_CHANNELS

    @property
    def name(self) -> str:
        """How reports and logs name an online feature choice."""
        name = f'{self.variant}, {self.coefficients} coef, {self.window_seconds:g} s window'
        return name + ''.join(
            f' + {seconds:g} s ({coefficients} coef)'
            for seconds, coefficients in self.extra_windows
        )

    @cached_property
    def history_seconds(self) -> float:
        """How far back an online feature vector looks: the longest of its windows."""
        return max(self.window_lengths)

    @cached_property
    def windows(self) -> tuple[FeatureSpec, ...]:
        """The spec of each window alone: the main one, then each extra window."""
        return (replace(self, extra_windows=()),) + tuple(
            replace(
                self,
                window_seconds=seconds,
                coefficients=coefficients,
                include_duration=False,
                extra_windows=(),
            )
            for seconds, coefficients in self.extra_windows
        )

    @cached_property
    def window_lengths(self) -> tuple[float, ...]:
        """Seconds of each window, the main one first (what spacing limits are kept for)."""
        return tuple(float(w.window_seconds or 0.0) for w in self.windows)

    @cached_property
    def window_offsets(self) -> np.ndarray:
        """Times of every window's frames relative to the end time, main window first."""
        return np.concatenate(
            [np.linspace(-w.window_seconds, 0.0, w.frames) for w in self.windows]
        )

    @cached_property
    def spectral_rows(self) -> np.ndarray:
        """The real DFT of all windows as one matrix (rows, windows x frames), in output order.

        ``rfft_phase``: each window's real parts, then its imaginary ones, window after window;
        ``rfft_magnitude``: every window's real parts, then every window's imaginary ones, in
        the same order (the features are their moduli). A window's rows see its frames only. One
        matrix product in place of an FFT per window and the slicing of its coefficients: the
        same numbers (to rounding), a fraction of the calls per frame.
        """
        frames, parts = self.frames, self.windows
        real, imag = [], []
        for i, part in enumerate(parts):
            kept = part.coefficients or frames // 2 + 1
            if self.variant == 'rfft_magnitude':
                real_k = imag_k = range(1, kept)
            else:
                real_k = range(kept)
                nyquist = part.coefficients is None and frames % 2 == 0
                imag_k = range(1, kept - 1 if nyquist else kept)
            angle = 2 * np.pi * np.arange(frames) / frames
            real.append([(i, np.cos(k * angle)) for k in real_k])
            imag.append([(i, -np.sin(k * angle)) for k in imag_k])
        if self.variant == 'rfft_magnitude':
            order = [row for part in real for row in part] + [row for part in imag for row in part]
        else:
            order = [row for r, m in zip(real, imag, strict=True) for row in r + m]
        matrix = np.zeros((len(order), len(parts) * frames))
        for row, (i, values) in enumerate(order):
            matrix[row, i * frames : (i + 1) * frames] = values
        return matrix

    @cached_property
    def main_rows(self) -> int:
        """Rows of features that are the main window's: the duration column follows them."""
        if self.variant == 'raw':
            return self.frames
        rows = len(self.windows[0].spectral_rows)
        return rows // 2 if self.variant == 'rfft_magnitude' else rows

    @cached_property
    def calibration(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(angle centres, position centres, position scales) as arrays."""
        return tuple(
            c_array(values)
            for values in (self.angle_centres, self.position_centres, self.position_scales)
        )

    @property
    def size(self) -> int:
        """Length of the feature vector of one row, over all of its windows."""
        return int(
            sum(
                window_features(np.zeros((1, w.frames, len(w.channels))), w, np.ones(1)).shape[1]
                for w in self.windows
            )
        )


def interpolate(
    time: np.ndarray, values: np.ndarray, grid: np.ndarray, *, horizon: Optional[np.ndarray] = None
) -> np.ndarray:
    """Linear interpolation in time of ``values`` (n, c) at ``grid`` (..., m).

    Outside the samples the nearest one is held. With ``horizon`` (one end
    time per row of ``grid``) a sample later than its row's horizon is
    treated as not yet received: the last sample before it is held, exactly
    what a causal receiver holding only the past would compute.
    """
    return _sampled([(time, values)], grid, horizon)


def sample_arms(
    arms: dict[str, Arm], grid: np.ndarray, horizon: Optional[np.ndarray] = None
) -> np.ndarray:
    """Both arms' frames at ``grid`` (..., m): an array (..., m, 14), left then right."""
    return _sampled([(arms[a].time, arms[a].frame) for a in ARMS], grid, horizon)


def _sampled(
    series: list[tuple[np.ndarray, np.ndarray]], grid: np.ndarray, horizon: Optional[np.ndarray]
) -> np.ndarray:
    """Every series (time (n,), values (n, c)) at ``grid``, side by side: (..., m, sum of c).

    One compiled pass per series (``_windows.interpolate``), written straight into its columns.
    """
    grid = np.asarray(grid, dtype=float)
    rows = c_array(grid.reshape(-1, grid.shape[-1]) if grid.ndim else grid.reshape(1, 1))
    if horizon is not None:
        horizon = np.asarray(horizon, dtype=float)
        if horizon.shape != grid.shape[:-1]:  # one end time for every row
            horizon = np.broadcast_to(horizon, grid.shape[:-1])
        horizon = c_array(horizon).reshape(-1)
    series = [(c_array(t), c_array(v)) for t, v in series]
    out = np.empty(grid.shape + (sum(v.shape[1] for _, v in series),))
    flat = out.reshape(rows.shape + out.shape[-1:])
    first = 0
    for time, values in series:
        if len(time) == 0:
            raise CoreError('cannot interpolate an arm that has no samples')
        _windows.interpolate(time, values, rows, horizon, flat, first)
        first += values.shape[1]
    return out


def window_features(windows: np.ndarray, spec: FeatureSpec, durations: np.ndarray) -> np.ndarray:
    """Feature vectors (n, d) of resampled windows (n, frames, channels): one window each.

    A spec's extra windows play no part: they are the online rows' (:func:`causal_features`).
    """
    features = _mapped(
        _calibrate(np.array(windows, dtype=float, copy=True), spec), spec.windows[0]
    )
    if spec.include_duration:
        features = np.column_stack([features, durations])
    return features


def _calibrate(windows: np.ndarray, spec: FeatureSpec) -> np.ndarray:
    """Wrap ``windows``' angles (..., channels) near their centres, scale positions: in place.

    Compiled (``_windows.calibrate``): :func:`~desk_ros.core.frames.wrap_near` of each angle
    and ``(value - centre) / scale`` of each position, value for value.
    """
    centres, position_centres, position_scales = spec.calibration
    _windows.calibrate(windows, _ANGLES, centres, _POSITIONS, position_centres, position_scales)
    return windows


def _mapped(windows: np.ndarray, spec: FeatureSpec) -> np.ndarray:
    """Feature vectors (n, d) of calibrated windows: raw (one window) or spectral, by variant."""
    if spec.variant == 'raw':
        return windows.reshape(len(windows), -1)
    return _spectral_features(windows, spec)


def _spectral_features(windows: np.ndarray, spec: FeatureSpec) -> np.ndarray:
    """Feature vectors (n, d) of calibrated windows (n, windows x frames, channels), by variant.

    The duration column, when the spec has one, is not added here.
    """
    n = len(windows)
    rows = spec.spectral_rows @ windows  # (n, rows, channels)
    if spec.variant == 'rfft_magnitude':
        half = rows.shape[1] // 2
        rows = np.hypot(rows[:, :half], rows[:, half:])
    return rows.reshape(n, -1)


def segment_grid(start: np.ndarray, end: np.ndarray, frames: int) -> np.ndarray:
    """Evenly spaced times (n, frames) from each start to each end, both included."""
    return (
        np.asarray(start)[:, None]
        + np.linspace(0.0, 1.0, frames) * (np.asarray(end) - np.asarray(start))[:, None]
    )


def segment_features(trial: Trial, spec: FeatureSpec) -> tuple[np.ndarray, np.ndarray]:
    """Sequence-wise features: a row per annotated segment in time order, and its surgeme index."""
    segments = trial.segments_in_order
    starts = np.array([s.start for s in segments])
    ends = np.array([s.end for s in segments])
    windows = sample_arms(trial.arms, segment_grid(starts, ends, spec.frames))
    labels = np.array([s.label for s in segments])
    return window_features(windows, spec, ends - starts), labels


def causal_features(arms: dict[str, Arm], ends: np.ndarray, spec: FeatureSpec) -> np.ndarray:
    """Online features: for each end time, the window of the past ``window_seconds``.

    Only samples stamped at or before the end time are used; this is the
    computation the :class:`~desk_ros.core.recognizer.OnlineRecognizer` runs.
    """
    return causal_series_features([(arms[a].time, arms[a].frame) for a in ARMS], ends, spec)


def causal_series_features(
    series: list[tuple[np.ndarray, np.ndarray]], ends: np.ndarray, spec: FeatureSpec
) -> np.ndarray:
    """Compute :func:`causal_features` at each end, left arm then right, extra windows last.

    Each end is a (time, frame) pair; the extra windows' features follow the main one's.
    """
    ends = np.asarray(ends, dtype=float)
    # one interpolation per arm over every window's grid
    grid = ends[:, None] + spec.window_offsets
    windows = _calibrate(_sampled(series, grid, ends), spec)
    features = _mapped(windows, spec)
    if spec.include_duration:
        main = spec.main_rows * windows.shape[-1]
        duration = np.full((len(ends), 1), spec.window_seconds)
        features = np.concatenate([features[:, :main], duration, features[:, main:]], axis=1)
    return features


def domain_calibration(trials: list[Trial]) -> dict[str, tuple[float, ...]]:
    """Calibrate a domain's FeatureSpec from its recordings: angle and position centres, scales.

    Unsupervised (no annotations are read): the circular mean of each
    orientation channel, and the mean and standard deviation of each
    position channel over every sample of ``trials``.
    """
    positions = {
        arm: np.concatenate([t.arms[arm].frame[:, list(POSITION_COLUMNS)] for t in trials])
        for arm in ARMS
    }
    return {
        'angle_centres': _circular_centres(trials),
        'position_centres': tuple(float(v) for arm in ARMS for v in positions[arm].mean(axis=0)),
        'position_scales': tuple(
            float(max(v, 1e-6)) for arm in ARMS for v in positions[arm].std(axis=0)
        ),
    }


def _circular_centres(trials: list[Trial]) -> tuple[float, ...]:
    """Return the circular mean of each orientation channel over the trials' samples."""
    centres = []
    for arm in ARMS:
        angles = np.concatenate([t.arms[arm].frame[:, 3:6] for t in trials])
        centres.extend(np.arctan2(np.sin(angles).mean(0), np.cos(angles).mean(0)).tolist())
    return tuple(float(c) for c in centres)
