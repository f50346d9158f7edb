"""Marks on the paint are no seams: a reflectance change has no depth.

A marker-ink line or a scuff darkens the paint's return, the laser's and the
hangar light's alike, and the stripe runs on through it at the panels'
height, dimmed. A groove takes the stripe's light away from the panels'
row: it falls onto the floor and walls, a depth below. The frames here are
rendered, and a seeded mark is laid over their irradiance
(:func:`seamtrack.sim.clutter.clutter_frame`). The mark scales the paint's
return as ink does, before the sensor's noise. It must not count as a gap,
and a dark line that only the ambient image shows, joining nothing, must not
count as a seam. The real grooves beside such marks, shallow lit sealant
floors among them, are still read.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from seamtrack.geometry import Pose2
from seamtrack.sim.clutter import Mark, clutter_frame
from seamtrack.sim.noise import PROFILES
from seamtrack.sim.render import Renderer
from seamtrack.vision import measure
from seamtrack.vision.ambient_detect import find_dark_lines
from seamtrack.vision.ambient_trace import ambient_level


def _mm_per_px(head) -> float:
    return float(head.T_base_cam.t[2]) / head.camera.fx


def _line_across(
    head, y_mm: float, angle_deg: float, length_mm: float
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Image end points of a straight mark crossing both stripes at lateral position
    ``y_mm`` (base frame, at the stripes' mean x), ``angle_deg`` from the stripes'
    direction in the skin plane, ``length_mm`` long."""
    x_mid = float(np.mean([las.x_mm for las in head.lasers]))
    a = math.radians(angle_deg)
    d = np.array([math.sin(a), -math.cos(a)])  # from +y (the stripes' direction) towards +x by angle a
    p = np.array([x_mid, y_mm])
    ends = np.array([p - 0.5 * length_mm * d, p + 0.5 * length_mm * d])
    px = head.project_base(np.column_stack([ends, np.zeros(2)]))
    return (float(px[0, 0]), float(px[0, 1])), (float(px[1, 0]), float(px[1, 1]))


def _inked(renderer, pose, marks):
    img = clutter_frame(renderer, pose, marks)
    img.setflags(write=False)
    return img


# Ink keeps 15-50 % of the paint's return (coloured and black markers under a red
# laser; the darkest black marker, under a tenth, is the declared limit); 0.5-1 mm wide.
@pytest.mark.parametrize(
    "keep, width_mm, angle_deg, y_mm, seed",
    [
        (0.2, 0.9, 90.0, 20.0, 1),  # across the stripes, as a seam would be met
        (0.3, 0.7, 55.0, -15.0, 2),  # obliquely, as h1's ink line
        (0.15, 1.0, 125.0, 35.0, 3),
        (0.4, 0.6, 70.0, -40.0, 4),
    ],
)
def test_an_ink_line_across_the_stripes_is_no_crossing(head, keep, width_mm, angle_deg, y_mm, seed):
    # on seamless skin: the stripes' breaks there hold the stripe, dimmed, at the
    # panels' height (no depth), so no break counts as a gap and no line is made
    r = Renderer(_plain(), head, "realistic", seed=seed)
    pose = Pose2(300.0 + 40.0 * seed, 150.0, 0.2 * seed)
    p0, p1 = _line_across(head, y_mm, angle_deg, 40.0)
    mark = Mark("ink", p0, p1, width_mm / _mm_per_px(head), -(1.0 - keep))
    m = measure(_inked(r, pose, [mark]), head)
    assert m.case == "none" and m.seams == ()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_seam_next_to_an_ink_line_is_still_the_only_line(head, seam_pose, seed):
    # the seam (a groove) is crossed by both stripes; an ink line 25 mm beside it,
    # obliquely across both, is not: the case stays single, one line
    r = Renderer(_world("straight"), head, "realistic", seed=seed)
    pose = seam_pose("straight", 300.0 + 200.0 * seed, 3.0 * seed - 6.0, 0.0)
    p0, p1 = _line_across(head, 25.0 if seed % 2 else -25.0, 60.0 + 20.0 * seed, 30.0)
    mark = Mark("ink", p0, p1, 0.8 / _mm_per_px(head), -0.8)
    m = measure(_inked(r, pose, [mark]), head)
    assert m.case == "single" and len(m.seams) == 1
    (s,) = m.seams
    assert len(s.crossings) == 2 and abs(s.offset_mm) < 2.0


@pytest.mark.parametrize("depth_mm, seed", [(0.5, 1), (0.8, 2), (2.0, 3)])
def test_a_groove_with_a_lit_floor_is_still_a_crossing(head, seam_pose, depth_mm, seed):
    # a sealant floor 0.5-0.8 mm down (or a primer floor 2 mm down) returning 30 % of the
    # paint's light: the stripe's light in the gap lies 0.5 mm or more below the panels,
    # five times the depth the mark test allows (0.1 mm), so each stripe still crosses it
    prof = replace(PROFILES["realistic"], floor_reflectance=0.3, groove_depth_mm=depth_mm)
    r = Renderer(_world("straight"), head, prof, seed=seed)
    pose = seam_pose("straight", 500.0 + 100.0 * seed, 10.0 * seed - 20.0, 5.0)
    m = measure(r.render(pose), head)
    assert m.case == "single"
    assert {c.stripe for c in m.seams[0].crossings} == set(head.laser_names)


@pytest.mark.parametrize(
    "p0, p1, seed",
    [((-20, 200), (200, 265), 1), ((-20, 60), (150, -5), 1), ((1040, 50), (800, -10), 1), ((-20, 205), (130, 262), 3)],
)
def test_a_dark_line_seen_in_passing_by_the_ambient_image_is_no_seam(head, p0, p1, seed):
    # an ink line cutting a corner of the view (image pixels), ahead of or behind the
    # stripes: it runs out of view at both ends and joins no other line, and no stripe
    # crosses it, so nothing in the frame shows it has depth. The ambient image does
    # show it (checked first, or the test would prove nothing), and it is not reported.
    r = Renderer(_plain(), head, "realistic", seed=seed)
    pose = Pose2(500.0 + 50.0 * seed, 120.0, 0.5 * seed)
    img = _inked(r, pose, [Mark("ink", p0, p1, 0.8 / _mm_per_px(head), -0.75)])
    seen = _dark_lines(img, head)
    assert any(ln.ends == (None, None) for ln in seen)
    m = measure(img, head)
    assert m.case == "none" and m.seams == () and m.corners == ()


@pytest.mark.parametrize(
    "p0, p1, seed",
    [((-20, 215), (150, 190), 1), ((-20, 225), (300, 200), 1), ((1044, 40), (800, 60), 2), ((-20, 30), (250, 50), 2)],
)
def test_a_dark_line_ending_in_the_open_paint_is_no_seam(head, p0, p1, seed):
    # an ink line from the view's edge that ends inside it, near the stripes but not
    # across them: a seam's leg ends in view only at a corner, where another leg
    # leaves it; nothing leaves this end (the paint around it is plain), so it is a
    # mark. The ambient image shows it with one end (checked first).
    r = Renderer(_plain(), head, "realistic", seed=seed)
    pose = Pose2(500.0 + 50.0 * seed, 120.0, 0.5 * seed)
    img = _inked(r, pose, [Mark("ink", p0, p1, 0.8 / _mm_per_px(head), -0.75)])
    seen = _dark_lines(img, head)
    assert any(sum(e is not None for e in ln.ends) == 1 for ln in seen)
    m = measure(img, head)
    assert m.case == "none" and m.seams == () and m.corners == ()


def _dark_lines(img, head):
    """The dark lines the ambient search finds in a frame (the stripes' rows skipped)."""
    img32 = img.astype(np.float32)
    on_skin = [head.project_base(head.stripe_on_plane(las, np.zeros(1), 0.0)) for las in head.lasers]
    rows = [float(px[0, 1]) for px in on_skin]
    return find_dark_lines(img32, head, level=ambient_level(img32), stripe_rows=rows, z_mm=0.0)


def _plain():
    from seamtrack.sim.world_file import load_world

    return load_world("plain")


def _world(name):
    from seamtrack.sim.world_file import load_world

    return load_world(name)
