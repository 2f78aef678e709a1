"""Shared fixtures: the real DESK files beside the project, loaded once."""
from pathlib import Path

import pytest

from desk_ros.readers import load_folder

SHARED_DESK = Path(__file__).resolve().parents[1].parent / 'shared' / 'desk'
RUNTIME_MARK = 'pytestmark = pytest.mark.runtime'


def pytest_ignore_collect(collection_path, config):
    """Under ``-m runtime`` (the Ubuntu 24.04 leg), leave out the modules not marked runtime without importing
    them: they need the training side (scikit-learn, skl2onnx, matplotlib)."""
    if (config.getoption('markexpr') == 'runtime' and collection_path.suffix == '.py'
            and collection_path.name.startswith('test_')):
        return RUNTIME_MARK not in collection_path.read_text(encoding='utf-8')
    return None


@pytest.fixture(scope='session')
def desk_root() -> Path:
    if not SHARED_DESK.is_dir():
        pytest.fail(f'the real DESK files are expected at {SHARED_DESK}')
    return SHARED_DESK


@pytest.fixture(scope='session')
def yumi(desk_root):
    return load_folder(desk_root / 'yumi')


@pytest.fixture(scope='session')
def taurus(desk_root):
    return load_folder(desk_root / 'taurus')


@pytest.fixture(scope='session')
def synthetic_model(tmp_path_factory) -> Path:
    """An online model trained on the default synthetic YuMi recordings (seed 0), none of the sample bag's."""
    from desk_ros.train import main as train_main
    out = tmp_path_factory.mktemp('synthetic_model')
    model = out / 'online.json'
    assert train_main(['--out', str(out / 'report'), '--protocols', 'online', '--classifiers', 'extra_trees',
                       '--model', str(model)]) == 0
    return model
