"""Writing a head file and reading it back; the optional [uncertainty] table."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from seamtrack.sensor import reference_head
from seamtrack.sensor.config import ConfigError, load_sensor_config
from seamtrack.sensor.head_file import head_toml, laser_from_plane, mount_angles
from seamtrack.sensor.model import camera_looking_down


def _tilted_head():
    h = reference_head()
    T = camera_looking_down(68.1, -0.7, 159.4, math.radians(0.3), math.radians(-0.4), math.radians(0.6))
    lasers = tuple(replace(l, x_mm=l.x_mm + 0.2, tilt=l.tilt + 0.004, yaw=-0.003) for l in h.lasers)
    return replace(h, T_base_cam=T, lasers=lasers, camera=replace(h.camera, fx=1080.3, cy=140.2))


def test_written_head_reads_back_as_the_same_head(tmp_path):
    h = _tilted_head()
    p = tmp_path / "head.toml"
    p.write_text(head_toml(h))
    back = load_sensor_config(p)
    assert np.allclose(back.T_base_cam.R, h.T_base_cam.R, atol=1e-12)
    assert np.allclose(back.T_base_cam.t, h.T_base_cam.t)
    for a, b in zip(back.lasers, h.lasers, strict=False):
        assert a.x_mm == pytest.approx(b.x_mm) and a.tilt == pytest.approx(b.tilt) and a.yaw == pytest.approx(b.yaw)
    assert back.camera == h.camera
    assert back.uncertainty is None


def test_uncertainty_table_is_read_and_a_head_without_it_still_loads(tmp_path):
    h = _tilted_head()
    names = ["camera.fx", "mount.yaw_deg"]
    p = tmp_path / "head.toml"
    p.write_text(
        head_toml(
            h,
            uncertainty={"camera.fx": 0.5, "mount.yaw_deg": 0.01},
            covariance=(names, np.array([[0.25, 1e-4], [1e-4, 1e-4]])),
        )
    )
    u = load_sensor_config(p).uncertainty
    assert u.as_dict() == {"camera.fx": 0.5, "mount.yaw_deg": 0.01}
    assert u.names == tuple(names) and u.matrix()[0, 1] == pytest.approx(1e-4)
    assert load_sensor_config(None).uncertainty is None  # the shipped file has none


def test_negative_uncertainty_is_a_config_error(tmp_path):
    p = tmp_path / "head.toml"
    p.write_text(head_toml(reference_head(), uncertainty={"camera.fx": -1.0}))
    with pytest.raises(ConfigError, match="uncertainty"):
        load_sensor_config(p)


def test_mount_angles_invert_camera_looking_down():
    for r, pch, y in ((0.01, -0.02, 0.3), (-0.2, 0.1, -1.0)):
        T = camera_looking_down(0, 0, 100, r, pch, y)
        assert mount_angles(T.R) == pytest.approx((r, pch, y), abs=1e-12)


def test_laser_from_plane_gives_back_the_sheet():
    las = _tilted_head().lasers[0]
    back = laser_from_plane(las, -3.0 * las.normal, -3.0 * las.offset)  # any scale, either sign
    assert back.x_mm == pytest.approx(las.x_mm) and back.tilt == pytest.approx(las.tilt)
    assert back.yaw == pytest.approx(las.yaw)


def test_every_setting_of_the_head_file_is_written_and_read_back(tmp_path):
    # a head whose every optional setting differs from its default: a writer that leaves one out
    # reads back the default instead (the f-number, pixel pitch and wavelength set the speckle)
    h = _tilted_head()
    h = replace(
        h,
        camera=replace(h.camera, f_number=2.8, pixel_um=3.45, bit_depth=12, exposure_s=0.0008),
        lasers=tuple(
            replace(l, wavelength_nm=450.0, half_length_mm=60.0, thickness_mm=0.25, edge_falloff=0.2) for l in h.lasers
        ),
        name="bench",
    )
    p = tmp_path / "head.toml"
    p.write_text(head_toml(h))
    back = load_sensor_config(p)
    assert back.camera == h.camera and back.name == "bench"
    for a, b in zip(back.lasers, h.lasers, strict=True):
        assert replace(a, x_mm=b.x_mm, tilt=b.tilt, yaw=b.yaw) == b


def test_a_laser_from_a_fitted_plane_keeps_its_wavelength():
    like = replace(reference_head().lasers[0], wavelength_nm=520.0)
    las = laser_from_plane(like, like.normal, like.offset)
    assert las.wavelength_nm == 520.0 and las.x_mm == pytest.approx(like.x_mm)


def test_the_writer_writes_every_setting_the_schema_declares():
    from seamtrack.sensor.head_schema import CameraTable, LaserTable, MountTable

    text = head_toml(reference_head())
    for table in (CameraTable, MountTable, LaserTable):
        for key in table.model_fields:
            assert f"\n{key} = " in text, f"head_toml leaves out {table.__name__}.{key}"


def test_the_base_frame_a_head_is_given_in_survives_its_file(tmp_path):
    # a calibrated head's x is the driving direction: reading it as the body's would turn every
    # figure by the rollers' creep
    drive = replace(reference_head(), base_frame="driving")
    p = tmp_path / "head.toml"
    p.write_text(head_toml(drive), encoding="utf-8")
    assert load_sensor_config(p).base_frame == "driving"
    p.write_text(head_toml(reference_head()), encoding="utf-8")
    assert load_sensor_config(p).base_frame == "body"
    p.write_text(head_toml(drive).replace('frame = "driving"', 'frame = "sideways"'), encoding="utf-8")
    with pytest.raises(ConfigError, match="mount.frame"):
        load_sensor_config(p)
