"""The mission loop: serial link = direct link, the reference run completes, faults stop the wheels.

Why the serial and the direct runs are compared with the tolerances below
(docs/protocol.md, seamtrack/robot/protocol.py):

- Odometry crosses the wire as integer encoder counts (ODOMETRY ``i32
  counts[4]``, cumulative, wrapping): no rounding at all. Both bases
  integrate the *same* counts with the same DeadReckoner, so the odometry
  heading (the sum of the count increments' yaw) agrees to float rounding.
- Where they can differ is when the counts are sampled: the host integrates
  each ODOMETRY frame (every 10 ms of MCU time), the direct base every second
  5 ms tick and at every ``odometry()`` call, on its own clock; the links'
  clocks drift apart by tens of ms over a run (the host learns that a move
  ended from STATUS frames). The reckoner takes each increment as one
  constant twist (an arc), which is off the path actually driven by at most
  (translation in the step) x (rotation in the step); the translation in one
  10 ms step is at most max_speed x 10 ms = 1.5 mm, so over one image's moves
  each base's odometry is within 1.5 mm x |total yaw| of the driven path, and
  the two within twice that. The offsets add up from image to image; that
  sum, plus 0.05 mm for rounding, is the odometry tolerance (seen: 0.14 mm,
  all of it from the first image's 20° turn between sideways moves).
- The commands are f32 on the wire (MOVE ``f32 forward, left, yaw``): a
  relative error of 2**-24 = 6e-8, i.e. < 1e-5 mm and < 1e-7 rad on any move
  here, < 1e-4 mm over the moves of a short run. Noise-free, that and when
  each move closes are all that separate the two links' true poses: a move
  closes on the first 5 ms plant tick after the encoder pose has settled
  within its tolerance (robot/motion.py, MoveTuning), and a command 6e-8
  off, or a pose a hair different, can put that on the next tick. The robot
  is then closing at most at gain x tolerance (8/s x 0.25 mm = 2 mm/s), so
  one tick moves it at most 0.01 mm. The ``ideal`` test allows that per
  move, summed over the run, on the true position (a rotation closing a tick
  apart would show in the odometry's heading, held to 1e-6 rad), the case of
  every image identical, and the decisions equal within those figures (they
  come from images rendered at poses so close that only the odd grey level
  rounds the other way; seen: 5e-4 mm, 1e-6 rad).
- With slip noise (``realistic``) the plant draws random slip at every tick
  the wheels turn. The host learns that a move has ended from a STATUS frame
  and advances the lockstep clock in SIM_STEP quanta, so the wheels spin down
  over a slightly different number of ticks, and the random streams fall out
  of step: the true poses differ by a fraction of one move's random slip
  (seen on seeds 1-5, six images: at most 0.17 mm and 0.07°). The test then
  asks for the same case sequence and the same kinds of decisions, and poses
  within 0.5 mm and 0.3° — about three times what was seen, below the move
  closing tolerance of two moves (0.25 mm, 0.002 rad each), and far below
  anything that changes what the stepwise method does next.
"""

from __future__ import annotations

import inspect
import json
import math

import pytest
from click.testing import CliRunner

from seamtrack.assembly import make_controller
from seamtrack.camera import Camera, CameraError
from seamtrack.cli import main
from seamtrack.messages import Decision, Drive, Move, SeamAhead
from seamtrack.mission import MissionParams, run_mission
from seamtrack.robot.config import load_robot_config
from seamtrack.robot.motion import MoveTuning
from seamtrack.sensor.config import load_sensor_config
from seamtrack.sim.rig import build_sim_rig
from seamtrack.sim.slip_base import SlipBase
from seamtrack.sim.world_file import load_world

WORLD = load_world("paper-sawtooth")
HEAD = load_sensor_config(None)
ROBOT = load_robot_config(None)
SHORT = MissionParams(max_images=6)


def _mission(link: str, noise: str, seed: int, params: MissionParams = SHORT):
    with build_sim_rig(WORLD, HEAD, ROBOT, noise=noise, seed=seed, link=link) as rig:
        ctl = make_controller("stepwise", HEAD, True, ROBOT.limits)
        return run_mission(rig.camera, rig.base, ctl, HEAD, params=params, observer=rig.observer)


def _case(rec) -> str:
    return rec.measurement.case


# one plant tick at the speed a move closes at, gain x tolerance (robot/motion.py, MoveTuning)
_TUNING = MoveTuning()
_TICK_S = inspect.signature(SlipBase).parameters["step_s"].default
CLOSE_TICK_MM = _TUNING.gain * _TUNING.tol_mm * _TICK_S
ODOM_STEP_MM = ROBOT.limits.max_speed_mm_s * 0.01  # the most the robot rolls between two 10 ms samples


def _sampling_bound_mm(decision: Decision) -> float:
    """How far apart the two links' odometry can drift over one image's moves (module docstring)."""
    psi = sum(abs(a.yaw) for a in decision.actions if isinstance(a, Move))
    return 2.0 * ODOM_STEP_MM * psi


def _dxy(p, q) -> float:
    return math.hypot(p.x - q.x, p.y - q.y)


def _dyaw(p, q) -> float:
    return abs(math.remainder(p.yaw - q.yaw, 2 * math.pi))


def test_serial_link_gives_the_direct_result_noise_free():
    direct, serial = _mission("direct", "ideal", 1), _mission("serial", "ideal", 1)
    assert direct.ended == serial.ended == "limit"
    assert len(direct.records) == len(serial.records) == SHORT.max_images
    assert [_case(r) for r in direct.records] == [_case(r) for r in serial.records]
    bound = 0.05
    xy_tol, yaw_tol = 1e-4, 1e-6  # f32 commands (module docstring), then one closing tick per move
    for a, b in zip(direct.records, serial.records, strict=True):
        # the same plant under the same commands: the same truth and the same decisions
        assert _dxy(a.truth.pose, b.truth.pose) <= xy_tol and _dyaw(a.truth.pose, b.truth.pose) <= yaw_tol
        assert a.measurement.case == b.measurement.case
        assert len(a.decision.actions) == len(b.decision.actions)
        for u, v in zip(a.decision.actions, b.decision.actions, strict=True):
            assert type(u) is type(v)
            assert (u.forward_mm, u.left_mm) == pytest.approx((v.forward_mm, v.left_mm), abs=max(1e-4, xy_tol))
            assert u.yaw == pytest.approx(v.yaw, abs=max(1e-5, yaw_tol))
        # a translation may close a tick apart; a rotation closing a tick apart would show in the
        # odometry's heading too, which is held to 1e-6 rad below, so the yaw bound stays
        xy_tol += CLOSE_TICK_MM * sum(isinstance(m, Move) for m in a.decision.actions)
        # odometry: the same counts, sampled per image vs per 10 ms frame (module docstring)
        assert _dyaw(a.odometry.pose, b.odometry.pose) <= 1e-6
        assert _dxy(a.odometry.pose, b.odometry.pose) <= bound, (a.index, bound)
        bound += _sampling_bound_mm(a.decision)


def test_serial_link_gives_the_direct_result_with_slip_noise():
    # realistic wheels and images, but no speckle: speckle belongs to the skin
    # (issue 13), so two runs a tenth of a mm apart would see two patterns and
    # differ by the vision's single-frame noise, which is not what the link adds
    from dataclasses import replace

    from seamtrack.sim.noise import PROFILES

    no_speckle = replace(PROFILES["realistic"], speckle=0.0)
    direct, serial = _mission("direct", no_speckle, 1), _mission("serial", no_speckle, 1)
    assert direct.ended == serial.ended == "limit"
    assert [_case(r) for r in direct.records] == [_case(r) for r in serial.records]
    for a, b in zip(direct.records, serial.records, strict=True):
        assert [type(x) for x in a.decision.actions] == [type(x) for x in b.decision.actions]
        assert (a.decision.search, a.decision.finished, a.decision.lost) == (
            b.decision.search,
            b.decision.finished,
            b.decision.lost,
        )
        assert _dxy(a.truth.pose, b.truth.pose) <= 0.5 and _dyaw(a.truth.pose, b.truth.pose) <= math.radians(0.3)
        assert _dxy(a.odometry.pose, b.odometry.pose) <= 0.5
        assert _dyaw(a.odometry.pose, b.odometry.pose) <= math.radians(0.3)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_default_run_completes_the_reference_piece(tmp_path, seed):
    """`seamtrack run` with its defaults (stepwise, paper-sawtooth, realistic): once round, every corner passed."""
    r = CliRunner().invoke(
        main, ["run", "--seed", str(seed), "--json", "--no-record", "--no-log", "--out", str(tmp_path / "run")]
    )
    assert r.exit_code == 0, r.output
    s = json.loads(next(line for line in reversed(r.output.splitlines()) if line.startswith("{")))
    assert (s["world"], s["controller"], s["noise"], s["seed"]) == ("paper-sawtooth", "stepwise", "realistic", seed)
    assert s["completed"] and not s["lost"], (s["ended"], s["reason"])
    assert s["corners"]["total"] == 9 and s["corners"]["passed"] == 9


# --- faults and Ctrl-C -----------------------------------------------------------------------------


class FailingCamera(Camera):
    """The simulated camera, raising ``exc`` at capture number ``at`` (1-based)."""

    def __init__(self, camera, at: int, exc: BaseException) -> None:
        self.camera, self.at, self.exc, self.n = camera, at, exc, 0

    def capture(self):
        self.n += 1
        if self.n == self.at:
            raise self.exc
        return self.camera.capture()

    def close(self) -> None:
        self.camera.close()


class SpyBase:
    """A base that logs the calls that move or stop the wheels."""

    def __init__(self, base) -> None:
        self.base, self.calls = base, []

    def __getattr__(self, name):
        attr = getattr(self.base, name)
        if name in ("move", "drive", "stop"):

            def logged(*args, **kw):
                self.calls.append(name)
                return attr(*args, **kw)

            return logged
        return attr


class DriveForward:
    """A continuous controller that only drives ahead: the wheels are turning when the fault comes."""

    name = "drive-forward"
    continuous = True

    def decide(self, m, pose) -> Decision:
        return Decision((Drive(60.0, 0.0, 0.0),), note="ahead")


@pytest.mark.parametrize("link", ["direct", "serial"])
@pytest.mark.parametrize("exc,ended", [(CameraError("cable pulled"), "fault"), (KeyboardInterrupt(), "interrupted")])
def test_camera_fault_and_ctrl_c_stop_the_wheels_and_keep_the_records(link, exc, ended):
    with build_sim_rig(WORLD, HEAD, ROBOT, noise="realistic", seed=1, link=link) as rig:
        base = SpyBase(rig.base)
        camera = FailingCamera(rig.camera, at=8, exc=exc)
        result = run_mission(camera, base, DriveForward(), HEAD, observer=rig.observer)

        assert result.ended == ended
        if ended == "fault":
            assert "camera" in result.reason and "cable pulled" in result.reason
        # the seven images before the fault are kept, with their truth
        assert len(result.records) == 7
        assert [r.index for r in result.records] == list(range(7))
        assert all(r.truth is not None for r in result.records)
        assert result.records[-1].odometry.pose.x > result.records[0].odometry.pose.x + 5.0  # it was moving
        # stop was the last thing the mission asked of the base
        assert base.calls[-1] == "stop" and "drive" in base.calls
        # ... and the wheels do stop: after the ramp down the robot stays where it is
        rig.base.wait(1.0)
        p0 = rig.plant.true_pose
        rig.base.wait(1.0)
        p1 = rig.plant.true_pose
        assert _dxy(p0, p1) < 1e-3 and _dyaw(p0, p1) < 1e-6
        assert max(abs(w) for w in rig.plant.wheel_speeds) < 1e-2


def test_a_fault_in_the_first_capture_still_stops_the_base():
    with build_sim_rig(WORLD, HEAD, ROBOT, noise="ideal", seed=1) as rig:
        base = SpyBase(rig.base)
        result = run_mission(
            FailingCamera(rig.camera, at=1, exc=CameraError("no device")),
            base,
            DriveForward(),
            HEAD,
            observer=rig.observer,
        )
    assert result.ended == "fault" and result.records == []
    assert base.calls == ["stop"]


# --- stop requests (issue 11 items 1, 3) ----------------------------------------------------------


@pytest.mark.parametrize("link", ["direct", "serial"])
def test_a_stop_request_while_an_image_is_logged_ends_the_run_and_stops_the_wheels(link):
    """The request comes from inside the log's hook (where a Ctrl-C was once swallowed): the
    emergency stop acts at once, the loop ends at its next check, the images so far are kept."""
    from seamtrack.stopping import StopSwitch

    stop = StopSwitch()

    def on_frame(rec, frame):
        if rec.index == 4:
            stop.request("test: stop while logging")

    with build_sim_rig(WORLD, HEAD, ROBOT, noise="realistic", seed=1, link=link) as rig:
        base = SpyBase(rig.base)
        result = run_mission(
            rig.camera, base, DriveForward(), HEAD, observer=rig.observer, on_frame=on_frame, stop=stop
        )
        assert result.ended == "interrupted" and result.reason == "test: stop while logging"
        assert [r.index for r in result.records] == list(range(5))
        # no motion command after the request: the last drive came before image 4 was logged
        assert base.calls.count("drive") == 4 and base.calls[-1] == "stop"
        rig.base.wait(1.0)  # the ramp to rest
        p0 = rig.plant.true_pose
        rig.base.wait(1.0)
        assert _dxy(p0, rig.plant.true_pose) < 1e-3


def test_a_stop_requested_before_the_mission_never_moves_the_robot():
    from seamtrack.stopping import StopSwitch

    stop = StopSwitch()
    stop.request("asked during set-up")
    with build_sim_rig(WORLD, HEAD, ROBOT, noise="ideal", seed=1) as rig:
        base = SpyBase(rig.base)
        result = run_mission(rig.camera, base, DriveForward(), HEAD, observer=rig.observer, stop=stop)
    assert result.ended == "interrupted" and result.records == []
    assert "drive" not in base.calls and "move" not in base.calls


# --- a run that never sees a seam (issue 11, item 16) ------------------------------------------
@pytest.mark.parametrize("controller", ["stepwise", "continuous"])
def test_a_run_that_never_sees_a_seam_ends_lost_saying_so_not_finished(controller):
    # seamless skin: the stepwise search ends at once ("the seam has ended"); the continuous
    # tracker waits for a seam that never comes. Neither finished anything.
    world = load_world("plain")
    params = MissionParams(no_seam_timeout_s=2.0)
    with build_sim_rig(world, HEAD, ROBOT, noise="realistic", seed=1) as rig:
        ctl = make_controller(controller, HEAD, False, ROBOT.limits)
        r = run_mission(rig.camera, rig.base, ctl, HEAD, params=params, observer=rig.observer)
    assert all(rec.measurement.case == "none" for rec in r.records)
    assert r.ended == "lost" and not r.completed
    assert r.reason.startswith(f"no seam seen in any of the {len(r.records)} images")
    if controller == "continuous":  # its wait ends at the first frame past the timeout (simulated clock)
        assert params.no_seam_timeout_s < r.records[-1].t_s <= params.no_seam_timeout_s + params.frame_period_s + 1e-6


class ExpectsTheSeam:
    """A continuous controller that drives ahead and says where it expects the seam: a
    line along odom x at y = 0 (the mission must hand it to the next picture's vision)."""

    name = "expects-the-seam"
    continuous = True

    def decide(self, m, pose) -> Decision:
        return Decision((Drive(60.0, 0.0, 0.0),), note="ahead", seam_ahead=SeamAhead(70.0, 0.0, 0.0, 0.001))


def test_the_seam_a_controller_expects_reaches_the_next_pictures_vision_placed_by_odometry():
    from seamtrack.vision import measure

    calls = []

    def spy(image, head, **kw):
        calls.append(kw.get("seam_hint"))
        return measure(image, head, **kw)

    with build_sim_rig(WORLD, HEAD, ROBOT, noise="ideal", seed=1) as rig:
        result = run_mission(
            rig.camera,
            rig.base,
            ExpectsTheSeam(),
            HEAD,
            observer=rig.observer,
            params=MissionParams(max_images=4),
            measure_fn=spy,
        )
    assert len(result.records) == 4
    # the first picture comes before any decision: no hint; each later one has the last
    # decision's line in the base frame of the odometry pose that picture was taken at (not the
    # pose the decision was made at: the robot drove between)
    assert calls[0] is None and all(h is not None for h in calls[1:])
    for rec, hint in zip(result.records[1:], calls[1:], strict=True):
        expected = SeamAhead(70.0, 0.0, 0.0, 0.001).hint_at(rec.odometry.pose)
        assert hint == expected
        assert rec.measurement.seam_hint == expected  # recorded with the picture, for its replay
