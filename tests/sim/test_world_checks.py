"""Whole-world checks (sim/world_checks.py) and a renderer whose cost follows the view, not the
seam (issue 11 items 5 and 8)."""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

from seamtrack.configfile import ConfigError
from seamtrack.geometry import Pose2
from seamtrack.sensor import reference_head
from seamtrack.sim import world as world_mod
from seamtrack.sim.render import Renderer
from seamtrack.sim.truth import truth_at
from seamtrack.sim.world import Seam, Skin, World
from seamtrack.sim.world_checks import check_world
from seamtrack.sim.world_file import builtin_worlds, load_world

_HEAD = """name = "t"
[skin]
kind = "flat"
extent_mm = [-300.0, -400.0, 2300.0, 400.0]
[[seam]]
name = "s1"
"""


def _load(tmp_path, seam_text, head=_HEAD):
    p = tmp_path / "w.toml"
    p.write_text(head + seam_text)
    return load_world(p)


@pytest.mark.parametrize("name", builtin_worlds())
def test_builtin_worlds_have_no_problem(name):
    assert check_world(load_world(name)) == []


@pytest.mark.parametrize(
    "seam, field, why",
    [
        ("points_mm = [[0, 0], [1e9, 0]]", "seam[0].points_mm[1]", "outside the skin"),
        (
            "points_mm = [[0, 0], [1000, 0]]\n[seam.gap_mm]\nmean = 1.0\nvariation = [[nan, 100.0, 0.0]]",
            "seam[0].gap_mm.variation[0]",
            "finite",
        ),
        (
            "points_mm = [[0, 0], [1000, 0]]\n[seam.flush_mm]\nmean = 0.1\nvariation = [[0.1, inf, 0.0]]",
            "seam[0].flush_mm.variation[0]",
            "finite",
        ),
        (
            "points_mm = [[0, 0], [1000, 0]]\n[seam.gap_mm]\nmean = 1.0\nvariation = [[0.1, 0.5, 0.0]]",
            "seam[0].gap_mm.variation[0]",
            "at least 10",
        ),
        ("points_mm = [[0, 0], [1000, 0], [1000, 200], [500, -100]]", "seam[0].points_mm", "crosses"),
        ("points_mm = [[0, 0], [1000, 0], [500, 0]]", "seam[0].points_mm[1]", "fold back"),
        ("points_mm = [[0, 0], [1000, 0], [0, 5]]", "seam[0].points_mm[1]", "fold back"),
        ("points_mm = [[0, 0], [2000, 900]]", "seam[0].points_mm[1]", "outside the skin"),
        ("points_mm = [[0, 0], [0.001, 0]]", "seam[0].points_mm", "at least 1 mm"),
        ("points_mm = [[0, 0], [5, 0]]", "seam[0].points_mm", "at least 10 mm"),
    ],
)
def test_a_bad_world_is_refused_naming_the_field(tmp_path, seam, field, why):
    with pytest.raises(ConfigError) as err:
        _load(tmp_path, seam)
    msg = str(err.value)
    assert msg.startswith("w.toml: ") and field in msg and why in msg


def test_a_skin_beyond_the_renderers_precision_is_refused(tmp_path):
    head = _HEAD.replace("[-300.0, -400.0, 2300.0, 400.0]", "[-300.0, -400.0, 2e9, 400.0]")
    with pytest.raises(ConfigError, match="skin.extent_mm"):
        _load(tmp_path, "points_mm = [[0, 0], [1e9, 0]]", head)


def test_too_many_vertices_are_refused_before_anything_is_built(tmp_path):
    pts = ", ".join(f"[{i * 0.4:.1f}, {(i % 2) * 2.0:.1f}]" for i in range(100_001))
    head = _HEAD.replace("2300.0", "45000.0")
    with pytest.raises(ConfigError, match=r"seam\[0\]\.points_mm: expected at most 100000 values"):
        _load(tmp_path, f"points_mm = [{pts}]", head)


def _straight(length_mm: float, n_vertices: int = 2) -> World:
    """A world built directly (no loader: nothing bounds it) with one straight seam along x."""
    x = np.linspace(0.0, length_mm, n_vertices)
    y = np.where(np.arange(n_vertices) % 2 == 1, 0.05, 0.0)  # a zig-zag of 0.05 mm: a straight seam to the eye
    return World(
        "long", Skin(extent=(-1000.0, -1000.0, length_mm + 1000.0, 1000.0)), seams=(Seam("s", np.column_stack([x, y])),)
    )


def _frame_peak_bytes(world: World) -> int:
    head = reference_head()
    tracemalloc.start()
    r = Renderer(world, head, "ideal", seed=0)
    r.render(Pose2(300.0, 0.0, 0.0))
    truth_at(world, head, Pose2(300.0, 0.0, 0.0))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def test_renderer_memory_does_not_grow_with_the_seams_length():
    # a seam of 2 m and one of 20 km, rendered at the same place: before, the renderer kept a
    # table of gap and flush per millimetre of seam (160 MB more for 20 km; a 1e9 mm seam
    # took the machine's whole memory); now only the stretch in view is sampled
    short, long = _frame_peak_bytes(_straight(2000.0)), _frame_peak_bytes(_straight(2e7))
    assert long < 1.2 * short + 1e6


def test_a_frame_touches_only_the_pieces_near_the_view(monkeypatch):
    # 20 001 vertices 1 mm apart along 20 m: the patch the camera sees (~150 x 40 mm) holds
    # about 160 of them, whatever the seam's length. Every call a frame (render and truth)
    # makes on a piece is counted: before, each frame walked every piece of the seam.
    from seamtrack.sim import truth as truth_mod

    world = _straight(20_000.0, 20_001)
    head = reference_head()
    r = Renderer(world, head, "ideal", seed=0)
    pose = Pose2(5000.0, 0.0, 0.0)
    r.render(pose)  # the first frame may build what is built once
    calls = []
    for name in ("field", "bbox"):
        orig = getattr(world_mod.Segment, name)
        monkeypatch.setattr(
            world_mod.Segment, name, lambda self, *a, _o=orig, _n=name: calls.append(_n) or _o(self, *a)
        )
    orig_x = truth_mod._intersections
    monkeypatch.setattr(truth_mod, "_intersections", lambda *a: calls.append("truth") or orig_x(*a))
    r.render(pose)
    t = truth_at(world, head, pose)
    assert t.case == "single"
    assert 0 < len(calls) <= 1000  # ~190 pieces within 20 mm of the view, a few passes over them


def test_piece_at_finds_the_piece_by_arc_length():
    seam = _straight(1000.0, 101).seams[0]
    for s in (0.0, 5.0, 10.0, 499.99, 1000.0):
        p, s2 = seam.piece_at(s)
        assert p.s0 - 1e-9 <= s2 <= p.s0 + p.length + 1e-9
    assert math.isclose(seam.length, sum(p.length for p in seam.pieces))
