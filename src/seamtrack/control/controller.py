"""What the mission needs of a controller: the :class:`Controller` protocol.

A controller is handed, at every picture, vision's :class:`Measurement` of it
and the odometry pose of the moment it was taken, and answers with a
:class:`Decision`. It sees nothing else: no image, no simulator, no clock
but the pictures themselves (at the frame period it was built for).
:func:`seamtrack.checks.check_controller` runs a new controller through the
contract.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from seamtrack.geometry import Pose2
from seamtrack.messages import Decision, Measurement

__all__ = ["Controller"]


@runtime_checkable
class Controller(Protocol):
    """A tracking controller.

    Attributes
    ----------
    name : str
        How runs and records name it (``"stepwise"``, ``"continuous"``).
    continuous : bool
        True: its decisions are velocities held for one frame, the mission
        captures at the frame period while the base moves. False: its
        decisions are moves run to their end, and the mission takes the next
        picture standing still.
    """

    name: str
    continuous: bool

    def decide(self, m: Measurement, pose: Pose2) -> Decision:
        """The decision for one picture: its measurement ``m`` and the odometry
        pose (odom frame) at the moment it was taken."""
        ...
