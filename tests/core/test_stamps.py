# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Header stamps: a time that went through a stamp once is the same float ever after."""

import numpy as np
import pytest

from desk_ros.core.stamps import as_stamped, sec_nanosec, seconds, stamp_key

pytestmark = pytest.mark.runtime

# unix times as DESK's YuMi logs write them (hundredths of a second) and as a 1 kHz clock does
TIMES = np.concatenate(
    [
        1544742118.29 + np.round(np.random.default_rng(0).uniform(0, 3000, 20000), 2),
        1765000000.0 + np.arange(20000) * 1e-3 + 1.7e-7,
    ]
)


def test_a_stamped_time_gives_back_its_stamp_and_its_float_however_often_it_is_restamped():
    once = as_stamped(TIMES)
    for value in once:
        fields = sec_nanosec(float(value))
        assert seconds(*fields) == value
        assert sec_nanosec(seconds(*fields)) == fields


def test_the_readers_times_are_what_each_stamp_of_them_carries():
    once = as_stamped(TIMES)
    np.testing.assert_array_equal(once, [seconds(*sec_nanosec(float(t))) for t in TIMES])
    np.testing.assert_array_equal(as_stamped(once), once)


def test_a_fraction_that_rounds_to_a_whole_second_carries_into_sec():
    assert sec_nanosec(41.9999999999) == (42, 0)
    assert as_stamped(np.array([41.9999999999]))[0] == 42.0
    assert sec_nanosec(-0.25) == (-1, 750_000_000)


def test_a_stamp_keeps_the_float_s_own_digits_to_the_nanosecond():
    # 1544742118.29 is 1544742118.28999996185... in binary: the fraction is read apart from
    # the whole seconds, not through a product of 1.5e18 (which is only good to 256 ns)
    assert sec_nanosec(1544742118.29) == (1544742118, 289999962)
    assert stamp_key(1544742118.29) == 1544742118_289999962
