"""A seam crossing the stripes at a shallow angle (as at a corner, the next leg) reads
its gap from the dark line, not from the stripe's smeared edges."""

from __future__ import annotations

import numpy as np
import pytest
from tests.vision.conftest import pose_on_seam

from seamtrack import assembly
from seamtrack.sim.world_file import load_world
from seamtrack.vision import measure


@pytest.mark.parametrize("noise", ["realistic", "harsh"])
def test_a_seam_ten_degrees_off_the_stripes_reads_its_gap_unbiased(head, render_frame, noise):
    world = load_world("straight")
    edge = assembly.declared_edge_break(world)
    errors = []
    for i, s in enumerate(np.linspace(250.0, 650.0, 6)):
        # the robot turned 80 deg from the seam: the seam meets the stripes at 10 deg
        pose = pose_on_seam("straight", float(s), 80.0 if i % 2 else -80.0, -8.0 + 3.0 * i)
        img, truth, _r = render_frame("straight", pose, noise, 40 + i)
        m = measure(img, head, edge_break=edge)
        for ts in truth.seams:
            for tc in ts.crossings:
                cs = [c for ms in m.seams for c in ms.crossings if c.stripe == tc.stripe and c.gap_mm is not None]
                near = [c for c in cs if abs(c.y_mm - tc.y_mm) < 3.0]
                if near:
                    c = min(near, key=lambda c: abs(c.y_mm - tc.y_mm))
                    errors.append(c.gap_mm - tc.gap_mm)
    e = np.array(errors)
    assert len(e) >= 8, f"only {len(e)} of ~12 crossings read a gap"
    # The stripe's edges at 10 deg read the gap 0.08 mm (realistic) to 0.32 mm
    # (harsh) small in the mean; the dark line's width does not depend on the
    # angle. Bound: the declared break's tolerance on the gap (+-0.021 mm for
    # R0.1+-0.05), harsh's own +0.005, and three standard errors of a mean of ~12
    # readings scattering ~0.045 mm (0.04): 0.07 mm.
    assert abs(float(e.mean())) < 0.07, e
