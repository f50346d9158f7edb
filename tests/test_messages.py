"""The messages between the layers: one definition each, importable from where they used to be,
and a package that depends on nothing of the project but geometry."""

import ast
import math
from pathlib import Path

import pytest

import seamtrack.messages as messages
from seamtrack.messages import Decision, Move, Twist
from seamtrack.messages.examples import measurement, seam_line, straight_line


def test_the_old_import_paths_give_the_very_same_types():
    from seamtrack.control.commands import Decision as D
    from seamtrack.control.commands import Drive
    from seamtrack.control.commands import Move as M
    from seamtrack.robot.mecanum import Twist as T
    from seamtrack.sim.render import Motion
    from seamtrack.sim.truth import Truth
    from seamtrack.vision.crossings import CrossingQuality
    from seamtrack.vision.measure import Corner, Crossing, Measurement, SeamLine

    assert (D, M) == (messages.Decision, messages.Move)
    assert Drive is T is Motion is messages.Twist  # one body-velocity type
    assert (Measurement, SeamLine, Crossing, Corner, CrossingQuality, Truth) == (
        messages.Measurement,
        messages.SeamLine,
        messages.Crossing,
        messages.Corner,
        messages.CrossingQuality,
        messages.Truth,
    )


def test_the_messages_import_nothing_of_the_project_but_geometry_and_themselves():
    pkg = Path(messages.__file__).parent
    found = set()
    for path in pkg.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("seamtrack"):
                found.add(node.module)
            elif isinstance(node, ast.Import):
                found.update(a.name for a in node.names if a.name.startswith("seamtrack"))
    assert found and all(m == "seamtrack.geometry" or m.startswith("seamtrack.messages") for m in found), found


def test_a_velocity_or_a_move_must_be_finite():
    with pytest.raises(ValueError, match="omega"):
        Twist(1.0, 0.0, math.nan)
    with pytest.raises(ValueError, match="finite"):
        Move(forward_mm=math.inf)


def test_a_decision_names_its_last_velocity_command():
    assert Decision((Move(forward_mm=5.0),)).drive is None
    assert Decision((Twist(1.0, 0.0, 0.0), Twist(2.0, 0.0, 0.0))).drive == Twist(2.0, 0.0, 0.0)


@pytest.mark.parametrize("theta_deg,y0", [(90.0, 0.0), (70.0, -12.0), (115.0, 8.0)])
def test_a_line_made_by_hand_is_consistent_as_the_vision_makes_lines(theta_deg, y0):
    line = straight_line(math.radians(theta_deg), y0)
    assert line.theta == pytest.approx(math.radians(theta_deg))
    assert line.offset_at_o_mm == pytest.approx(y0)
    # every crossing lies on the line, and the offset at the image centre is the line's at x = b
    for c in line.crossings:
        assert line.offset_at(c.x_mm) == pytest.approx(c.y_mm)
    assert line.offset_mm == pytest.approx(line.offset_at(line.image_centre_x_mm))


def test_the_case_of_a_hand_made_measurement_is_decided_by_what_the_stripes_cross():
    one = straight_line(math.radians(90.0), 0.0)
    other = seam_line([("a", 65.0, -30.0), ("b", 70.0, -25.0)])
    assert measurement().case == "none" and not measurement()
    assert measurement(one).case == "single"
    assert measurement(one, other).case == "double"
