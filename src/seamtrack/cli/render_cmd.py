"""`seamtrack worlds` and `seamtrack render`: the simulated worlds and their camera frames."""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from seamtrack.cli.common import SEED, CliError
from seamtrack.configfile import ConfigError


def parse_pose(text: str):
    """'X_MM,Y_MM,YAW_DEG' -> Pose2 (raises CliError with a one-line reason)."""
    from seamtrack.geometry import Pose2

    parts = text.split(",")
    try:
        if len(parts) != 3:
            raise ValueError
        x, y, yaw_deg = (float(p) for p in parts)
        if not all(math.isfinite(v) for v in (x, y, yaw_deg)):
            raise ValueError
    except ValueError:
        raise CliError(f"malformed pose {text!r}: expected X_MM,Y_MM,YAW_DEG, e.g. 400,580,20") from None
    return Pose2(x, y, math.radians(yaw_deg))


def load_world_or_fail(name: str):
    from seamtrack.sim.world_file import load_world

    try:
        return load_world(name)
    except ConfigError as exc:
        raise CliError(str(exc)) from None


def load_sensor_or_fail(path: str | None):
    from seamtrack.sensor.config import load_sensor_config

    try:
        return load_sensor_config(path)
    except ConfigError as exc:
        raise CliError(str(exc)) from None


def load_robot_or_fail(path: str | None):
    from seamtrack.robot.config import load_robot_config

    try:
        return load_robot_config(path)
    except ConfigError as exc:
        raise CliError(str(exc)) from None


def check_writable(path: Path) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise CliError(f"cannot write {path}: no folder {parent}")
    if path.is_dir():
        raise CliError(f"cannot write {path}: it is a folder")


@click.command("worlds")
def worlds_command() -> None:
    """List the built-in worlds, one name a line."""
    from seamtrack.sim.world_file import builtin_worlds

    for name in builtin_worlds():
        click.echo(name)


@click.command("render")
@click.option(
    "--world",
    "world_name",
    default="paper-sawtooth",
    show_default=True,
    help="Built-in world name or a world file (TOML).",
)
@click.option(
    "--pose",
    "pose_text",
    default=None,
    help="Robot pose X_MM,Y_MM,YAW_DEG in the world frame (default: the world's start).",
)
@click.option(
    "--out",
    "out_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Image to write (PNG; 16-bit for cameras deeper than 8 bits, raw pixel values).",
)
@click.option(
    "--truth",
    "truth_path",
    default=None,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write the ground truth of the pose as JSON.",
)
@click.option(
    "--noise", type=click.Choice(["ideal", "realistic", "harsh", "randomized"]), default="realistic", show_default=True
)
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the noise and calibration error.")
@click.option(
    "--sensor",
    "sensor_path",
    default=None,
    type=click.Path(dir_okay=False),
    help="Sensor head file (default: the reference head; see `seamtrack sensor`).",
)
@click.option(
    "--preview",
    "preview_path",
    default=None,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write an 8-bit PNG scaled to full brightness, for looking at.",
)
def render_command(world_name, pose_text, out_path, truth_path, noise, seed, sensor_path, preview_path) -> None:
    """Render the camera frame of the sensor head at a robot pose."""
    import cv2
    import numpy as np

    from seamtrack.sim.render import Renderer
    from seamtrack.sim.truth import truth_at

    world = load_world_or_fail(world_name)
    head = load_sensor_or_fail(sensor_path)
    if pose_text is None:
        if world.start is None:
            raise CliError(f"world {world.name!r} has no start pose: give --pose X_MM,Y_MM,YAW_DEG")
        pose = world.start
    else:
        pose = parse_pose(pose_text)
    for p in (out_path, truth_path, preview_path):
        if p is not None:
            check_writable(p)
    if out_path.suffix.lower() != ".png":
        raise CliError(f"cannot write {out_path}: the image must be a .png file")
    renderer = Renderer(world, head, noise, seed)
    image = renderer.render(pose)
    if not cv2.imwrite(str(out_path), image):
        raise CliError(f"cannot write {out_path}")
    if preview_path is not None:
        scaled = np.clip(image.astype(np.float32) * (255.0 / head.camera.max_value), 0, 255).astype(np.uint8)
        if not cv2.imwrite(str(preview_path), scaled):
            raise CliError(f"cannot write {preview_path}")
    if truth_path is not None:
        truth = truth_at(world, renderer.true_head, pose, b_mm=head.image_centre_x_mm).to_json()
        try:
            truth_path.write_text(json.dumps(truth, indent=2) + "\n", encoding="utf-8")
        except OSError as exc:
            raise CliError(f"cannot write {truth_path}: {exc.strerror}") from None
    click.echo(f"wrote {out_path} ({image.shape[1]}x{image.shape[0]}, {image.dtype}, noise {noise}, seed {seed})")
