# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Training writes a runtime model that answers as its scikit-learn classifier does."""

from conftest import ROOT
import numpy as np
import pytest

from desk_ros.core.envelope import input_envelope
from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.model import ModelError, graph_path, load_model, read_manifest
from desk_ros.core.trial import classes_of
from desk_ros.core.vocabulary import DESK_SURGEMES
from desk_ros.study.classifiers import SklearnPredictor, make_classifier, single_threaded
from desk_ros.study.dataset import build
from desk_ros.study.model_card import model_card
from desk_ros.study.model_export import ModelParts, write_model
from desk_ros.study.names import DEFAULT_ONLINE


@pytest.fixture(scope='module')
def held_out(yumi, tmp_path_factory):
    """Train a forest on S2-S5 of the real YuMi files, write it as a model, with S6's windows."""
    train = [t for t in yumi.trials if t.subject != 'S6' and t.segments]
    test = [t for t in yumi.trials if t.subject == 'S6']
    spec = FeatureSpec(**DEFAULT_ONLINE, **domain_calibration(train))
    rows = build(train, 'online', spec, stride=4)
    estimator = single_threaded(make_classifier('extra_trees').fit(rows.features, rows.labels))
    path = tmp_path_factory.mktemp('model') / 'held_out.json'
    model = write_model(
        path,
        ModelParts(
            estimator=estimator,
            classifier='extra_trees',
            spec=spec,
            reference_arm='left',
            envelope=input_envelope(train, spec),
            provenance={'data_source': 'S2-S5 of the real YuMi files'},
            classes=rows.classes,
        ),
        check_rows=rows.features,
    )
    return path, model, estimator, build(test, 'online', spec, stride=1).features


def test_the_onnx_graph_agrees_with_scikit_learn_on_real_held_out_windows(held_out):
    path, model, estimator, windows = held_out
    fast, slow = (
        load_model(path).predict_proba(windows),
        SklearnPredictor(estimator, 7).predict_proba(windows),
    )
    assert len(windows) > 1000
    assert np.mean(fast.argmax(1) == slow.argmax(1)) >= 0.999
    assert np.abs(fast - slow).max() <= 1e-4


def test_the_files_written_are_a_manifest_a_graph_and_a_card_generated_from_the_manifest(held_out):
    path, model, _, _ = held_out
    assert sorted(p.name for p in path.parent.iterdir()) == [
        'held_out.json',
        'held_out.md',
        'held_out.onnx.gz',
    ]
    manifest = read_manifest(path)
    assert manifest == model.manifest and manifest.classes == DESK_SURGEMES
    assert path.with_suffix('.md').read_text() == model_card(manifest, path.name)
    assert graph_path(path).stat().st_size == manifest.graph.stored_bytes
    assert {'python', 'numpy', 'scikit-learn', 'skl2onnx'} <= set(manifest.versions)


def test_a_model_is_refused_unless_the_caller_computes_its_features(held_out):
    path = held_out[0]
    with pytest.raises(ModelError, match="feature variant 'rfft_phase', caller computes 'raw'"):
        load_model(path, variant='raw')
    with pytest.raises(ModelError, match='channels'):
        load_model(path, channels=('left_x',))


def parts_of(model, estimator) -> ModelParts:
    """Return the parts of ``model`` (loaded) again, with ``estimator`` as its classifier."""
    return ModelParts(
        estimator=estimator,
        classifier='extra_trees',
        spec=model.spec,
        envelope=model.manifest.envelope,
        classes=model.classes,
    )


def test_a_model_is_written_as_a_json_manifest_only(held_out, tmp_path):
    _, model, estimator, windows = held_out
    with pytest.raises(ModelError, match='written as its manifest'):
        write_model(
            tmp_path / 'm.joblib',
            parts_of(model, estimator),
            check_rows=windows[:10],
        )
    assert list(tmp_path.iterdir()) == []


def test_a_classifier_that_saw_only_some_classes_maps_its_outputs_to_the_right_ones(
    yumi, tmp_path
):
    spec = FeatureSpec('rfft_phase', coefficients=4, window_seconds=1.0)
    rng = np.random.default_rng(1)
    rows, labels = rng.normal(size=(60, spec.size)), np.array([1, 4, 6] * 20)
    estimator = make_classifier('extra_trees').fit(rows, labels)
    model = write_model(
        tmp_path / 'm.json',
        ModelParts(
            estimator=estimator,
            classifier='extra_trees',
            spec=spec,
            reference_arm='left',
            envelope=input_envelope(yumi.trials[:2], spec),
            classes=classes_of(yumi.trials),
        ),
        check_rows=rows,
    )
    proba = model.predict_proba(rows[:5])
    assert proba.shape == (5, 7) and np.all(proba[:, [0, 2, 3, 5]] == 0)
    assert list(proba.argmax(1)) == list(estimator.predict(rows[:5]))


def test_a_compacted_forest_graph_answers_as_the_full_export_and_is_smaller(held_out, tmp_path):
    path, model, estimator, windows = held_out
    full = write_model(
        tmp_path / 'full.json',
        parts_of(model, estimator),
        check_rows=windows[:100],
        compact=False,
    )
    assert full.manifest.graph.onnx_bytes > 1.5 * model.manifest.graph.onnx_bytes
    np.testing.assert_array_equal(full.predict_proba(windows), model.predict_proba(windows))


def test_the_benchmark_refuses_a_pickle_under_a_model_name_and_runs_none_of_it(tmp_path):
    from pathlib import Path
    import pickle
    import subprocess
    import sys

    marker = tmp_path / 'payload-ran'

    class Payload:
        def __reduce__(self):
            return Path.touch, (marker,)

    evil = tmp_path / 'model.json'
    evil.write_bytes(pickle.dumps(Payload()))
    bench = ROOT / 'bench' / 'benchmark.py'
    done = subprocess.run(
        [sys.executable, str(bench), '--model', str(evil), '--skip-dds'],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert (
        done.returncode == 2
        and 'looks like a pickle' in done.stderr
        and 'Traceback' not in done.stderr
    )
    assert not marker.exists()
