"""Profiles: stripe centres put on their laser sheets in the base frame."""

from __future__ import annotations

import numpy as np

from seamtrack.geometry import Pose2
from seamtrack.vision.calib import vision_geometry
from seamtrack.vision.profile import make_profile
from seamtrack.vision.stripes import extract_stripe


def _profiles(head, img):
    geo = vision_geometry(head)
    return [
        make_profile(head, extract_stripe(img, b, max_value=1023, min_peak=40.0, read_noise=1.0)) for b in geo.bands
    ]


def test_profile_points_lie_on_their_laser_sheet(head, render_frame):
    img, _, _ = render_frame("plain", Pose2(140.0, -7.0, 0.3), "realistic", 1)
    for prof in _profiles(head, img):
        p = prof.points[prof.lit]
        assert len(p) > 500
        # exact by construction (ray cut with the sheet): floating-point only
        assert np.max(np.abs(head.laser(prof.laser).signed_distance(p))) < 1e-9


def test_profile_points_project_back_to_their_pixels(head, render_frame):
    img, _, _ = render_frame("plain", Pose2(140.0, -7.0, 0.3), "realistic", 1)
    for prof in _profiles(head, img):
        px = np.column_stack([prof.stripe.u[prof.lit], prof.stripe.v[prof.lit]])
        # the undistortion iterates to 1e-10: back-projection returns within a micro-pixel
        assert np.max(np.abs(head.project_base(prof.points[prof.lit]) - px)) < 1e-4


def test_flat_plain_skin_profile_is_at_zero_height(head, render_frame):
    img, _, _ = render_frame("plain", Pose2(140.0, -7.0, 0.3), "ideal", 0)
    for prof in _profiles(head, img):
        z = prof.points[prof.lit, 2]
        # seamless flat skin at z = 0 (rivet heads stand 0.03 mm proud); a 0.05 px
        # centre error is 0.013 mm of height through the 30 degree sheet
        assert abs(np.median(z)) < 0.01
        assert np.percentile(np.abs(z), 95) < 0.035


def test_band_lookup_undistortion_matches_the_camera_model(head, render_frame):
    img, _, _ = render_frame("plain", Pose2(140.0, -7.0, 0.3), "realistic", 1)
    geo = vision_geometry(head)
    for b in geo.bands:
        sp = extract_stripe(img, b, max_value=1023, min_peak=40.0, read_noise=1.0)
        fast = make_profile(head, sp, b)
        exact = make_profile(head, sp)
        # linear interpolation of the undistortion between two rows: the distortion's
        # curvature over a pixel is ~1e-7 of a normalised unit, a few nanometres
        assert np.nanmax(np.abs(fast.points - exact.points)) < 1e-4
