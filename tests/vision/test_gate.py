"""The crossing gate (vision/gate.py): clutter invents no seam, real crossings all pass.

Clutter frames come from sim/clutter.py: seamless skin (``plain``, rivet rows)
at seeded random poses with bright lines (reflections) through the stripes'
bands, with the lasers off and on. Before the gate, such frames gave seams
with |flush| of millimetres to tens of millimetres (issue 11 item 4).
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import pytest

from seamtrack.vision import measure
from seamtrack.vision.gate import CrossingGate, gate_crossing


@lru_cache(maxsize=4)
def _clutter(kind: str, n: int):
    from seamtrack.sensor import reference_head
    from seamtrack.sim.clutter import fuzz_frame, fuzz_renderer
    from seamtrack.sim.world_file import load_world

    head = reference_head()
    r = fuzz_renderer(kind, 11, load_world("plain"), head)
    return head, [fuzz_frame(kind, seed, r) for seed in range(n)]


@pytest.mark.parametrize("kind", ["reflection-no-laser", "reflection"])
def test_bright_clutter_on_seamless_skin_invents_no_seam(kind):
    head, frames = _clutter(kind, 16)
    ms = [measure(img, head) for img in frames]
    invented = [(i, m.case) for i, m in enumerate(ms) if m.case != "none" or m.crossed_seams]
    assert invented == []
    # every crossing the stages found in such frames was refused by the gate, with a reason
    assert all(why for m in ms for _, why in m.refused)


def _real_crossing(head, render_frame, seam_pose):
    img, truth, _ = render_frame("straight", seam_pose("straight", 700.0, 10.0, 6.0), "realistic", 5)
    m = measure(img, head)
    assert m.case == truth.case == "single" and not m.refused
    return img, m.seams[0].crossings[0]


def test_real_crossings_pass_the_gate(head, render_frame, seam_pose):
    img, c = _real_crossing(head, render_frame, seam_pose)
    assert gate_crossing(c, img, head) == ""


@pytest.mark.parametrize(
    "change, why",
    [
        # the two panels must both lie in the height window (default -2.5..2.5 mm): a flush of
        # 6 mm cannot be, whatever the height of the seam; neither can a crossing 3 mm up
        ({"flush_mm": 6.0}, "height window"),
        ({"z_mm": 3.0}, "height window"),
        ({"flush_mm": float("nan")}, "non-finite"),
    ],
)
def test_gate_refuses_figures_the_head_cannot_measure(head, render_frame, seam_pose, change, why):
    img, c = _real_crossing(head, render_frame, seam_pose)
    assert why in gate_crossing(dataclasses.replace(c, **change), img, head)


def test_gate_refuses_panels_that_are_no_surfaces(head, render_frame, seam_pose):
    # one pixel of stripe displacement is 0.147 / tan 30 deg = 0.25 mm of height on the
    # reference head: a fit RMS of 0.5 mm is two pixels of scatter, no laser on paint gives it
    img, c = _real_crossing(head, render_frame, seam_pose)
    bad = dataclasses.replace(c, quality=dataclasses.replace(c.quality, fit_rms_mm=0.5))
    assert "surfaces" in gate_crossing(bad, img, head)
    assert gate_crossing(bad, img, head, CrossingGate(max_fit_rms_px=3.0)) == ""


def test_a_break_the_ambient_light_shows_bright_is_refused(head, render_frame, seam_pose):
    # the same crossing read on an image where the gap has been painted over with the
    # paint's own ambient brightness: the break is no longer dark, so it is no gap
    img, c = _real_crossing(head, render_frame, seam_pose)
    flat = img.copy()
    u, v = int(round(c.pixel[0])), int(round(c.pixel[1]))
    paint = int(img[v + 8, u - 40 : u + 40].mean())
    flat[v - 3 : v + 4, u - 6 : u + 7] = paint
    assert "not dark" in gate_crossing(c, flat, head)


def test_refused_crossings_are_kept_in_the_json_with_why():
    head, frames = _clutter("reflection-no-laser", 16)
    js = [measure(img, head).to_json() for img in frames]
    refused = [r for j in js for r in j.get("refused", [])]
    # reflections read as no seam; what an earlier stage or the gate turned
    # down is kept with why (since issue 13's darkness rules the stripes'
    # stage may already find no break in them at all)
    assert all(j["case"] == "none" and not any(s["crossings"] for s in j["seams"]) for j in js)
    assert all(r["why"] and "flush_mm" in r for r in refused)
