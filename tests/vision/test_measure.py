"""measure(): the case, θ and offsets, input checks, the JSON shape."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.vision import measure


def test_single_seam_theta_and_offset_match_truth_on_ideal_frames(head, render_frame, seam_pose):
    pose = seam_pose("straight", 700.0, 23.0, -18.0)
    img, truth, _ = render_frame("straight", pose, "ideal", 0)
    m = measure(img, head)
    assert m.case == truth.case == "single"
    (s,), (t,) = m.seams, truth.seams
    assert s.theta_source == "ambient"
    # the ambient line covers ~40 mm with gap centres good to ~0.02 mm: the direction
    # is good to a few hundredths of a degree; 0.1 deg leaves a margin
    assert math.degrees(abs(s.theta - t.theta)) < 0.1
    # no calibration error on the ideal profile: crossings good to ~0.02 mm
    assert s.offset_mm == pytest.approx(t.offset_mm, abs=0.05)
    assert s.offset_at_o_mm == pytest.approx(t.offset_at_o_mm, abs=0.1)  # 70 mm lever on <0.1 deg


def test_offset_at_is_consistent_with_the_reported_offsets(head, render_frame, seam_pose):
    img, _, _ = render_frame("straight", seam_pose("straight", 700.0, -31.0, 12.0), "realistic", 3)
    (s,) = measure(img, head).seams
    assert s.offset_at(head.image_centre_x_mm) == pytest.approx(s.offset_mm, abs=1e-9)
    assert s.offset_at(0.0) == pytest.approx(s.offset_at_o_mm, abs=1e-9)
    for c in s.crossings:  # the line passes through its crossings' centroid
        assert abs(s.offset_at(c.x_mm) - c.y_mm) < 0.1


def test_stripes_only_still_give_a_direction(head, render_frame, seam_pose):
    pose = seam_pose("straight", 700.0, 15.0, 5.0)
    img, truth, _ = render_frame("straight", pose, "realistic", 4)
    m = measure(img, head, use_ambient=False)
    (s,) = m.seams
    assert s.theta_source == "stripes"
    # two crossings 5 mm apart, each good to ~0.03 mm: atan(0.06 / 5) ~ 0.7 deg at worst
    assert math.degrees(abs(s.theta - truth.seams[0].theta)) < 1.5


def test_acute_corner_is_a_double_case_with_the_next_leg_first(head, render_frame):
    # the paper sawtooth's 50 deg corner at (1608.7, 700), robot along the zig-zag edge
    pose = Pose2(1560.0, 650.0, math.radians(40.0))
    img, truth, _ = render_frame("paper-sawtooth", pose, "realistic", 2)
    m = measure(img, head)
    assert truth.case == m.case == "double"
    assert len(m.seams) == 2
    first, second = m.seams
    assert abs(first.theta - math.pi / 2) > abs(second.theta - math.pi / 2)
    assert math.degrees(abs(first.theta - truth.seams[0].theta)) < 0.5


@pytest.mark.parametrize("seed", range(4))
def test_seamless_skin_gives_case_none_with_a_reason(head, render_frame, seed):
    rng = np.random.default_rng(100 + seed)
    pose = Pose2(float(rng.uniform(-300, 1300)), float(rng.uniform(-40, 40)), float(rng.uniform(-3.1, 3.1)))
    img, _, _ = render_frame("plain", pose, "realistic", seed)
    m = measure(img, head)
    assert m.case == "none" and not m and m.seams == ()
    assert "no stripe crosses a seam" in m.reason


def _blank(head, value):
    return np.full((head.camera.height, head.camera.width), value, np.uint16)


def test_black_frame_is_none_dark(head):
    m = measure(_blank(head, 0), head)
    assert m.case == "none" and "dark" in m.reason


def test_saturated_frame_is_none_saturated(head):
    m = measure(_blank(head, head.camera.max_value), head)
    assert m.case == "none" and "saturated" in m.reason


def test_ambient_only_frame_is_none_no_laser(head):
    rng = np.random.default_rng(5)
    img = (250 + rng.normal(0, 6, (head.camera.height, head.camera.width))).astype(np.uint16)
    m = measure(img, head)
    assert m.case == "none" and "no laser stripe" in m.reason


@pytest.mark.parametrize(
    "bad, error",
    [
        ([[1, 2], [3, 4]], TypeError),
        ("image.png", TypeError),
        (np.zeros((256, 1024), np.float32), TypeError),
        (np.zeros((256, 1024, 3), np.uint16), ValueError),
        (np.zeros((255, 1024), np.uint16), ValueError),
        (np.zeros((0, 0), np.uint16), ValueError),
    ],
)
def test_bad_input_raises_a_clear_error(head, bad, error):
    with pytest.raises(error, match="image"):
        measure(bad, head)


def test_json_has_the_truth_files_shape(head, render_frame, seam_pose):
    img, truth, _ = render_frame("straight", seam_pose("straight", 400.0, 10.0, 0.0), "realistic", 0)
    out = json.loads(json.dumps(measure(img, head).to_json(), allow_nan=False))
    ref = truth.to_json()
    assert set(ref) - {"pose"} <= set(out)
    for key in ("theta_deg", "offset_mm", "offset_at_o_mm", "crossings"):
        assert key in out["seams"][0]
    for key in ("stripe", "y_mm", "gap_mm", "flush_mm"):
        assert key in out["seams"][0]["crossings"][0]


def test_unknown_direction_is_null_in_json(head, render_frame):
    # one stripe crosses each leg near the corner; without ambient light the legs'
    # directions are unknown. Each break is a groove's (the stripe's light gone,
    # not dimmed), so it counts though it has no angle, gap or partner
    pose = Pose2(1560.0, 650.0, math.radians(40.0))
    img, _, _ = render_frame("paper-sawtooth", pose, "realistic", 2)
    out = measure(img, head, use_ambient=False).to_json()
    assert out["case"] == "double"
    assert any(s["theta_deg"] is None for s in out["seams"])


def test_measurement_logs_the_stripe_points_and_stage_times(head, render_frame, seam_pose):
    img, _, _ = render_frame("straight", seam_pose("straight", 400.0, 10.0, 0.0), "realistic", 0)
    m = measure(img, head)
    assert {s.laser for s in m.stripes} == set(head.laser_names)
    assert all(s.n_points > 500 and s.points.shape == (s.n_points, 3) for s in m.stripes)
    t = m.timing
    assert t.total >= t.stripes + t.profiles + t.crossings + t.lines - 1e-9 > 0


def test_vision_never_imports_the_simulator():
    src = Path(__file__).resolve().parents[2] / "src" / "seamtrack" / "vision"
    pattern = re.compile(r"^\s*(from|import)\s+seamtrack\.sim\b", re.M)
    for path in src.glob("*.py"):
        assert not pattern.search(path.read_text()), path.name
    code = (
        "import sys, seamtrack.vision; "
        "bad = [m for m in sys.modules if m.startswith('seamtrack.sim')]; "
        "sys.exit(1 if bad else 0)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


# --- input checks of issue 11, item 16 ------------------------------------------------------------
def test_no_head_is_a_clear_type_error(head):
    with pytest.raises(TypeError, match="head must be a SensorHead"):
        measure(np.zeros((head.camera.height, head.camera.width), np.uint16), None)


@pytest.mark.filterwarnings("ignore:the matrix subclass:PendingDeprecationWarning")
def test_an_np_matrix_is_measured_as_its_array(head, render_frame, seam_pose):
    img, _, _ = render_frame("straight", seam_pose("straight", 400.0, 10.0, 0.0), "realistic", 0)
    want = measure(img, head).to_json()
    got = measure(np.asmatrix(img), head).to_json()
    for m in (want, got):
        m.pop("timing_ms", None)
    assert got == want


def test_a_masked_array_is_refused_unless_nothing_is_masked(head, render_frame, seam_pose):
    img, _, _ = render_frame("straight", seam_pose("straight", 400.0, 10.0, 0.0), "realistic", 0)
    mask = np.zeros(img.shape, bool)
    assert measure(np.ma.masked_array(img, mask), head).case == measure(img, head).case
    mask[100:110, 500:520] = True
    with pytest.raises(ValueError, match="masked"):
        measure(np.ma.masked_array(img, mask), head)


def test_pixels_above_the_heads_bit_depth_are_refused(head, render_frame, seam_pose):
    # a 10-bit frame scaled to 16 bits (a camera set to 16-bit output, the head file saying 10)
    img, _, _ = render_frame("straight", seam_pose("straight", 400.0, 10.0, 0.0), "realistic", 0)
    assert int(img.max()) <= head.camera.max_value
    with pytest.raises(ValueError, match=f"above the head's {head.camera.bit_depth}-bit camera"):
        measure((img.astype(np.uint32) * 64).astype(np.uint16), head)
