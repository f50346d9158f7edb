"""The sensor head model shared by the simulator and the vision."""

from seamtrack.sensor.config import ConfigError, load_sensor_config, reference_head
from seamtrack.sensor.model import Camera, LaserPlane, PinholeCamera, SensorHead, camera_looking_down

__all__ = [
    "PinholeCamera",
    "Camera",
    "LaserPlane",
    "SensorHead",
    "camera_looking_down",
    "reference_head",
    "load_sensor_config",
    "ConfigError",
]
