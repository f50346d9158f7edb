"""Truth-based evaluation: position and angle errors, straight runs, coverage, corners."""

import math

import pytest

from seamtrack.evaluate import ImageEval, corners_passed, coverage, evaluate_pose, following
from seamtrack.geometry import Pose2
from seamtrack.sim.world_file import load_world

STRAIGHT = load_world("straight")
SAW = load_world("paper-sawtooth")


def test_position_errors_are_distances_to_the_seam_at_o_and_at_the_image_centre():
    e = evaluate_pose(STRAIGHT, Pose2(500.0, 3.0, math.radians(2.0)), 70.0)
    assert e.position_error_at_o_mm == pytest.approx(3.0, abs=1e-4)  # float32 field: 0.1 um
    assert e.position_error_mm == pytest.approx(3.0 + 70.0 * math.sin(math.radians(2.0)), abs=1e-4)
    assert math.degrees(e.angle_error) == pytest.approx(2.0)
    assert e.straight


def test_near_a_leg_end_or_far_askew_is_not_a_straight_run():
    assert not evaluate_pose(STRAIGHT, Pose2(60.0, 0.0, 0.0), 70.0).straight  # 60 mm from the seam's start
    assert not evaluate_pose(STRAIGHT, Pose2(900.0, 0.0, math.radians(35.0)), 70.0).straight


def test_a_smooth_bend_is_not_a_straight_run():
    curve = load_world("curve")
    seam = curve.seams[0]
    arc = next(p for p in seam.pieces if type(p).__name__ == "Arc")
    s = arc.s0 + arc.length / 2
    p, t = seam.point_at(s), seam.tangent_at(s)
    assert not evaluate_pose(curve, Pose2(p[0], p[1], math.atan2(t[1], t[0])), 70.0).straight


def test_the_approach_is_left_out_until_on_the_seam_and_50_mm_further():
    evals = [
        ImageEval(0, 0, s, 1.0, d, 0.0, True)
        for s, d in [(100, 40.0), (110, 10.0), (120, 4.0), (150, 1.0), (169, 0.5), (171, 0.2), (200, 0.1)]
    ]
    assert following(evals) == [False, False, False, False, False, True, True]


def test_coverage_counts_the_seam_within_5_mm_of_a_reading():
    cov = coverage(STRAIGHT, [100.0, 200.0])
    # two readings cover 2 x 10 mm (one grid step of 0.5 mm more at each window's closed end)
    assert cov["measured_mm"] == pytest.approx(21.0, abs=1.0)
    assert cov["fraction"] == pytest.approx(cov["measured_mm"] / 2000.0)


def test_a_seam_read_everywhere_is_covered_once_and_no_more():
    # a closed loop whose length is no multiple of the 0.5 mm grid, read every 2 mm: all of it
    # is covered, and the last, shorter grid cell counts only as far as the seam goes
    seam = SAW.seams[0]
    assert seam.length % 0.5 > 0.01
    cov = coverage(SAW, [float(s) for s in range(0, int(seam.length), 2)])
    assert cov["measured_mm"] == pytest.approx(seam.length, abs=1e-9)
    assert cov["fraction"] <= 1.0


def test_a_corner_counts_as_passed_once_the_next_leg_is_followed():
    ok = ImageEval(0, 2, 800.0, 0.2, 0.2, 0.0, True)
    before = ImageEval(0, 1, 600.0, 0.2, 0.2, 0.0, True)
    res = corners_passed(SAW, [before, ok, ok])
    assert res["total"] == 9 and res["passed"] == 1
    assert corners_passed(SAW, [ok, ok])["passed"] == 0  # never on the leg before it
