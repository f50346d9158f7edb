"""Stop requests — the operator's Ctrl-C, a service manager's SIGTERM, a dropped terminal's
SIGHUP, or code — and the path that takes them to the wheels at once.

A :class:`StopSwitch` is a latched request plus the *emergency actions* armed on it
(the mission arms ``base.emergency_stop`` while it drives). :meth:`StopSwitch.request`
may be called from any thread; it sets the flag and runs every armed action on the
spot, so the stop does not wait for the mission's thread to notice.

Why a watcher thread and not the signal handler: CPython runs a Python signal
handler only in the main thread, between bytecodes, i.e. after whatever blocking
call the main thread is in (a camera read, a database commit, serial I/O, a PNG
encoding) has returned — and an exception raised from it lands wherever the main
thread happens to be (that is how a Ctrl-C was once swallowed by the log's error
handler). :func:`install_stop_signals` therefore points :func:`signal.set_wakeup_fd`
at a pipe: CPython's C-level handler writes the signal number into it the moment the
signal arrives, and a small daemon thread blocked on that pipe wakes, calls
:meth:`StopSwitch.request` and so writes STOP to the port (``SerialBase`` writes a
ready frame to the port's file descriptor, taking no lock the mission may hold).
The Python-level handler itself only sets the flag (a fallback) and never raises: the
mission loop polls the flag, ends with ``ended="interrupted"``, and the records are
then closed in order. The MCU's watchdog is the backstop for everything else
(docs/protocol.md section 7; docs/stopping.md says what happens at each moment).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator

__all__ = ["StopSwitch", "install_stop_signals", "STOP_SIGNALS", "signal_reason"]

#: The signals that stop a run: Ctrl-C, a service manager's stop, the terminal going away.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

_REASONS = {
    signal.SIGINT: "stopped by the operator (Ctrl-C, SIGINT)",
    signal.SIGTERM: "stopped by SIGTERM (a service manager or kill)",
    signal.SIGHUP: "stopped by SIGHUP (the controlling terminal went away)",
}


def signal_reason(signum: int) -> str:
    """How a run stopped by ``signum`` says so in its record."""
    try:
        return _REASONS.get(signum) or f"stopped by {signal.Signals(signum).name}"
    except ValueError:
        return f"stopped by signal {signum}"


class StopSwitch:
    """A latched stop request and the emergency actions armed on it.

    Thread-safe. ``requested`` stays True once set; ``signum`` is the first request's
    signal (None when code asked); ``count`` counts the requests (every one runs the
    armed actions again: a second Ctrl-C puts another STOP on the wire).
    """

    def __init__(self) -> None:
        self._event = threading.Event()
        self._lock = threading.Lock()
        self._actions: list[Callable[[], None]] = []
        self.signum: int | None = None
        self.reason = ""
        self.count = 0
        self.action_errors: list[str] = []

    @property
    def requested(self) -> bool:
        return self._event.is_set()

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until a stop is requested (or ``timeout_s`` passed); True if it was."""
        return self._event.wait(timeout_s)

    def _mark(self, reason: str, signum: int | None) -> None:
        with self._lock:
            self.count += 1
            if not self._event.is_set():
                self.signum, self.reason = signum, reason
                self._event.set()

    def request(self, reason: str = "stopped on request", *, signum: int | None = None) -> None:
        """Ask for a stop: set the flag, then run every armed action now, in this thread."""
        self._mark(signal_reason(signum) if signum is not None else reason, signum)
        with self._lock:
            actions = list(self._actions)
        for act in actions:
            try:
                act()
            except Exception as exc:  # noqa: BLE001 - one failed action must not keep the others from running
                self.action_errors.append(f"{getattr(act, '__qualname__', act)}: {exc}")

    @contextlib.contextmanager
    def armed(self, action: Callable[[], None]) -> Iterator[None]:
        """Run ``action`` on every request made while the block runs (and at once if one
        was made already: a stop requested before the wheels were armed still stops them)."""
        with self._lock:
            self._actions.append(action)
            already = self._event.is_set()
        try:
            if already:
                try:
                    action()
                except Exception as exc:  # noqa: BLE001 - as in request()
                    self.action_errors.append(f"{getattr(action, '__qualname__', action)}: {exc}")
            yield
        finally:
            with self._lock:
                self._actions.remove(action)


def install_stop_signals(switch: StopSwitch, signals: tuple[int, ...] = STOP_SIGNALS) -> Callable[[], None]:
    """Route ``signals`` to ``switch`` (see the module notes); returns the function that
    puts the previous handlers back. Call from the main thread.

    While installed, these signals never raise (no KeyboardInterrupt): they set the
    switch, and the watcher thread runs its armed actions within milliseconds of the
    signal, whatever the main thread is doing.
    """
    wanted = {int(s) for s in signals}
    r, w = os.pipe()
    os.set_blocking(w, False)  # set_wakeup_fd needs it: the C handler must never block

    def handler(signum, frame) -> None:  # main thread, between bytecodes: a fallback only
        switch._mark(signal_reason(signum), signum)

    previous = {s: signal.signal(s, handler) for s in signals}
    try:
        old_fd = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    except (ValueError, OSError):  # not the main thread, or a bad fd
        for s, h in previous.items():
            signal.signal(s, h)
        os.close(r)
        os.close(w)
        raise

    def watch() -> None:
        while True:
            try:
                data = os.read(r, 64)
            except OSError:
                return
            if not data:  # the write end closed: uninstalled
                return
            for b in data:
                if b in wanted:
                    switch.request(signum=b)

    thread = threading.Thread(target=watch, name="stop-signals", daemon=True)
    thread.start()
    done = False

    def uninstall() -> None:
        nonlocal done
        if done:
            return
        done = True
        signal.set_wakeup_fd(old_fd)
        for s, h in previous.items():
            signal.signal(s, h)
        os.close(w)
        thread.join(timeout=1.0)
        os.close(r)

    return uninstall
