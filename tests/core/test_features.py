# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Windows are resampled in time, causal where asked, and mapped by a named variant."""

from dataclasses import replace
from types import SimpleNamespace

from buffers import unaligned
import numpy as np
import pytest

from desk_ros.core.errors import CoreError
from desk_ros.core.features import (
    ANGLE_FEATURE_COLUMNS,
    POSITION_FEATURE_COLUMNS,
    FeatureSpec,
    causal_features,
    domain_calibration,
    interpolate,
    sample_arms,
    segment_grid,
    window_features,
)
from desk_ros.core.frames import wrap_near
from desk_ros.core.trial import ArmSeries

pytestmark = pytest.mark.runtime


def _arm(times, fn):
    times = np.asarray(times, dtype=float)
    frame = np.column_stack([fn(times)] * 7)
    frame[:, 6] = 0.5
    return ArmSeries(times, frame)


def test_interpolation_is_linear_in_time_not_in_sample_index():
    time = np.array([0.0, 0.1, 1.0])
    values = np.array([[0.0], [1.0], [10.0]])
    assert interpolate(time, values, np.array([0.55]))[0, 0] == pytest.approx(5.5)


def test_outside_the_samples_the_nearest_is_held():
    time = np.array([1.0, 2.0])
    values = np.array([[3.0], [5.0]])
    assert interpolate(time, values, np.array([0.0, 9.0]))[:, 0].tolist() == [3.0, 5.0]


def test_a_horizon_hides_later_samples_exactly_like_truncating_the_series():
    rng = np.random.default_rng(0)
    time = np.cumsum(rng.uniform(0.05, 0.2, 100))
    values = rng.normal(size=(100, 3))
    ends = time[20:90:7] + 0.03
    grid = segment_grid(ends - 1.0, ends, 40)
    full = interpolate(time, values, grid, horizon=ends)
    for row, end in enumerate(ends):
        seen = time <= end
        assert np.allclose(full[row], interpolate(time[seen], values[seen], grid[row]))


def numpy_interpolation(time, values, grid, horizon=None):
    """Interpolate in plain numpy, the way desk_ros did before its compiled kernel."""
    upper = np.clip(np.searchsorted(time, grid, side='right'), 1, len(time) - 1)
    t0, t1 = time[upper - 1], time[upper]
    with np.errstate(divide='ignore', invalid='ignore'):
        weight = np.clip((grid - t0) / (t1 - t0), 0.0, 1.0)
    if horizon is not None:
        weight[t1 > horizon[..., None]] = 0.0
    v0 = values[upper - 1]
    return (values[upper] - v0) * weight[..., None] + v0


@pytest.mark.parametrize('scale', [1e-3, 1.0, 1e4])
def test_the_compiled_interpolation_gives_numpys_values_to_the_bit(scale):
    rng = np.random.default_rng(3)
    for _ in range(50):
        n = int(rng.integers(2, 40))
        time = np.sort(rng.normal(size=n)) * scale
        time[1] = time[0]  # a repeated stamp: numpy's 0/0 and x/0 come through as they were
        values = rng.normal(size=(n, 7)) * 10
        grid = rng.normal(size=(4, 9)) * scale
        horizon = rng.normal(size=4) * scale
        for ends in (None, horizon):
            expected = numpy_interpolation(time, values, grid, ends)
            got = interpolate(time, values, grid, horizon=ends)
            assert np.array_equal(got, expected, equal_nan=True)


def test_the_compiled_calibration_wraps_and_scales_as_wrap_near_does():
    rng = np.random.default_rng(4)
    spec = FeatureSpec(
        angle_centres=tuple(rng.uniform(-4, 4, 6)),
        position_centres=tuple(rng.normal(size=6)),
        position_scales=tuple(rng.uniform(0.1, 2, 6)),
    )
    windows = rng.normal(size=(3, 40, 14)) * 20
    angles, positions = list(ANGLE_FEATURE_COLUMNS), list(POSITION_FEATURE_COLUMNS)
    expected = windows.copy()
    expected[..., angles] = wrap_near(windows[..., angles], np.array(spec.angle_centres))
    expected[..., positions] = (windows[..., positions] - spec.position_centres) / np.array(
        spec.position_scales
    )
    mapped = window_features(windows, replace(spec, variant='raw'), np.ones(3))
    assert np.array_equal(mapped, expected.reshape(3, -1))


def test_samples_from_unaligned_buffers_interpolate_as_the_aligned_ones():
    rng = np.random.default_rng(5)
    time, values = np.cumsum(rng.uniform(0.01, 0.1, 50)), rng.normal(size=(50, 7))
    grid, horizon = rng.uniform(0, 3, (4, 9)), rng.uniform(1, 3, 4)
    expected = interpolate(time, values, grid, horizon=horizon)
    moved = interpolate(
        unaligned(time), unaligned(values), unaligned(grid), horizon=unaligned(horizon)
    )
    assert np.array_equal(moved, expected)


def test_an_arm_without_samples_cannot_be_interpolated():
    with pytest.raises(CoreError, match='no samples'):
        interpolate(np.zeros(0), np.zeros((0, 7)), np.array([0.0]))


def test_phase_keeping_fft_is_invertible():
    rng = np.random.default_rng(2)
    windows = rng.uniform(-1, 1, size=(5, 40, 14))
    features = window_features(windows, FeatureSpec('rfft_phase'), np.ones(5))
    assert features.shape == (5, 40 * 14)
    real, imag = (
        features[:, : 21 * 14].reshape(5, 21, 14),
        features[:, 21 * 14 :].reshape(5, 19, 14),
    )
    spectrum = real.astype(complex)
    spectrum[:, 1:20] += 1j * imag
    assert np.allclose(np.fft.irfft(spectrum, n=40, axis=1), windows)


@pytest.mark.parametrize('frames, coefficients', [(40, None), (39, None), (40, 8)])
def test_the_spectral_matrix_gives_the_fft_coefficients_each_variant_keeps(frames, coefficients):
    windows = np.random.default_rng(6).normal(size=(3, frames, 14))
    spectrum = np.fft.rfft(windows, axis=1)[:, :coefficients]
    kept = spectrum.shape[1]
    imag_end = kept - 1 if coefficients is None and frames % 2 == 0 else kept
    phase = FeatureSpec('rfft_phase', frames=frames, coefficients=coefficients)
    expected = np.concatenate(
        [spectrum.real.reshape(3, -1), spectrum.imag[:, 1:imag_end].reshape(3, -1)], axis=1
    )
    assert np.allclose(phase.spectral_rows @ windows, expected.reshape(3, -1, 14))
    magnitude = FeatureSpec('rfft_magnitude', frames=frames, coefficients=coefficients)
    rows = magnitude.spectral_rows @ windows
    half = len(rows[0]) // 2
    assert np.allclose(np.hypot(rows[:, :half], rows[:, half:]), np.abs(spectrum[:, 1:]))


def test_magnitude_variant_cannot_tell_a_motion_from_its_time_reversal():
    motion = np.linspace(0, 1, 40) ** 2
    windows = np.zeros((2, 40, 14))
    windows[0, :, 0], windows[1, :, 0] = motion, motion[::-1]
    magnitude = window_features(windows, FeatureSpec('rfft_magnitude'), np.ones(2))
    phase = window_features(windows, FeatureSpec('rfft_phase'), np.ones(2))
    assert np.allclose(magnitude[0], magnitude[1])
    assert not np.allclose(phase[0], phase[1])


def test_angles_are_wrapped_around_their_centre_so_pi_is_continuous():
    windows = np.zeros((2, 2, 14))
    windows[0, :, 5] = [3.1, 3.2]  # yaw unwrapped one way
    windows[1, :, 5] = [3.1 - 2 * np.pi, 3.2 - 2 * np.pi]  # and the other
    spec = FeatureSpec('raw', frames=2, angle_centres=(0, 0, np.pi, 0, 0, 0))
    features = window_features(windows, spec, np.ones(2))
    assert np.allclose(features[0], features[1])
    assert features[0, 5] == pytest.approx(3.1)


def test_a_robot_of_another_scale_calibrated_on_its_own_recordings_gives_the_same_features():
    arms = {
        'left': _arm(np.arange(0, 20, 0.1), np.sin),
        'right': _arm(np.arange(0.05, 20, 0.13), np.cos),
    }
    # twice the workspace, elsewhere: positions scaled and shifted, orientation and gripper as they
    # were
    scale, shift = np.array([2, 2, 2, 1, 1, 1, 1.0]), np.array([0.5, -0.3, 0.1, 0, 0, 0, 0])
    bigger = {a: ArmSeries(s.time, s.frame * scale + shift) for a, s in arms.items()}
    spec = FeatureSpec(
        'rfft_phase', coefficients=8, window_seconds=3.0, extra_windows=((8.0, 4), (0.5, 4))
    )
    own = replace(spec, **domain_calibration([SimpleNamespace(arms=arms)]))
    theirs = replace(spec, **domain_calibration([SimpleNamespace(arms=bigger)]))
    ends = np.array([9.0, 15.0])
    np.testing.assert_allclose(
        causal_features(bigger, ends, theirs), causal_features(arms, ends, own), atol=1e-9
    )
    assert not np.allclose(causal_features(bigger, ends, own), causal_features(arms, ends, own))
    assert theirs.position_scales == pytest.approx(2 * np.array(own.position_scales))


@pytest.mark.parametrize(
    'kwargs',
    [
        {'position_scales': (1.0,) * 5},
        {'position_scales': (1.0,) * 5 + (0.0,)},
        {'position_centres': (0.0,) * 7},
    ],
)
def test_a_malformed_position_calibration_is_refused(kwargs):
    with pytest.raises(ValueError, match='position_'):
        FeatureSpec(**kwargs)


def test_unknown_variant_is_refused():
    with pytest.raises(ValueError, match='unknown feature variant'):
        FeatureSpec('wavelet')


def test_causal_features_ignore_the_future():
    arms = {
        'left': _arm(np.arange(0, 10, 0.1), np.sin),
        'right': _arm(np.arange(0.05, 10, 0.13), np.cos),
    }
    spec = FeatureSpec('rfft_phase', coefficients=8, window_seconds=1.5)
    before = causal_features(arms, np.array([5.0]), spec)
    changed = {
        a: ArmSeries(s.time, np.where(s.time[:, None] > 5.0, 99.0, s.frame))
        for a, s in arms.items()
    }
    assert np.allclose(causal_features(changed, np.array([5.0]), spec), before)
    assert sample_arms(arms, np.array([[5.0]])).shape == (1, 1, 14)


@pytest.mark.parametrize(
    'variant, include_duration', [('rfft_phase', False), ('rfft_magnitude', True)]
)
def test_extra_windows_add_their_low_coefficients_after_the_main_window_in_order(
    variant, include_duration
):
    arms = {
        'left': _arm(np.arange(0, 20, 0.1), np.sin),
        'right': _arm(np.arange(0.05, 20, 0.13), np.cos),
    }
    main = FeatureSpec(
        variant, coefficients=8, window_seconds=1.5, include_duration=include_duration
    )
    every = replace(main, extra_windows=((6.0, 3), (0.5, 2)))
    ends = np.array([8.0, 12.5])
    features = causal_features(arms, ends, every)
    alone = [
        causal_features(
            arms,
            ends,
            replace(
                main,
                coefficients=c,
                window_seconds=w,
                include_duration=include_duration and w == 1.5,
            ),
        )
        for w, c in ((1.5, 8), (6.0, 3), (0.5, 2))
    ]
    assert features.shape == (2, every.size) == (2, sum(a.shape[1] for a in alone))
    np.testing.assert_allclose(features, np.concatenate(alone, axis=1), atol=1e-12)  # rounding
    assert every.history_seconds == 6.0 and main.history_seconds == 1.5
    assert every.name == f'{variant}, 8 coef, 1.5 s window + 6 s (3 coef) + 0.5 s (2 coef)'
    changed = {
        a: ArmSeries(s.time, np.where(s.time[:, None] > 8.0, 99.0, s.frame))
        for a, s in arms.items()
    }
    np.testing.assert_allclose(causal_features(changed, ends[:1], every), features[:1])


@pytest.mark.parametrize(
    'kwargs, message',
    [
        (
            {'window_seconds': 3.0, 'extra_windows': ((3.0, 4),)},
            'needs a main online window of another length',
        ),
        (
            {'window_seconds': 3.0, 'extra_windows': ((0.0, 4),)},
            'needs a main online window of another length',
        ),
        ({'extra_windows': ((8.0, 4),)}, 'needs a main online window'),
        (
            {'variant': 'raw', 'window_seconds': 3.0, 'extra_windows': ((8.0, 4),)},
            'needs an rfft variant',
        ),
        ({'window_seconds': 3.0, 'extra_windows': ((8.0, 0),)}, 'at least one coefficient'),
    ],
)
def test_an_impossible_extra_window_is_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        FeatureSpec(**kwargs)


def test_a_raw_window_with_duration_puts_the_duration_last_whatever_its_coefficients_say():
    arms = {
        'left': _arm(np.arange(0, 20, 0.1), np.sin),
        'right': _arm(np.arange(0, 20, 0.1), np.cos),
    }
    spec = FeatureSpec('raw', frames=10, coefficients=3, window_seconds=2.0, include_duration=True)
    features = causal_features(arms, np.array([12.0]), spec)
    assert features.shape == (1, spec.size) and features[0, -1] == 2.0
