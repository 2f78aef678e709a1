# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A model file is data: the shipped model loads; every crafted or broken file is refused.

Each broken file is made from a copy of the shipped model and tried three
ways: through :func:`load_model`, through ``evaluate`` and through the
installed recognizer executable (exit code 2 and the reason on stderr).
A pickle payload would create a marker file if anything unpickled it.
"""

import gzip
import hashlib
import json
import os
from pathlib import Path
import pickle
import shutil
import subprocess
import sys
import zlib

from conftest import SAMPLE_BAG
from domains import next_domain_id
from model_files import shipped_with_lagged_graph
import numpy as np
import pytest

from desk_ros.core.digest import sha256_hex
from desk_ros.core.manifest import MAX_MANIFEST_BYTES
from desk_ros.core.model import ModelError, default_model_path, load_model, read_manifest
from desk_ros.core.vocabulary import DESK_SURGEMES
from desk_ros.evaluate import main as evaluate_main
from desk_ros.ros.live import recognizer_executable
from desk_ros.study.dataset import fingerprint
from desk_ros.study.folds import fold_groups
from desk_ros.study.model_card import model_card

pytestmark = pytest.mark.runtime
SHIPPED = default_model_path()
RUNTIME_MODULES = (
    'desk_ros.recognizer',
    'desk_ros.ros.node',
    'desk_ros.core.recognizer',
    'desk_ros.core.model',
    'desk_ros.core.features',
    'desk_ros.core.decoder',
    'desk_ros.core.segments',
    'desk_ros.core.stamps',
    'desk_ros.io.evaluation',
    'desk_ros.io.evaluation_report',
    'desk_ros.core.scoring',
    'desk_ros.io.bag',
    'desk_ros.io.replay',
    'desk_ros.evaluate',
    'desk_ros.ros.bag_evaluation',
    'desk_ros.ros.live',
    'desk_ros.convert',
    'desk_ros.io.conversion',
)


class Payload:
    """Unpickling this touches ``marker``: the proof that a loader ran code from a file."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return Path.touch, (self.marker,)


def test_the_shipped_model_loads_names_its_source_and_its_card_is_its_manifest():
    model = load_model(SHIPPED, row_kind='online')
    assert model.backend == 'onnxruntime' and model.classes == DESK_SURGEMES
    assert model.task_model is not None and model.task_model.segments > 500
    assert 'real data' in model.manifest.provenance['data_source']
    assert SHIPPED.stat().st_size + SHIPPED.with_name('yumi_online.onnx.gz').stat().st_size < 5e6
    assert SHIPPED.with_suffix('.md').read_text() == model_card(model.manifest, SHIPPED.name)
    envelope = model.manifest.envelope
    assert envelope.samples > 50_000 and envelope.channels[6] == 'left_gripper'
    assert 0.0 <= envelope.low[6] < envelope.high[6] <= 1.0
    rng = np.random.default_rng(0)
    assert model.predict_proba(rng.normal(size=(2, model.spec.size))).sum(axis=1) == pytest.approx(
        [1, 1]
    )


def test_the_shipped_taurus_model_is_the_taurus_rows_and_names_its_derived_labels(taurus):
    path = default_model_path('taurus')
    assert path.name == 'taurus_online.json' and path.parent == SHIPPED.parent
    model = load_model(path, row_kind='online')
    assert model.backend == 'onnxruntime' and model.classes == DESK_SURGEMES
    provenance = model.manifest.provenance
    assert 'real data; 4 trials' in provenance['data_source']
    assert 'derived from the DESK authors' in provenance['data_source']
    # the four labelled trials as the study folds them, one trial a group: no other data
    labelled = fold_groups([t for t in taurus.trials if t.segments]).trials
    assert provenance['data_fingerprint'] == fingerprint(labelled)
    assert path.with_suffix('.md').read_text() == model_card(model.manifest, path.name)
    assert model.task_model is not None and model.task_model.segments == 80
    assert path.stat().st_size + path.with_name('taurus_online.onnx.gz').stat().st_size < 5e6


def test_a_row_alone_gets_the_probabilities_it_gets_among_others_in_a_fresh_array():
    """One row at a time runs through buffers bound to the graph once (the per-frame path)."""
    model = load_model(SHIPPED, row_kind='online')
    rows = np.random.default_rng(1).normal(size=(300, model.spec.size))
    alone = [model.predict_proba(row[None]) for row in rows]
    np.testing.assert_array_equal(np.concatenate(alone), model.predict_proba(rows))
    assert alone[0].shape == (1, len(DESK_SURGEMES)) and not np.shares_memory(alone[0], alone[1])


def test_the_runtime_imports_neither_scikit_learn_nor_scipy_nor_joblib(tmp_path):
    code = (
        f'import sys; import {", ".join(RUNTIME_MODULES)}; '
        'loaded = {m.split(".")[0] for m in sys.modules}; '
        'print(sorted(loaded & {"sklearn", "scipy", "joblib", "matplotlib"}))'
    )
    done = subprocess.run(  # outside the checkout: the installed package, not the sources
        [sys.executable, '-c', code], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == '[]'


def _copy(folder: Path) -> Path:
    for name in (SHIPPED.name, 'yumi_online.onnx.gz'):
        shutil.copy(SHIPPED.with_name(name), folder / name)
    return folder / SHIPPED.name


def _edit(path: Path, change) -> None:
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


def _replace_graph(path: Path, stored: bytes, onnx_bytes=None) -> None:
    """Put ``stored`` in place of the graph and make the manifest's stored size and hash fit it."""
    graph = path.with_name('yumi_online.onnx.gz')
    graph.write_bytes(stored)

    def fit(data):
        data['graph'].update(stored_bytes=len(stored), sha256=hashlib.sha256(stored).hexdigest())
        if onnx_bytes is not None:
            data['graph'].update(
                onnx_bytes=len(onnx_bytes), onnx_sha256=hashlib.sha256(onnx_bytes).hexdigest()
            )

    _edit(path, fit)


def _pickle_as_manifest(path, marker):
    path.write_bytes(pickle.dumps(Payload(marker), protocol=4))


def _pickle_as_joblib(path, marker):
    path.unlink()
    path.with_suffix('.joblib').write_bytes(pickle.dumps(Payload(marker), protocol=2))
    return path.with_suffix('.joblib')


def _text_pickle(path, marker):
    path.write_bytes(pickle.dumps(Payload(marker), protocol=0))


def _flip_graph_byte(path, marker):
    graph = path.with_name('yumi_online.onnx.gz')
    data = bytearray(graph.read_bytes())
    data[len(data) // 2] ^= 0xFF
    graph.write_bytes(bytes(data))


def _not_onnx(path, marker):
    junk = b'this is not an ONNX graph\n' * 1000
    _replace_graph(path, gzip.compress(junk), junk)


def _truncated_graph(path, marker):
    graph = path.with_name('yumi_online.onnx.gz')
    graph.write_bytes(graph.read_bytes()[:100_000])


def _truncated_manifest(path, marker):
    path.write_bytes(path.read_bytes()[:2000])


def _gzip_bomb(path, marker):
    deflate = zlib.compressobj(9, zlib.DEFLATED, 16 + zlib.MAX_WBITS)
    chunk = bytes(1 << 20)
    # 300 MB of zeros
    stored = b''.join(deflate.compress(chunk) for _ in range(300)) + deflate.flush()
    _replace_graph(path, stored)


def _huge_claim(path, marker):
    _edit(path, lambda d: d['graph'].update(onnx_bytes=10**12))


def _oversized_manifest(path, marker):
    path.write_text(path.read_text() + ' ' * (MAX_MANIFEST_BYTES + 1))


def _raw_number(path, section, key, text):
    """Write ``text`` as it is (not JSON-encoded) as the first value of ``section.key``."""
    data = json.loads(path.read_text())
    data[section][key][0] = '__RAW__'
    path.write_text(json.dumps(data).replace('"__RAW__"', text))


def _nan_calibration(path, marker):
    _raw_number(path, 'features', 'position_scales', 'NaN')


def _string_calibration(path, marker):
    _edit(path, lambda d: d['features']['angle_centres'].__setitem__(0, '0.1'))


def _infinite_calibration(path, marker):
    _raw_number(path, 'features', 'position_centres', '1e999')


def _one_class_fewer_than_the_graph(path, marker):
    _edit(path, lambda d: d['graph'].update(class_indices=d['graph']['class_indices'][:-1]))


def _class_names_that_do_not_cover_the_graph(path, marker):
    def one_class_fewer(data):
        data['class_names'].pop(data['classes'][-1])
        data.update(classes=data['classes'][:-1])

    _edit(path, one_class_fewer)


def _features_the_graph_was_not_trained_on(path, marker):
    _edit(path, lambda d: d['features'].update(coefficients=6))


def _missing_graph(path, marker):
    path.with_name('yumi_online.onnx.gz').unlink()


def _missing_manifest(path, marker):
    path.unlink()


def _graph_outside_the_folder(path, marker):
    _edit(path, lambda d: d['graph'].update(file='../yumi_online.onnx.gz'))


def _unknown_field(path, marker):
    _edit(path, lambda d: d.update(run='os.system("true")'))


def _transitions_that_are_not_probabilities(path, marker):
    _edit(path, lambda d: d['task_model']['transitions'][0].__setitem__(0, 0.5))


def _a_blend_past_one(path, marker):
    _edit(path, lambda d: d['task_model'].update(blend=1.5))


def _durations_scaled_to_nothing(path, marker):
    _edit(path, lambda d: d['task_model'].update(duration_scale=0.0))


def as_version(version: int, keep: tuple = ()):
    """Return an edit that makes a manifest one of ``version``, but for the fields in ``keep``."""
    newer = {
        3: [('task_model', 'blend'), ('task_model', 'duration_scale')],
        4: [('confidence_gate',), ('outcome_model',)],
        5: [('class_names',), ('inputs',)],
        6: [('input_envelope', 'spacing')],
        7: [('confirmed',)],
    }

    def edit(data):
        data.update(schema_version=version)
        for since, fields in newer.items():
            for field in fields:
                if since > version and field[-1] not in keep:
                    (data if len(field) == 1 else data[field[0]]).pop(field[-1], None)

    return edit


def _a_blend_in_a_version_2_manifest(path, marker):
    _edit(path, as_version(2, keep=('blend', 'duration_scale')))


def _a_gate_in_a_version_3_manifest(path, marker):
    _edit(path, as_version(3, keep=('confidence_gate', 'outcome_model')))


def _inputs_in_a_version_4_manifest(path, marker):
    _edit(path, as_version(4, keep=('class_names', 'inputs')))


def _spacing_in_a_version_5_manifest(path, marker):
    _edit(path, as_version(5, keep=('spacing',)))


def _confirmed(source: str, graph=None) -> dict:
    return {'lag_s': 1.0, 'source': source, 'blend': 0.5, 'graph': graph}


def _a_confirmed_setting_in_a_version_6_manifest(path, marker):
    _edit(path, lambda d: d.update(confirmed=_confirmed('causal')))
    _edit(path, as_version(6, keep=('confirmed',)))


def _a_lagged_source_without_its_graph(path, marker):
    _edit(path, lambda d: d.update(schema_version=7, confirmed=_confirmed('lagged')))


def _a_missing_lagged_graph(path, marker):
    def named(data):
        lagged = {**data['graph'], 'file': 'yumi_online.lagged.onnx.gz'}
        data.update(schema_version=7, confirmed=_confirmed('lagged', lagged))

    _edit(path, named)


def _a_spacing_limit_for_each_window_but_one(path, marker):
    _edit(path, lambda d: d['input_envelope']['spacing']['longest_step_s'].pop())


def _an_input_mapping_without_a_topic(path, marker):
    def without_a_topic(data):
        data['inputs'] = {
            'robot': 'dvrk',
            'topics': {'left_pose': 'PSM2/measured_cp'},
            'gripper_closed': 0.0,
            'gripper_open': 1.0,
        }

    _edit(path, without_a_topic)


def _a_class_label_with_a_comma(path, marker):
    _edit(path, lambda d: d['classes'].__setitem__(0, 'S1,S2'))


def _a_gate_threshold_past_1(path, marker):
    _edit(path, lambda d: d['confidence_gate']['thresholds'].__setitem__(0, 1.5))


def _an_outcome_model_over_other_features(path, marker):
    _edit(path, lambda d: d['outcome_model']['features'].reverse())


def _an_outcome_model_with_a_zero_scale(path, marker):
    _edit(path, lambda d: d['outcome_model']['scale'][0].__setitem__(0, 0.0))


def _a_sequence_model(path, marker):
    _edit(path, lambda d: d.update(protocol='sequence'))


BROKEN = {
    "a pickle payload under the manifest's name": (_pickle_as_manifest, 'looks like a pickle'),
    'a pickle payload as .joblib': (_pickle_as_joblib, 'never unpickles'),
    'a text (protocol 0) pickle': (_text_pickle, r'not a desk_ros model manifest \(JSON\)'),
    'a graph that does not match its hash': (_flip_graph_byte, 'SHA-256 is not the one'),
    'a graph that is not ONNX': (_not_onnx, 'onnxruntime cannot load the graph'),
    'a truncated graph': (_truncated_graph, 'truncated or replaced'),
    'a truncated manifest': (_truncated_manifest, r'not a desk_ros model manifest \(JSON\)'),
    'a gzip bomb': (_gzip_bomb, 'decompresses to more than'),
    'a graph size past the limit': (_huge_claim, r"'manifest.graph.onnx_bytes' is 1000000000000"),
    'a manifest past the size limit': (_oversized_manifest, 'larger than'),
    'NaN in the calibration': (_nan_calibration, 'NaN is not a JSON number'),
    'a string in the calibration': (_string_calibration, r"angle_centres\[0\]' expected a number"),
    'an infinite calibration value': (_infinite_calibration, 'expected a finite number'),
    "a class list shorter than the graph's output": (_one_class_fewer_than_the_graph, 'answers'),
    'class names that do not cover the graph': (
        _class_names_that_do_not_cover_the_graph,
        'has 7 items, expected 6',
    ),
    'features the graph was not trained on': (
        _features_the_graph_was_not_trained_on,
        'graph input is',
    ),
    'a missing graph': (_missing_graph, 'missing'),
    'a missing manifest': (_missing_manifest, 'no such model file'),
    "a graph outside the model's folder": (_graph_outside_the_folder, 'plain file name'),
    'an unknown field': (_unknown_field, r'unknown fields \[\'run\'\]'),
    'transitions that are not probabilities': (
        _transitions_that_are_not_probabilities,
        'sum to 1',
    ),
    'a blend past 1': (_a_blend_past_one, r"'manifest.task_model.blend' is 1.5"),
    'durations scaled to nothing': (
        _durations_scaled_to_nothing,
        r"'manifest.task_model.duration_scale' is 0",
    ),
    'a blend in a version 2 manifest': (
        _a_blend_in_a_version_2_manifest,
        r"unknown fields \['blend', 'duration_scale'\]",
    ),
    'spacing in a version 5 manifest': (
        _spacing_in_a_version_5_manifest,
        r"'manifest.input_envelope' has unknown fields \['spacing'\]",
    ),
    'a confirmed setting in a version 6 manifest': (
        _a_confirmed_setting_in_a_version_6_manifest,
        r"unknown fields \['confirmed'\]",
    ),
    'a lagged source without its graph': (
        _a_lagged_source_without_its_graph,
        r"'manifest.confirmed.graph' is needed by the lagged source and only by it",
    ),
    'a missing lagged graph': (_a_missing_lagged_graph, r'yumi_online.lagged.onnx.gz: missing'),
    'a spacing limit for each window but one': (
        _a_spacing_limit_for_each_window_but_one,
        r"'manifest.input_envelope.spacing.longest_step_s' has 2 items, expected 3",
    ),
    'inputs in a version 4 manifest': (
        _inputs_in_a_version_4_manifest,
        r"unknown fields \['class_names', 'inputs'\]",
    ),
    'an input mapping without a topic': (
        _an_input_mapping_without_a_topic,
        r"'manifest.inputs.topics' lacks fields \['left_gripper', 'right_gripper', 'right_pose'\]",
    ),
    'a class label with a comma': (_a_class_label_with_a_comma, r"label 'S1,S2' holds ','"),
    'a gate in a version 3 manifest': (
        _a_gate_in_a_version_3_manifest,
        r"unknown fields \['confidence_gate', 'outcome_model'\]",
    ),
    'a gate threshold past 1': (
        _a_gate_threshold_past_1,
        r"'manifest.confidence_gate.thresholds\[0\]' is 1.5",
    ),
    'an outcome model over other features': (
        _an_outcome_model_over_other_features,
        'this desk_ros computes',
    ),
    'an outcome model with a zero scale': (
        _an_outcome_model_with_a_zero_scale,
        r"'manifest.outcome_model.scale\[0\]\[0\]' is 0",
    ),
    'a model of another protocol': (
        _a_sequence_model,
        "protocol 'sequence', caller needs 'online'",
    ),
}


@pytest.fixture(params=sorted(BROKEN))
def broken(request, tmp_path):
    """(path of a broken model, the reason it must be refused with, the payload's marker)."""
    make, reason = BROKEN[request.param]
    marker = tmp_path / 'payload-ran'
    path = _copy(tmp_path)
    path = make(path, marker) or path
    return path, reason, marker


def test_a_broken_or_crafted_model_is_refused_with_the_reason_and_runs_no_code(broken):
    path, reason, marker = broken
    with pytest.raises(ModelError, match=reason) as refused:
        load_model(path, row_kind='online')
    assert str(path.parent) in str(refused.value)
    assert not marker.exists()


def test_evaluate_refuses_it_with_exit_code_2(broken, capsys):
    path, reason, marker = broken
    assert (
        evaluate_main(
            [
                str(SAMPLE_BAG),
                '--model',
                str(path),
                '--mode',
                'offline',
                '--out',
                str(path.parent / 'out'),
            ]
        )
        == 2
    )
    assert 'evaluate: ' in capsys.readouterr().err
    assert not marker.exists() and not (path.parent / 'out').exists()


def test_the_installed_recognizer_refuses_it_with_exit_code_2_and_no_traceback(broken):
    path, reason, marker = broken
    done = subprocess.run(
        [str(recognizer_executable()), '--ros-args', '-p', f'model:={path}'],
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id())),
    )
    assert done.returncode == 2, done.stderr
    assert 'Traceback' not in done.stderr and 'recognizer: ' in done.stderr
    assert not marker.exists()


def test_the_manifest_reader_reads_only_json(tmp_path):
    marker = tmp_path / 'payload-ran'
    path = tmp_path / 'model.json'
    path.write_bytes(pickle.dumps(Payload(marker)))
    with pytest.raises(ModelError):
        read_manifest(path)
    assert not marker.exists()
    pickle.loads(path.read_bytes())  # the payload is live: unpickling it does run code
    assert marker.exists()


def test_a_version_2_manifest_still_loads_with_the_decoder_alone_at_the_annotated_pace(tmp_path):
    path = _copy(tmp_path)

    _edit(path, as_version(2))
    model = load_model(path, row_kind='online')
    task = model.task_model
    assert task.blend == 1.0 and task.duration_scale == 1.0
    assert model.manifest.gate_thresholds is None and model.manifest.outcome_model is None


def test_a_version_3_manifest_still_loads_without_gate_and_outcome_model(tmp_path):
    path = _copy(tmp_path)

    _edit(path, as_version(3))
    manifest = load_model(path, row_kind='online').manifest
    assert manifest.gate_thresholds is None and manifest.outcome_model is None
    assert manifest.task_model.blend == read_manifest(SHIPPED).task_model.blend


def test_a_version_6_manifest_still_loads_and_confirms_from_the_causal_classifier(tmp_path):
    path = _copy(tmp_path)

    _edit(path, as_version(6))
    model = load_model(path, row_kind='online')
    assert model.manifest.confirmed is None and model.lagged is None


def test_a_lagged_classifier_the_manifest_names_loads_beside_the_main_graph(tmp_path):
    # the main graph under the lagged name stands in for a lagged classifier
    path = shipped_with_lagged_graph(tmp_path)
    model = load_model(path, row_kind='online')
    assert model.manifest.confirmed.setting.source == 'lagged'
    rows = np.random.default_rng(0).normal(size=(5, model.spec.size)).astype(np.float32)
    np.testing.assert_array_equal(model.lagged.predict_proba(rows), model.predict_proba(rows))
    assert 'lagged classifier graph `yumi_online.lagged.onnx.gz`' in model_card(
        model.manifest, path.name
    )


def test_the_digest_of_a_models_files_is_sha256_as_hashlib_gives_it():
    rng = np.random.default_rng(5)
    for size in (0, 1, 55, 56, 64, 1000, 1 << 20):
        data = rng.bytes(size)
        assert sha256_hex(data) == hashlib.sha256(data).hexdigest(), size
