"""The simulated camera: renders the world at the TRUE pose of the simulated base."""

from __future__ import annotations

from collections.abc import Callable

from seamtrack.camera import Camera, ExposureControl, Frame
from seamtrack.geometry import Pose2
from seamtrack.sim.render import Motion, Renderer
from seamtrack.sim.timing import FrameTiming

__all__ = ["SimCamera"]


class SimCamera(Camera):
    """Frames of a :class:`Renderer` at the pose ``true_pose()`` returns.

    ``motion()`` gives the body velocity during the exposure (for motion
    blur); ``clock()`` the time stamp. All three come from the simulated base.
    ``timing``: when the picture is of (sim.timing): the pose it shows is the
    true pose moved back along the motion by the picture's age (default: none,
    a picture of the instant of capture). ``max_exposure_s`` caps the exposure the
    camera may be set to (the blur a speed allows, sim.timing.blur_bounded_exposure_s;
    None: 8x the head's); a head whose own exposure is longer starts at the cap.
    """

    def __init__(
        self,
        renderer: Renderer,
        true_pose: Callable[[], Pose2],
        *,
        motion: Callable[[], Motion] | None = None,
        clock: Callable[[], float] | None = None,
        timing: FrameTiming | None = None,
        max_exposure_s: float | None = None,
    ) -> None:
        self.renderer = renderer
        self._true_pose = true_pose
        self._motion = motion
        self._clock = clock
        self.timing = timing
        self.frames = 0
        if max_exposure_s is not None and not max_exposure_s > 0:
            raise ValueError(f"max_exposure_s must be positive, got {max_exposure_s!r}")
        base = renderer.true_head.camera.exposure_s
        self._exposure_limits_s = (
            0.1 * base if max_exposure_s is None else min(0.1 * base, max_exposure_s),
            8.0 * base if max_exposure_s is None else max_exposure_s,
        )
        if base * renderer.exposure_gain > self._exposure_limits_s[1]:
            renderer.exposure_gain = self._exposure_limits_s[1] / base

    def exposure_control(self) -> ExposureControl:
        """The simulated camera's exposure (0.1x to 8x the head's, or up to the blur's cap)
        and the simulated laser's power (the renderer applies both)."""
        r = self.renderer
        base = r.true_head.camera.exposure_s
        return ExposureControl(base * r.exposure_gain, self._exposure_limits_s, r.laser_gain, (0.05, 1.0))

    def set_exposure(self, exposure_s: float, laser_power: float | None = None) -> None:
        r = self.renderer
        r.exposure_gain = exposure_s / r.true_head.camera.exposure_s
        if laser_power is not None:
            r.laser_gain = laser_power

    def capture(self) -> Frame:
        pose = self._true_pose()
        motion = self._motion() if self._motion is not None else None
        if self.timing is not None and motion is not None:
            r = self.renderer
            pose = self.timing.pose_of_picture(pose, motion, r.true_head.camera.exposure_s * r.exposure_gain)
        image = self.renderer.render(pose, motion=motion)
        t = self._clock() if self._clock is not None else float(self.frames)
        self.frames += 1
        return Frame(image, t, f"sim:{self.renderer.world.name}#{self.frames - 1}")
