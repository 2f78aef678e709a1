"""The ONNX fast path answers as scikit-learn does, and its absence is survivable and said."""
import gzip

import numpy as np
import pytest

from desk_ros.bundle import BundleMismatch, ModelBundle, load_bundle
from desk_ros.classifiers import make_classifier, single_threaded
from desk_ros.dataset import build
from desk_ros.features import FeatureSpec, domain_calibration
from desk_ros.onnx_model import onnx_path
from desk_ros.train import DEFAULT_ONLINE


@pytest.fixture(scope='module')
def held_out(yumi, tmp_path_factory):
    """A forest trained on S2-S5 of the real YuMi files, saved with its export, and S6's windows."""
    train = [t for t in yumi.trials if t.subject != 'S6']
    test = [t for t in yumi.trials if t.subject == 'S6']
    spec = FeatureSpec(**DEFAULT_ONLINE, **domain_calibration(train))
    rows = build(train, 'online', spec, stride=4)
    model = single_threaded(make_classifier('extra_trees').fit(rows.features, rows.labels))
    path = tmp_path_factory.mktemp('onnx') / 'model.joblib'
    ModelBundle(model, 'extra_trees', 'online', spec).save(path)
    return path, build(test, 'online', spec, stride=1).features


def test_onnx_agrees_with_scikit_learn_on_real_held_out_windows(held_out):
    path, windows = held_out
    fast, slow = load_bundle(path, backend='onnx'), load_bundle(path, backend='sklearn')
    assert fast.backend == 'onnxruntime' and slow.backend == 'scikit-learn'
    p_fast, p_slow = fast.predict_proba(windows), slow.predict_proba(windows)
    assert len(windows) > 1000
    assert np.mean(p_fast.argmax(1) == p_slow.argmax(1)) >= 0.999
    assert np.abs(p_fast - p_slow).max() <= 1e-4


def test_a_bundle_without_its_export_runs_through_scikit_learn_and_says_so(held_out, tmp_path):
    path, windows = held_out
    copy = tmp_path / 'model.joblib'
    copy.write_bytes(path.read_bytes())           # the .onnx.gz is left behind
    bundle = load_bundle(copy)
    assert bundle.backend == 'scikit-learn'
    assert any('scikit-learn' in w and 'missing' in w for w in bundle.warnings)
    assert bundle.predict_proba(windows[:2]).shape == (2, 7)
    with pytest.raises(BundleMismatch, match='no ONNX fast path'):
        load_bundle(copy, backend='onnx')


def test_an_export_that_belongs_to_another_bundle_is_refused(held_out, tmp_path):
    path, _ = held_out
    copy = tmp_path / 'model.joblib'
    copy.write_bytes(path.read_bytes())
    onnx_path(copy).write_bytes(gzip.compress(gzip.decompress(onnx_path(path).read_bytes()) + b'\0'))
    with pytest.raises(BundleMismatch, match='do not belong together'):
        load_bundle(copy, backend='onnx')
    assert 'do not belong together' in load_bundle(copy).warnings[0]


def test_the_model_card_names_the_fast_path(held_out):
    path, _ = held_out
    assert 'onnxruntime on one thread' in path.with_suffix('.md').read_text()
