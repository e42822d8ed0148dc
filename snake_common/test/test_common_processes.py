"""snake_common.processes.NodeProcess with real subprocesses (python -c scripts), no mocks."""

from __future__ import annotations

import os
import signal
import sys
import time

import pytest
from snake_common.processes import NodeProcess, ProcessError, wait_until

from snake_common import processes

# Exits with the number of SIGINTs it saw, half a second after the first (a shutdown
# that a second SIGINT would have counted).
COUNTS_SIGINTS = """
import signal, sys, time
seen = []
signal.signal(signal.SIGINT, lambda *a: seen.append(1))
print('ready', flush=True)
while not seen:
    time.sleep(0.01)
time.sleep(0.5)
sys.exit(len(seen))
"""
IGNORES_SIGINT = "import signal,time\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\nprint('ready', flush=True)\ntime.sleep(60)"
IGNORES_BOTH = IGNORES_SIGINT.replace(
    "signal.SIG_IGN)", "signal.SIG_IGN); signal.signal(signal.SIGTERM, signal.SIG_IGN)"
)


def python(*args: str, **kw) -> NodeProcess:
    return NodeProcess(sys.executable, ["-c", *args], dict(os.environ), label="script", **kw)


@pytest.fixture
def started():
    """Every process a test starts; killed at the end should the test not stop it."""
    procs: list[NodeProcess] = []
    yield procs
    for p in procs:
        if p.running():
            p.popen.kill()
        p.stop()


def test_output_goes_to_the_log_and_wait_for_output_finds_it(started, tmp_path):
    log = tmp_path / "logs" / "run" / "script.log"  # the folders do not exist yet
    p = python("print('value 42', flush=True); import time; time.sleep(60)", log=log)
    started.append(p)
    assert p.wait_for_output(r"value (\d+)", timeout=10).group(1) == "42"
    assert p.log_path == log and "value 42" in log.read_text()


def test_the_child_is_told_its_starter_even_when_the_environment_names_another(started):
    env = {**os.environ, "SNAKE_PARENT_PID": "1"}
    p = NodeProcess(
        sys.executable,
        ["-c", "import os; print('parent', os.environ['SNAKE_PARENT_PID'], flush=True)"],
        env,
    )
    started.append(p)
    assert p.wait_for_output(r"parent (\d+)").group(1) == str(os.getpid())


@pytest.mark.parametrize("new_session", [False, True])
def test_new_session_puts_the_child_in_a_session_of_its_own(started, new_session):
    p = python(IGNORES_SIGINT, new_session=new_session)
    started.append(p)
    p.wait_for_output("ready")
    own = os.getsid(p.pid) == p.pid
    assert own is new_session
    assert (os.getsid(p.pid) == os.getsid(0)) is not new_session


def test_stop_sends_one_sigint_and_returns_the_exit_code(started):
    p = python(COUNTS_SIGINTS)
    started.append(p)
    p.wait_for_output("ready")
    p.interrupt()  # as the runner does for a group before stopping each
    p.send_signal(signal.SIGINT)  # a second Ctrl-C would cut the shutdown short
    assert p.stop() == 1  # the script saw exactly one SIGINT
    p.expected_exit = 1
    p.assert_clean_exit()


def test_stop_terminates_a_process_that_ignores_sigint(started):
    p = python(IGNORES_SIGINT)
    started.append(p)
    p.wait_for_output("ready")
    began = time.monotonic()
    assert p.stop(timeout=0.5) == -signal.SIGTERM
    assert time.monotonic() - began < processes.TERMINATE_TIMEOUT_S
    with pytest.raises(ProcessError, match=r"did not exit within 0.5 s"):
        p.assert_clean_exit()


def test_stop_kills_a_process_that_ignores_sigint_and_sigterm(started, monkeypatch):
    monkeypatch.setattr(processes, "TERMINATE_TIMEOUT_S", 0.5)  # a shorter wait, same path
    p = python(IGNORES_BOTH)
    started.append(p)
    p.wait_for_output("ready")
    assert p.stop(timeout=0.5) == -signal.SIGKILL
    assert not p.running()
    with pytest.raises(ProcessError, match="did not exit within"):
        p.assert_clean_exit()


def test_a_wrong_exit_code_or_a_traceback_fails_assert_clean_exit(started):
    exits = python("import sys; sys.exit(3)")
    crashes = python("raise ValueError('boom 7')")
    started += [exits, crashes]
    wait_until(lambda: not (exits.running() or crashes.running()), 30, "both to exit")
    assert exits.stop() == 3 and crashes.stop() == 1  # no signal: they had exited
    with pytest.raises(ProcessError, match="exited with 3, expected 0"):
        exits.assert_clean_exit()
    exits.expected_exit = 3
    exits.assert_clean_exit()
    crashes.expected_exit = None  # any code: the traceback still fails it
    with pytest.raises(ProcessError, match="printed a traceback"):
        crashes.assert_clean_exit()


def test_a_wait_fails_early_with_the_log_tail_when_a_watched_process_dies(started):
    p = python("import sys; print('bad config', flush=True); sys.exit(2)")
    started.append(p)
    began = time.monotonic()
    with pytest.raises(ProcessError, match=r"script exited with code 2: bad config"):
        wait_until(lambda: False, 30, "something", processes=[p])
    assert time.monotonic() - began < 10  # long before the timeout


def test_wait_for_output_fails_when_the_process_exits_first(started):
    p = python("print('only this', flush=True)")
    started.append(p)
    with pytest.raises(ProcessError, match=r"exited with 0 before printing 'never'"):
        p.wait_for_output("never", timeout=30)


def test_wait_until_times_out_with_the_reason_and_returns_the_value():
    with pytest.raises(ProcessError, match=r"timed out after 0\.2 s waiting for the moon"):
        wait_until(lambda: False, 0.2, "the moon")
    assert wait_until(lambda: "here", 1.0) == "here"


def test_an_executable_not_on_path_is_refused_and_nothing_starts(tmp_path):
    log = tmp_path / "never" / "x.log"
    with pytest.raises(ProcessError, match="'no-such-node' is not on PATH"):
        NodeProcess("no-such-node", [], dict(os.environ), log=log)
    assert not log.exists()
