import math

import numpy as np
import pytest

from seamtrack.configfile import ConfigError
from seamtrack.sim.world import Seam, Variation
from seamtrack.sim.world_file import builtin_worlds, load_world


def test_builtin_worlds_include_those_the_design_names():
    assert {"straight", "paper-sawtooth", "curve", "curved-skin"} <= set(builtin_worlds())


@pytest.mark.parametrize("name", ["straight", "paper-sawtooth", "curve", "curved-skin", "plain"])
def test_every_builtin_world_loads_with_a_start_on_its_skin(name):
    w = load_world(name)
    assert w.start is not None and w.skin.inside(w.start.x, w.start.y)


def test_paper_sawtooth_has_the_published_edge_lengths():
    seam = load_world("paper-sawtooth").seams[0]
    v = np.vstack([seam.vertices, seam.vertices[:1]])
    lengths = np.linalg.norm(np.diff(v, axis=0), axis=1)
    # six 350 mm sawtooth edges, two 700 mm sides, a base of 6 * 350 * cos 40° = 1608.7 mm
    # (the paper's "1600 mm"); vertices are given to 1 um
    assert np.allclose(lengths[:6], 350.0, atol=1e-3)
    assert np.allclose(lengths[[6, 8]], 700.0, atol=1e-9)
    assert math.isclose(lengths[7], 6 * 350 * math.cos(math.radians(40)), abs_tol=2e-3)


def test_paper_sawtooth_has_the_published_corner_angles():
    seam = load_world("paper-sawtooth").seams[0]
    interior = sorted(round(180 - math.degrees(abs(turn)), 2) for _, _, turn in seam.corners)
    assert interior == [50.0] * 2 + [90.0] * 2 + [100.0] * 5
    # travelled clockwise: the loop turns right by 360° in all
    assert math.isclose(sum(t for _, _, t in seam.corners), -2 * math.pi, abs_tol=1e-4)


def test_fillets_make_a_smooth_curve_of_the_right_length():
    seam = Seam("c", np.array([(0.0, 0.0), (300.0, 0.0), (300.0, 300.0)]), fillets=(0.0, 100.0, 0.0))
    # 200 + quarter circle of radius 100 + 200
    assert math.isclose(seam.length, 400 + math.pi * 50, rel_tol=1e-12)
    assert seam.corners == []
    assert np.allclose(seam.tangent_at(200 + math.pi * 25), [math.sqrt(0.5)] * 2)


def test_signed_distance_is_positive_left_of_travel_and_consistent_round_a_corner():
    w = load_world("paper-sawtooth")
    # inside the clockwise loop is right of travel (negative), outside positive, also near corners
    pts = np.array([[800.0, 300.0], [-20.0, -20.0], [1620.0, 720.0], [1600.0, 10.0], [268.1, 490.0]], dtype=np.float32)
    f = w.seam_field(pts[:, 0], pts[:, 1])
    assert list(np.sign(f.distance)) == [-1, 1, 1, -1, 1]


def test_variation_stays_within_its_stated_bounds():
    v = Variation(1.0, ((0.3, 500.0, 0.2), (0.1, 90.0, 1.0)))
    s = np.linspace(0, 5000, 20001)
    vals = v(s)
    assert vals.min() >= v.min - 1e-12 and vals.max() <= v.max + 1e-12


@pytest.mark.parametrize(
    "edit,field",
    [
        (('kind = "flat"', 'kind = "sphere"'), "skin.kind"),
        (("pitch_mm = 25.0", "pitch_mm = -1.0"), "rivets[0].pitch_mm"),
        (("mean = 1.0", 'mean = "wide"'), "seam[0].gap_mm.mean"),
        (("points_mm = [[0.0, 0.0], [2000.0, 0.0]]", "points_mm = [[0.0, 0.0]]"), "seam[0].points_mm"),
        (('edge = "round"', 'edge = "wavy"'), "seam[0].edge"),
        (("yaw_deg = -12.0", "yaw_deg = -12.0\nspeed = 3"), "start.speed"),
    ],
)
def test_a_bad_world_file_names_the_field(tmp_path, edit, field):
    from importlib import resources

    text = resources.files("seamtrack").joinpath("data/worlds/straight.toml").read_text()
    assert edit[0] in text
    p = tmp_path / "w.toml"
    p.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(ConfigError, match=field.replace("[", r"\[").replace("]", r"\]").replace(".", r"\.")):
        load_world(p)


def test_an_unknown_world_lists_the_builtin_ones():
    with pytest.raises(ConfigError, match="paper-sawtooth"):
        load_world("no-such-world")


def test_a_gap_that_closes_is_refused():
    with pytest.raises(ValueError, match="gap"):
        Seam("s", np.array([(0.0, 0.0), (10.0, 0.0)]), gap=Variation(0.1, ((0.2, 50.0, 0.0),)))


def _straight_with(old, new):
    from importlib import resources

    text = resources.files("seamtrack").joinpath("data/worlds/straight.toml").read_text()
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize(
    "old,new,message",
    [
        # a value out of its declared bounds is named as itself (it was once reported as skin.kind)
        ("[skin]", "[skin]\nalbedo = 1.5", "w.toml: skin.albedo: must be at most 0.95, got 1.5"),
        ("[skin]", '[skin]\nalbedo = "grey"', "w.toml: skin.albedo: expected a number, got 'grey'"),
        ("[skin]", "[skin]\ntexture_seed = 1.5", "w.toml: skin.texture_seed: expected a whole number, got 1.5"),
        ('kind = "flat"', 'kind = "cylinder"', "w.toml: skin.radius_mm: required for a cylinder skin"),
        (
            "variation = [[0.25, 700.0, 20.0]",
            "variation = [[0.25, 5.0, 20.0]",
            "w.toml: seam[0].gap_mm.variation[0]: wavelength_mm must be at least 10 mm",
        ),
        ("[[seam]]", "[[seam]]\nfillet_mm = [1.0, -2.0]", r"w.toml: seam[0].fillet_mm[1]: must be at least 0"),
        (
            "pitch_mm = 25.0\n[[rivets]]",
            "pitch_mm = 25.0\nhead = 3\n[[rivets]]",
            "w.toml: rivets[0].head: unknown field",
        ),
    ],
)
def test_a_bad_world_field_is_named_by_its_toml_path(old, new, message):
    from seamtrack.sim.world_file import parse_world

    with pytest.raises(ConfigError) as info:
        parse_world(_straight_with(old, new), "w.toml")
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


def test_a_seam_built_in_code_takes_the_world_file_defaults():
    # one declaration: a seam without gap or flush is the same in code and in a file
    from seamtrack.sim.world_file import parse_world

    text = _straight_with(
        "[seam.gap_mm]\nmean = 1.0\nvariation = [[0.25, 700.0, 20.0], [0.08, 110.0, 75.0]]\n"
        "[seam.flush_mm]\nmean = 0.12\nvariation = [[0.12, 900.0, 0.0], [0.04, 150.0, 40.0]]\n",
        "",
    )
    seam = parse_world(text).seams[0]
    code = Seam("s1", seam.vertices, edge=seam.edge)
    assert (code.gap, code.flush) == (seam.gap, seam.flush)
