"""The stop path (issue 11 items 1, 3, 11): the stop switch, signals routed to it, exit codes,
and no code outside the mission's stop path that swallows a KeyboardInterrupt."""

from __future__ import annotations

import ast
import os
import signal
import threading
import time
from pathlib import Path

import pytest

from seamtrack.exit_codes import ExitCode, run_exit_code
from seamtrack.stopping import StopSwitch, install_stop_signals

SRC = Path(__file__).parents[1] / "src" / "seamtrack"


# --- the switch ---------------------------------------------------------------------------------


def test_a_request_runs_every_armed_action_at_once_and_latches():
    switch, calls = StopSwitch(), []
    with switch.armed(lambda: calls.append("a")), switch.armed(lambda: calls.append("b")):
        assert not switch.requested
        switch.request("test")
        assert switch.requested and switch.reason == "test" and sorted(calls) == ["a", "b"]
        switch.request("again")  # every request stops again; the first reason stays
        assert len(calls) == 4 and switch.reason == "test" and switch.count == 2
    switch.request("after")  # disarmed: nothing runs
    assert len(calls) == 4


def test_arming_after_a_request_acts_at_once():
    """A stop asked for before the wheels were armed (during set-up) still stops them."""
    switch, calls = StopSwitch(), []
    switch.request("early")
    with switch.armed(lambda: calls.append("stop")):
        assert calls == ["stop"]


def test_a_failing_action_does_not_keep_the_others_from_running():
    switch, calls = StopSwitch(), []

    def broken():
        raise OSError("port gone")

    with switch.armed(broken), switch.armed(lambda: calls.append("ok")):
        switch.request()
    assert calls == ["ok"] and "port gone" in switch.action_errors[0]


# --- signals ------------------------------------------------------------------------------------


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_signal_runs_the_armed_stop_on_the_watcher_thread_while_the_main_thread_is_busy(signum):
    """The stop action must not wait for the main thread (which runs Python handlers only
    between bytecodes): it runs on the watcher thread, woken through set_wakeup_fd."""
    switch, ran_on = StopSwitch(), []
    done = threading.Event()

    def action():
        ran_on.append(threading.current_thread().name)
        done.set()

    uninstall = install_stop_signals(switch)
    try:
        with switch.armed(action):
            # the signal comes from another thread, as from another process: the kernel may
            # deliver it to any thread, and the main thread is in a blocking call meanwhile
            threading.Timer(0.05, os.kill, (os.getpid(), signum)).start()
            assert done.wait(10.0), "the armed stop never ran"
        assert ran_on == ["stop-signals"]
        assert switch.requested and switch.signum == signum
        assert signal.Signals(signum).name in switch.reason or "Ctrl-C" in switch.reason
    finally:
        uninstall()
    # the previous handlers are back
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_no_keyboard_interrupt_is_raised_while_installed():
    switch = StopSwitch()
    uninstall = install_stop_signals(switch)
    try:
        os.kill(os.getpid(), signal.SIGINT)
        deadline = time.monotonic() + 10.0
        while not switch.requested and time.monotonic() < deadline:
            time.sleep(0.01)  # bytecodes run here: the Python handler too, which must not raise
        assert switch.requested
    finally:
        uninstall()


# --- exit codes ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "ended,verdict,signum,code",
    [
        ("finished", "pass", None, 0),
        ("finished", None, None, 0),
        ("finished", "fail", None, 3),
        ("finished", "incomplete", None, 4),
        ("lost", "incomplete", None, 4),
        ("camera", None, None, 4),
        ("limit", "fail", None, 3),
        ("fault", "fail", None, 5),
        ("error", None, None, 5),
        ("interrupted", "pass", signal.SIGINT, 130),
        ("interrupted", None, signal.SIGTERM, 143),
        ("interrupted", None, None, 130),
    ],
)
def test_exit_codes_tell_how_a_run_ended(ended, verdict, signum, code):
    assert run_exit_code(ended, verdict, signum) == code


def test_exit_codes_are_distinct_and_never_1():
    values = [c.value for c in ExitCode]
    assert len(set(values)) == len(values) and 1 not in values


# --- nothing swallows a stop ----------------------------------------------------------------------

_STOP_PATH = {"mission.py"}  # the one place allowed to catch KeyboardInterrupt (and it stops the wheels)


def _names(node) -> set[str]:
    if node is None:
        return {"BaseException"}  # a bare except catches everything
    if isinstance(node, ast.Tuple):
        return set().union(*(_names(e) for e in node.elts))
    if isinstance(node, ast.Name):
        return {node.id}
    if isinstance(node, ast.Attribute):
        return {node.attr}
    return set()


def _reraises(handler: ast.ExceptHandler) -> bool:
    last = handler.body[-1]
    return isinstance(last, ast.Raise) and (
        last.exc is None
        or (handler.name is not None and isinstance(last.exc, ast.Name) and last.exc.id == handler.name)
    )


def test_no_code_outside_the_stop_path_swallows_a_keyboard_interrupt():
    offenders = []
    for path in sorted(SRC.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if not isinstance(node, ast.ExceptHandler):
                continue
            caught = _names(node.type) & {"BaseException", "KeyboardInterrupt"}
            if not caught or _reraises(node):
                continue
            if path.name in _STOP_PATH and caught == {"KeyboardInterrupt"}:
                continue
            offenders.append(f"{path.relative_to(SRC)}:{node.lineno} catches {', '.join(sorted(caught))}")
    assert not offenders, offenders


def test_the_log_lets_a_keyboard_interrupt_through():
    """Issue 11 item 1: RunLog.on_frame turned a Ctrl-C into a 'log error' and the robot drove on."""
    from seamtrack.records.mcap_log import RunLog

    log = RunLog.__new__(RunLog)  # no file: only the hook's error handling is under test
    log.error = None
    log._lock = threading.Lock()

    def interrupted(rec, image):
        raise KeyboardInterrupt

    log._log_image = interrupted
    with pytest.raises(KeyboardInterrupt):
        log.on_frame(None, type("F", (), {"image": None})())
    assert log.error is None
