"""A smaller run of the study's experiments on the real YuMi files, with floors."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from ament_index_python.packages import get_package_prefix

from desk_ros.bundle import load_bundle
from desk_ros.decoder import held_out_task_models
from desk_ros.dataset import build
from desk_ros.experiments import leave_one_subject_out, random_splits, summarise
from desk_ros.features import FeatureSpec, circular_centres
from desk_ros.onnx_model import onnx_path
from desk_ros.train import DEFAULT_ONLINE, DEFAULT_SEQUENCE, main
from desk_ros.trial import SURGEMES

MODELS = Path(__file__).resolve().parents[1] / 'models'


@pytest.fixture(scope='module')
def real(yumi):
    trials = yumi.trials
    return trials, circular_centres(trials)


def test_sequence_wise_accuracy_on_real_yumi_clears_the_floors(real):
    trials, centres = real
    data = build(trials, 'sequence', FeatureSpec(**DEFAULT_SEQUENCE, angle_centres=centres))
    assert len(data) == 652
    results = random_splits(data, 'sequence', 'extra_trees', repeats=2)
    results += leave_one_subject_out(data, 'sequence', 'extra_trees',
                                     task_models=held_out_task_models(trials, len(SURGEMES)))
    table = summarise(results)
    assert table[('sequence', 'extra_trees', 'random')]['mean'] >= 0.95
    assert table[('sequence', 'extra_trees', 'loso')]['pooled'] >= 0.93               # measured 0.951
    assert table[('sequence', 'extra_trees', 'loso, order-decoded')]['pooled'] >= 0.96  # measured 0.982
    # the held-out subject's rows never appear in training
    assert all(r.n_train + r.n_test == 652 for r in results if r.scheme.startswith('loso'))


def test_online_accuracy_on_unseen_subjects_clears_the_floor(real):
    trials, centres = real
    spec = FeatureSpec(**DEFAULT_ONLINE, angle_centres=centres)
    data = build(trials, 'online', spec, stride=4)
    results = leave_one_subject_out(data, 'online', 'extra_trees')
    assert summarise(results)[('online', 'extra_trees', 'loso')]['pooled'] >= 0.79   # measured 0.818 (3 s + 8 s context)


def test_train_writes_report_figures_and_a_loadable_model_on_synthetic_data(tmp_path, capsys):
    out = tmp_path / 'report'
    assert main(['--out', str(out), '--classifiers', 'extra_trees', 'mlp', '--repeats', '2',
                 '--protocols', 'sequence', 'online', 'transfer', '--model', str(out / 'm.joblib'),
                 '--synthetic-subjects', '3', '--synthetic-trials', '2']) == 0
    report = (out / 'report.md').read_text()
    assert 'SYNTHETIC data' in report
    assert 'Domain transfer' in report and (out / 'transfer_sweep.png').stat().st_size > 1000
    assert list(out.glob('confusion_*_loso.png'))
    rows = (out / 'results.csv').read_text().splitlines()
    assert rows[0].startswith('protocol,classifier,scheme')
    assert any(',transfer,' in row for row in rows)
    bundle = load_bundle(out / 'm.joblib', protocol='online')
    assert 'SYNTHETIC' in bundle.data_source
    assert 'experiments [' in capsys.readouterr().err


def test_the_shipped_default_model_loads_and_names_its_source():
    path = MODELS / 'yumi_online.joblib'
    assert path.stat().st_size + onnx_path(path).stat().st_size < 20e6
    bundle = load_bundle(path, protocol='online', variant=DEFAULT_ONLINE['variant'], backend='onnx')
    assert bundle.task_model is not None and bundle.task_model.segments > 500
    assert 'real data' in bundle.data_source and 'shared/desk/yumi' in bundle.data_source
    card = path.with_suffix('.md').read_text()
    assert 'reproduce with' in card and 'glebysg' in card
    rng = np.random.default_rng(0)
    assert bundle.predict_proba(rng.normal(size=(2, bundle.spec.size))).sum(axis=1) == pytest.approx([1, 1])


def test_installed_executables_are_where_ros2_run_looks():
    prefix = Path(get_package_prefix('desk_ros'))
    assert Path(sys.modules['desk_ros'].__file__).resolve().is_relative_to(prefix.resolve())
    for exe in ('train', 'generate', 'convert', 'recognizer', 'evaluate', 'pipeline'):
        assert (prefix / 'lib/desk_ros' / exe).is_file()
    help_text = subprocess.run([str(prefix / 'lib/desk_ros/train'), '--help'], capture_output=True, text=True)
    assert help_text.returncode == 0 and '--data' in help_text.stdout
