"""A model bundle carries its feature spec and refuses callers it does not fit."""
import joblib
import numpy as np
import pytest

from desk_ros.bundle import BundleMismatch, ModelBundle, load_bundle
from desk_ros.classifiers import make_classifier
from desk_ros.features import FeatureSpec


@pytest.fixture
def saved(tmp_path):
    rng = np.random.default_rng(0)
    spec = FeatureSpec('rfft_phase', coefficients=8, window_seconds=1.5)
    x = rng.normal(size=(70, spec.size))
    model = make_classifier('extra_trees').fit(x, np.arange(70) % 7)
    path = tmp_path / 'model.joblib'
    ModelBundle(model, 'extra_trees', 'online', spec, data_source='unit test',
                metrics={'online loso accuracy': 'n/a'}).save(path)
    return path, spec, x


def test_round_trip_keeps_the_spec_and_predictions(saved):
    path, spec, x = saved
    bundle = load_bundle(path, variant='rfft_phase', channels=spec.channels, protocol='online')
    assert bundle.spec == spec
    assert bundle.predict_proba(x[:3]).shape == (3, 7)
    card = path.with_suffix('.md').read_text()
    assert 'rfft_phase' in card and 'scikit-learn' in card and 'S7 (align and place)' in card


def test_a_different_variant_is_refused_with_the_reason(saved):
    with pytest.raises(BundleMismatch, match="feature variant 'rfft_phase', caller computes 'raw'"):
        load_bundle(saved[0], variant='raw')


def test_different_channels_are_refused(saved):
    with pytest.raises(BundleMismatch, match='channels'):
        load_bundle(saved[0], channels=('left_x',))


def test_a_bundle_from_other_library_versions_is_refused(saved):
    bundle = joblib.load(saved[0])
    bundle.versions['scikit-learn'] = '0.24.2'
    joblib.dump(bundle, saved[0])
    with pytest.raises(BundleMismatch, match=r'scikit-learn 0.24.2 at training'):
        load_bundle(saved[0])


def test_a_file_that_is_not_a_bundle_is_refused(tmp_path):
    path = tmp_path / 'x.joblib'
    joblib.dump({'not': 'a bundle'}, path)
    with pytest.raises(BundleMismatch, match='not a desk_ros ModelBundle'):
        load_bundle(path)
