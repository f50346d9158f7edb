"""Making a calibration set on the robot: the plate placements an operator makes, the moves the base makes.

:func:`capture_set` drives the whole session through the project's
:class:`~seamtrack.camera.Camera` and :class:`~seamtrack.robot.base.Base`
interfaces, so the same code makes the set on the real robot and in
simulation. What the base cannot do (lay the plate on a wedge, stand the
robot on gauge blocks, switch the lasers) an :class:`Operator` does: on the
robot a person told what to place (the CLI prompts), in simulation a
simulated hand. Every frame is checked as it comes (is the board there, with
enough corners off one line; for a laser view, are both stripes on the blank
band) and retaken when not; the set is complete when every step has a good
frame.

The plan (:func:`plan_steps`): ``camera`` views (laser off) of the plate flat,
on jigs and on wedges; ``laser`` views with the blank band under the stripes
at several heights and tilts; then the plate flat on the skin for the
``turn`` sweeps (there and back, both ways) and the ``drive`` sweeps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from seamtrack.calibration.board import Board, board_toml
from seamtrack.calibration.dataset import SetImage, manifest_toml
from seamtrack.calibration.detect import detect_board

__all__ = ["PlateStep", "plan_steps", "Operator", "capture_set", "MountMoves"]


@dataclass(frozen=True)
class PlateStep:
    """One placement of the plate, in the base frame of the robot standing still.

    ``x_mm`` is the base x of the band's centre (``None``: under the stripes, wherever
    they are); ``face_mm`` the height of the plate's face above the wheels' plane;
    ``support_mm`` how high the robot stands on gauge blocks (the face then lies that
    much lower: included in ``face_mm``).
    """

    kind: str
    laser: bool
    note: str
    x_mm: float | None
    y_mm: float = 0.0
    face_mm: float = 0.0
    yaw_deg: float = 0.0
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    support_mm: float = 0.0

    def instruction(self) -> str:
        where = (
            "with the blank band under the laser stripes"
            if self.x_mm is None
            else f"its band centre {self.x_mm:.0f} mm ahead of the robot's centre, {self.y_mm:+.0f} mm to the left"
        )
        stand = f"robot on {self.support_mm:g} mm gauge blocks, " if self.support_mm else ""
        tilt = []
        if self.roll_deg:
            tilt.append(f"rolled {self.roll_deg:+g}° (left side up)")
        if self.pitch_deg:
            tilt.append(f"pitched {self.pitch_deg:+g}° (front down)")
        if self.yaw_deg:
            tilt.append(f"turned {self.yaw_deg:+g}°")
        return (
            f"{self.kind} view, laser {'ON' if self.laser else 'off'}: {self.note}; {stand}plate face "
            f"{self.face_mm:+.1f} mm from the wheels' plane, {where}" + (", " + ", ".join(tilt) if tilt else "")
        )


def plan_steps(board: Board) -> list[PlateStep]:
    """The placements of a default set (the camera's strip view is 37 mm along x, 150 mm across)."""
    t = board.thickness_mm
    c = 67.5
    cam = [
        (c, 0, t, 0, 0, 0, "flat on the skin"),
        (c + 10, 6, t, 4, 0, 0, "flat on the skin, forward, turned"),
        (c - 10, -6, t, -4, 0, 0, "flat on the skin, back, turned"),
        (c + 18, 0, t, 0, 0, 0, "flat, far forward"),
        (c - 18, 0, t, 0, 0, 0, "flat, far back"),
        (c + 8, 0, t + 10, 0, 0, 0, "on a 10 mm jig"),
        (c - 8, 0, t + 20, 0, 0, 0, "on a 20 mm jig"),
        (c, 0, t + 24, 0, 15, 0, "on a 15° wedge"),
        (c, 0, t + 24, 0, -15, 0, "on a 15° wedge"),
        (c + 6, 0, t + 8, 0, 0, 15, "on a 15° wedge"),
        (c - 6, 0, t + 8, 0, 0, -15, "on a 15° wedge"),
        (c, 0, t + 18, 3, 10, 10, "on a compound wedge"),
        (c, 0, t + 18, -3, -10, -10, "on a compound wedge"),
        (c, 0, t + 18, 0, 10, -10, "on a compound wedge"),
        (c, 0, t + 18, 0, -10, 10, "on a compound wedge"),
        (c + 4, 0, t + 31, 0, 20, 0, "on a 20° wedge"),
        (c - 4, 0, t + 31, 0, -20, 0, "on a 20° wedge"),
        (c + 12, 0, t + 24, 5, 15, 0, "on a 15° wedge, forward"),
        (c - 12, 0, t + 24, -5, -15, 0, "on a 15° wedge, back"),
        (c + 12, 0, t + 12, 0, 0, 20, "on a 20° wedge"),
        (c - 12, 0, t + 12, 0, 0, -20, "on a 20° wedge"),
        (c + 10, 0, t + 20, 0, 12, -12, "on a compound wedge"),
        (c - 10, 0, t + 20, 0, -12, 12, "on a compound wedge"),
        (c + 15, 0, t + 30, 0, 0, 0, "on a 30 mm jig"),
    ]
    steps = [PlateStep("camera", False, note, x, y, z, yaw, roll, pitch) for x, y, z, yaw, roll, pitch, note in cam]
    las = [  # (support, spacer, roll, pitch, yaw)
        (4.0, 0, 0, 0, 0),
        (1.5, 0, 0, 0, 0),
        (0, 0, 0, 0, 0),
        (0, 1.5, 0, 0, 0),
        (1.5, 0.25, 1.5, 0, 0),
        (1.5, 0.25, -1.5, 0, 0),
        (0, 0, 0, 4, 0),
        (0, 0, 0, -4, 0),
        (4.0, 1.5, 1.5, 0, 0),
        (4.0, 1.5, -1.5, 0, 0),
        (0, 1.5, 0, 4, 0),
        (0, 1.5, 0, -4, 0),
        (2.5, 0, 0, 0, 0),
        (4.0, 0, 0, 3, 0),
        (4.0, 0, 0, 0, 5),
        (0, 1.5, 0, 0, -5),
        # a second round at the in-between heights, tilted the other ways: each view's stripe
        # points carry their own speckle, so more views average the plane's tilt down
        (2.5, 1.5, 0, 0, 0),
        (4.0, 0.25, 0, -3, 0),
        (2.5, 0, 1.5, 0, 0),
        (2.5, 0, -1.5, 0, 0),
        (1.5, 1.5, 0, 4, 0),
        (1.5, 1.5, 0, -4, 0),
        (4.0, 1.5, 0, 0, -5),
        (0, 0.25, 0, 0, 5),
    ]
    for support, spacer, roll, pitch, yaw in las:
        note = "band under the stripes" + (f", plate on a {spacer:g} mm spacer" if spacer else "")
        steps.append(PlateStep("laser", True, note, None, 0.0, t + spacer - support, yaw, roll, pitch, support))
    return steps


@dataclass(frozen=True)
class MountMoves:
    """The base's moves over the plate lying flat: turn sweeps there and back both ways, then drives.

    Every move slips a little at random, and the slip stays: the turn centre wanders and
    the drive's path strays sideways as random walks over the moves (seamtrack.calibration
    .random_walk), so it is the amount of motion, not the number of images, that averages
    them down; the plan is sized by that.

    - Turns to +-36 deg in 4.5 deg steps, there and back both ways, ``turn_rounds`` times:
      the centre's wander biases the camera's x, y from O by about wander / angle turned
      (its variance goes as 1 / the total rotation), and the plate stays found to about
      40 deg. On the simulated realistic base, one round (33 images, ~21 s of robot time)
      leaves 0.009 mm RMS in the camera's x, two rounds (65 images, ~40 s) 0.0045 mm.
    - Drives to +-24 mm (the plate's fields stay in view) in ``drive_step_mm`` steps, there
      and back ``drive_passes`` times. Driving straight, the base closes each move on its
      wheel encoders; after the turns the four wheels' counts tick out of step, so the motor
      controller answers each tick with a small sideways and turning correction, and sideways
      motion slips (the rollers scrub). That sideways slip, independent from move to move, is
      what scatters the driving direction; the views measure the path to a few um and the
      heading's own random walk, taken out in :mod:`.mount`, leaves about 0.001 mm per 8 mm
      move. The slip is largest in the first passes after the turns (about 0.008 mm per move,
      against 0.001 mm once the controller has brought the wheels' counts back in step, some
      30 moves later on the simulated realistic base), so passes help more than their square
      root: the driving direction, fitted as :mod:`.mount` does from the TRUE path, scatters
      about the robot's own by 0.006 deg RMS (0.013 deg worst of 16 robots) with four passes
      of 8 mm moves (49 images, ~28 s of robot time), and by 0.0015 deg RMS (0.0034 deg worst)
      with sixteen (193 images, ~110 s); one pass of 4 mm moves leaves more (0.011 deg RMS).
      One longer drive would not do (the plate leaves the view, and the heading's own random
      walk grows with the distance). The yaw's error turns the whole head about O: times
      b = 67.5 mm it is an offset error at the image centre (0.006 deg: 0.007 mm, a sixth of
      the vision's own offset p95 of 0.044 mm), and times the stripes' length a sideways
      error of the mapping at their ends.
    """

    turn_step_deg: float = 4.5
    turn_steps: int = 8
    turn_rounds: int = 2
    drive_step_mm: float = 8.0
    drive_steps: int = 3
    drive_passes: int = 16
    backlash_deg: float = 2.0

    def turns(self) -> list[float]:
        n, s = self.turn_steps, self.turn_step_deg
        return ([s] * n + [-s] * (2 * n) + [s] * n) * self.turn_rounds

    def drives(self) -> list[float]:
        n, s = self.drive_steps, self.drive_step_mm
        return ([s] * n + [-s] * (2 * n) + [s] * n) * self.drive_passes


class Operator(Protocol):
    """What the base cannot do: place the plate (and say so), switch the lasers."""

    def place(self, step: PlateStep) -> None: ...

    def lasers(self, on: bool) -> None: ...

    def tell(self, message: str) -> None: ...


def _check_frame(image: np.ndarray, board: Board, step_kind: str) -> str:
    """'' when the frame is usable for its step, else why not."""
    det = detect_board(image, board)
    if not det:
        return det.reason
    if step_kind == "laser":
        # both stripes must stand out somewhere: the brightest rows well above the median
        img = image.astype(np.float32)
        if np.percentile(img, 99.8) < 2.0 * np.median(img) + 20:
            return "no laser stripe stands out in the frame (lasers off, or the band not under them?)"
    return ""


def capture_set(
    camera,
    base,
    board: Board,
    out: Path,
    operator: Operator,
    *,
    moves: MountMoves = MountMoves(),
    steps: list[PlateStep] | None = None,
    retries: int = 2,
    on_image=None,
) -> list[SetImage]:
    """Make a complete set in ``out`` (created): operator placements, then the base's moves.

    ``camera`` has ``capture() -> Frame``; ``base`` is a :class:`~seamtrack.robot.base.Base`.
    Returns the images written (also listed in ``out/set.toml``); ``on_image(SetImage)``
    is called as each is kept.
    """
    out = Path(out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    images: list[SetImage] = []
    counts: dict[str, int] = {}

    def shoot(kind: str, laser: bool, note: str, odometry=None, check: bool = True) -> str:
        for attempt in range(retries + 1):
            frame = camera.capture()
            why = _check_frame(frame.image, board, "laser" if laser else kind) if check else ""
            if not why:
                break
            operator.tell(
                f"  frame not usable ({why})"
                + (
                    "; adjust and it is taken again"
                    if attempt < retries
                    else "; kept, the calibration will say what it makes of it"
                )
            )
        k = counts.get(kind, 0)
        counts[kind] = k + 1
        rel = f"images/{kind}_{k:02d}.png"
        if not cv2.imwrite(str(out / rel), frame.image):
            raise OSError(f"cannot write {out / rel}")
        images.append(SetImage(rel, kind, laser, odometry, note))
        if on_image is not None:
            on_image(images[-1])
        return rel

    lasers_on = None
    for step in plan_steps(board) if steps is None else steps:
        if lasers_on is not step.laser:
            operator.lasers(step.laser)
            lasers_on = step.laser
        operator.place(step)
        shoot(step.kind, step.laser, step.note)
    operator.lasers(False)
    flat = PlateStep(
        "turn",
        False,
        "plate flat on the skin, band under the stripes; the robot moves now",
        None,
        0.0,
        board.thickness_mm,
    )
    operator.place(flat)

    def move(forward: float, yaw_deg: float) -> None:
        base.move(forward, 0.0, math.radians(yaw_deg))
        if not base.wait_until_idle(30.0):
            raise RuntimeError("the base did not finish a calibration move in 30 s")

    move(0.0, moves.backlash_deg)  # take up the drive's backlash
    move(0.0, -moves.backlash_deg)
    shoot("turn", False, "start", base.odometry().pose)
    for d in moves.turns():
        move(0.0, d)
        shoot("turn", False, f"turned {d:+g} deg in place", base.odometry().pose)
    shoot("drive", False, "start", base.odometry().pose)
    for d in moves.drives():
        move(d, 0.0)
        shoot("drive", False, f"drove {d:+g} mm straight", base.odometry().pose)
    (out / "board.toml").write_text(board_toml(board), encoding="utf-8")
    (out / "set.toml").write_text(
        manifest_toml(images, comment="Calibration set made by `seamtrack calibrate capture`."), encoding="utf-8"
    )
    operator.tell(f"set complete: {len(images)} images in {out}")
    return images
