# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
import gc
import shutil

import numpy as np
import pytest

from desk_ros.io.errors import InputError
from desk_ros.io.spilled import SpilledArrays


def _probabilities(seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {'S1_T1': rng.dirichlet(np.ones(7), 50), 'S1 T2/b': rng.dirichlet(np.ones(7), 3)}


def test_what_is_put_reads_back_bit_for_bit_in_the_order_it_came(tmp_path):
    spilled = SpilledArrays()
    first, second = _probabilities(1), _probabilities(2)
    spilled.put(('a', 1), first)
    spilled.put(frozenset({'S2'}), second)
    assert list(spilled) == [('a', 1), frozenset({'S2'})] and len(spilled) == 2
    for key, put in ((('a', 1), first), (frozenset({'S2'}), second)):
        read = spilled[key]
        assert list(read) == list(put)
        for name in put:
            assert read[name].dtype == put[name].dtype
            assert read[name].tobytes() == put[name].tobytes()


def test_the_values_are_on_disk_not_in_the_mapping_and_go_with_it():
    spilled = SpilledArrays(prefix='desk_ros_test_')
    spilled.put('k', {'t': np.zeros((1000, 7))})
    folder = spilled.folder
    assert sum(p.stat().st_size for p in folder.iterdir()) >= 1000 * 7 * 8
    del spilled
    gc.collect()
    assert not folder.exists()


def test_a_key_put_again_is_replaced_and_the_others_stay():
    spilled = SpilledArrays()
    for k in range(3):
        spilled.put(k, {'t': np.full(2, float(k))})
    spilled.put(0, {'t': np.full(2, 9.0)})
    spilled.put(3, {'t': np.full(2, 3.0)})
    assert [spilled[k]['t'][0] for k in range(4)] == [9.0, 1.0, 2.0, 3.0]


def test_a_temporary_folder_that_cannot_be_made_is_refused_by_name(tmp_path):
    with pytest.raises(InputError, match=r'missing: cannot make a temporary folder \(TMPDIR\)'):
        SpilledArrays(parent=tmp_path / 'missing')


def test_a_folder_removed_while_in_use_names_the_file_it_cannot_read_back_or_write():
    spilled = SpilledArrays()
    spilled.put('a', _probabilities(1))
    shutil.rmtree(spilled.folder)  # a cleaner of /tmp ran
    with pytest.raises(InputError, match=r'0\.npz: cannot read back: No such file'):
        spilled['a']
    with pytest.raises(InputError, match=r'1\.npz: cannot write: No such file'):
        spilled.put('b', _probabilities(2))
    assert list(spilled) == ['a']  # what was accepted is still named
