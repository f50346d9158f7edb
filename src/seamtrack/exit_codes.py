"""The exit status of ``seamtrack run``: how the run ended, for a script to act on.

=====  ==============================================================================
code   meaning
=====  ==============================================================================
0      completed (once round / to the seam's end); with ``--verdict-exit``, only if the
       inspection passed (verdict PASS) or nothing was judged (``--no-record``)
2      bad input: a one-line error, nothing was run (and no run row was begun)
3      (``--verdict-exit`` only) inspection FAILED: a reading out of tolerance (whether
       or not the run completed)
4      not completed, no fault: the seam was lost, the camera ran out of frames, an
       image or time limit was reached — or (``--verdict-exit``) completed with a leg
       not measured (verdict INCOMPLETE)
5      fault: the link or the motor controller (watchdog, fault flag, link down), the
       camera, the robot left the skin, an internal error; the wheels were stopped
       and the records kept
128+n  stopped by signal n: 130 Ctrl-C (SIGINT), 143 SIGTERM, 129 SIGHUP — the
       wheels stopped first, the records closed (the shell's own convention for a
       process ended by that signal)
=====  ==============================================================================

A stop request outranks everything (the run did not end on its own), then a fault,
then the verdict. The verdict sets the status only when asked (``--verdict-exit``): a
run that measured a part out of tolerance has done its job, and the quick start's
reference run, whose test piece's flush reaches past the default ±0.3 mm in places,
is such a run; a script that gates on the part asks for it. 1 is never returned on
purpose: it is Python's status for a crash.
"""

from __future__ import annotations

import enum

__all__ = ["ExitCode", "run_exit_code"]


class ExitCode(enum.IntEnum):
    OK = 0
    BAD_INPUT = 2
    INSPECTION_FAILED = 3
    INCOMPLETE = 4
    FAULT = 5
    SIGNAL_BASE = 128


_NOT_COMPLETED = {"lost", "camera", "limit"}


def run_exit_code(ended: str, verdict: str | None = None, signum: int | None = None) -> int:
    """The exit status for a run that ``ended`` so (``RunResult.ended``), with the
    inspection's ``verdict`` (``pass``/``fail``/``incomplete``, None when not judged) and
    the stop request's ``signum`` (None when no signal stopped the mission)."""
    if ended == "interrupted":
        return ExitCode.SIGNAL_BASE + signum if signum else ExitCode.SIGNAL_BASE + 2
    if ended == "finished":
        if verdict == "fail":
            return ExitCode.INSPECTION_FAILED
        return ExitCode.INCOMPLETE if verdict == "incomplete" else ExitCode.OK
    if ended in _NOT_COMPLETED:
        return ExitCode.INSPECTION_FAILED if verdict == "fail" else ExitCode.INCOMPLETE
    return ExitCode.FAULT  # fault, error, or anything not known to end well
