import pytest

from seamtrack.sensor.config import ConfigError, default_sensor_text, load_sensor_config


def write(tmp_path, text):
    p = tmp_path / "sensor.toml"
    p.write_text(text)
    return p


def test_default_file_loads_as_the_reference_head():
    head = load_sensor_config(None)
    assert head.camera.width == 1024 and len(head.lasers) == 2


def test_a_copied_default_file_loads_the_same_head(tmp_path):
    assert load_sensor_config(write(tmp_path, default_sensor_text())) == load_sensor_config(None)


@pytest.mark.parametrize(
    "old,new,field",
    [
        ("fx = 1092.0", "fx = -3.0", "camera.fx"),
        ("fx = 1092.0", 'fx = "wide"', "camera.fx"),
        ("bit_depth = 10", "bit_depth = 20", "camera.bit_depth"),
        ("z_mm = 160.0", "z_mm = 0.0", "mount.z_mm"),
        ("dist = [-0.06, 0.01, 0.0, 0.0, 0.0]", "dist = [1.0]", "camera.dist"),
        ("x_mm = 65.0", "x_mm = 65.0\ncolour = 3", "laser[0].colour"),
    ],
)
def test_a_bad_field_is_named_in_the_error(tmp_path, old, new, field):
    text = default_sensor_text().replace(old, new, 1)
    with pytest.raises(ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
        load_sensor_config(write(tmp_path, text))


def test_not_toml_is_a_clear_error(tmp_path):
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_sensor_config(write(tmp_path, "camera = [[["))


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_sensor_config(tmp_path / "nope.toml")


def test_duplicate_laser_names_are_refused(tmp_path):
    text = default_sensor_text().replace('name = "b"', 'name = "a"')
    with pytest.raises(ConfigError, match="unique"):
        load_sensor_config(write(tmp_path, text))
