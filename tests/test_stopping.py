# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A command stopped by Ctrl-C or SIGTERM says so in one line, exits 130 or 143, leaves nothing.

Nothing left: no worker process of its parallel work, no temporary folder under TMPDIR.
"""

import contextlib
import os
from pathlib import Path
import signal
import subprocess
import time

from ament_index_python.packages import get_package_prefix
from joblib import delayed
from leftovers import descendants, running
import pytest

from desk_ros.errors import INTERRUPTED, TERMINATED
from desk_ros.io.engine import parallel_work, stop_parallel_work
from desk_ros.io.stopping import stops_cleanly
from desk_ros.ros.live import stoppable

SIGINT_BIT = 1 << (signal.SIGINT - 1)  # in /proc/<pid>/status's SigIgn mask


def _status(pid: int) -> dict[str, str]:
    """Return /proc/<pid>/status as a mapping (empty when the process is gone)."""
    try:
        text = Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return {}
    return dict(line.split(':\t', 1) for line in text.splitlines() if ':\t' in line)


def _loky_workers(pids: dict[int, str]) -> list[int]:
    return [pid for pid, command in pids.items() if 'popen_loky_posix' in command]


def _wait(done, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while not done():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.2)
    return True


@pytest.mark.parametrize(
    'how', ['SIGTERM to train', 'Ctrl-C to its process group'], ids=['sigterm', 'ctrl-c']
)
def test_train_stopped_in_its_nested_fits_exits_in_one_line_and_leaves_nothing(how, tmp_path):
    temporary = tmp_path / 'tmp'
    temporary.mkdir()
    err = tmp_path / 'stderr'
    executable = Path(get_package_prefix('desk_ros')) / 'lib' / 'desk_ros' / 'train'
    command = [
        str(executable),
        '--out',
        str(tmp_path / 'out'),
        '--protocols',
        'nested',
        '--jobs',
        '2',
    ]
    with err.open('w') as stderr:
        train = subprocess.Popen(
            stoppable(command),  # a suite run in the background ignores SIGINT: not train
            env=dict(os.environ, TMPDIR=str(temporary), PYTHONUNBUFFERED='1'),
            stdout=subprocess.DEVNULL,
            stderr=stderr,
            start_new_session=True,  # its own process group, as a terminal's foreground job
        )
    try:
        assert _wait(lambda: 'nested fit' in err.read_text() or train.poll() is not None, 300)
        assert train.poll() is None, err.read_text()
        time.sleep(2.0)  # the grid's fits under way
        started = descendants(train.pid)
        workers = _loky_workers(started)
        assert len(workers) == 2, started
        assert all(int(_status(w)['SigIgn'], 16) & SIGINT_BIT for w in workers)
        if how == 'SIGTERM to train':
            train.send_signal(signal.SIGTERM)
        else:
            os.killpg(train.pid, signal.SIGINT)  # what a terminal sends its foreground group
        code = train.wait(timeout=60)
        text = err.read_text()
        assert code == (TERMINATED if how == 'SIGTERM to train' else INTERRUPTED), text
        last = 'train: stopped by SIGTERM' if how == 'SIGTERM to train' else 'train: interrupted'
        assert text.strip().splitlines()[-1] == last and 'Traceback' not in text, text
        assert _wait(lambda: not any(running(p) for p in started), 10), started
        assert list(temporary.iterdir()) == []
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(train.pid, signal.SIGKILL)
        train.wait()


def test_stopping_kills_the_workers_of_work_whose_results_nobody_was_waiting_for():
    """Stopped between two results (in the run's own code), the workers were awaited at exit."""
    with parallel_work(jobs=2, backend='loky') as run:
        results = run(delayed(time.sleep)(s) for s in (0.0, 120.0, 120.0))
        next(results)  # the run takes a result, and is stopped before it asks for the next
        workers = _loky_workers(descendants(os.getpid()))
        assert len(workers) == 2
        stop_parallel_work()
        assert _wait(lambda: not any(running(w) for w in workers), 10)


@pytest.fixture
def default_signals():
    """SIGINT and SIGTERM at Python's defaults for the test (a background suite ignores SIGINT)."""
    before = {n: signal.getsignal(n) for n in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    yield
    for number, handler in before.items():
        signal.signal(number, handler)


@pytest.mark.parametrize(
    'number, code, line',
    [
        (signal.SIGTERM, TERMINATED, 'probe: stopped by SIGTERM'),
        (signal.SIGINT, INTERRUPTED, 'probe: interrupted'),
    ],
    ids=['sigterm', 'sigint'],
)
def test_a_wrapped_main_takes_a_stop_signal_where_it_lands_and_unwinds(
    default_signals, capsys, number, code, line
):
    unwound = []

    @stops_cleanly('probe')
    def main() -> int:
        try:
            os.kill(os.getpid(), number)
            _wait(lambda: False, 5)  # the handler raises in here
            return 0
        finally:
            unwound.append(True)

    assert main() == code
    assert unwound == [True]  # its finally ran: SIGTERM did not end the process where it was
    assert capsys.readouterr().err.splitlines() == [line]
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # given back


def test_a_main_that_is_not_stopped_returns_its_own_code(default_signals):
    assert stops_cleanly('probe')(lambda: 1)() == 1
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
