"""`seamtrack measure`: gap, flush and seam lines from camera images."""

from __future__ import annotations

import json
import sys

import click

from seamtrack.cli.common import EDGE_BREAK_HELP, CliError, EdgeBreakType


def _read_image(path: str, shape: tuple[int, int]):
    """A camera frame from an image file (raw pixel values), or a one-line reason it cannot be.
    The header is checked first (size against the head's camera, ``shape`` (H, W)): nothing is
    decoded that cannot be a frame of this head."""
    from seamtrack.image_file import ImageFileError, decode_frame

    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        return None, f"cannot read {path}: {exc.strerror or exc}"
    try:
        img = decode_frame(data, shape=shape)
    except ImageFileError as exc:
        return None, f"cannot measure {path}: {exc}"
    if img.ndim == 3:
        return None, f"cannot measure {path}: a {img.shape[2]}-channel image, expected a single-channel camera frame"
    return img, ""


def _summary(path: str, m) -> str:
    if not m:
        return f"{path}: no seam ({m.reason})"
    parts = []
    for s in m.seams:
        th = "θ ?" if s.theta_deg is None else f"θ {s.theta_deg:.2f}°"
        off = "l ?" if s.offset_mm is None else f"l {s.offset_mm:+.2f} mm"
        cs = ", ".join(
            f"{c.stripe}: y {c.y_mm:+.2f}, gap {'?' if c.gap_mm is None else f'{c.gap_mm:.3f}'}, "
            f"flush {c.flush_mm:+.3f}"
            for c in s.crossings
        )
        parts.append(f"{th}, {off} [{cs}]")
    return f"{path}: {m.case}; " + "; ".join(parts)


@click.command("measure")
@click.argument("images", nargs=-1, required=True)
@click.option(
    "--sensor",
    "sensor_path",
    default=None,
    type=click.Path(dir_okay=False),
    help="Sensor head file (default: the reference head; see `seamtrack sensor`).",
)
@click.option("--json", "as_json", is_flag=True, help="One JSON object per image per line (JSON Lines).")
@click.option(
    "--stripes-only",
    "no_ambient",
    is_flag=True,
    help="Measure from the laser stripes alone, ignoring the ambient-lit skin in the image.",
)
@click.option("--edge-break", type=EdgeBreakType(), default="sharp", show_default=True, help=EDGE_BREAK_HELP)
def measure_command(
    images: tuple[str, ...], sensor_path: str | None, as_json: bool, no_ambient: bool, edge_break
) -> None:
    """Measure the seams, gap and flush in camera IMAGES (PNG, raw pixel values)."""
    from seamtrack.sensor.config import ConfigError, load_sensor_config
    from seamtrack.vision import measure

    try:
        head = load_sensor_config(sensor_path)
    except ConfigError as exc:
        raise CliError(str(exc)) from None
    failed = []
    for path in images:
        img, why = _read_image(path, (head.camera.height, head.camera.width))
        if img is not None:
            try:
                m = measure(img, head, use_ambient=not no_ambient, edge_break=edge_break)
            except (TypeError, ValueError) as exc:
                img, why = None, f"cannot measure {path}: {exc}"
        if img is None:
            click.echo(f"Error: {why}", err=True)
            failed.append(path)
            continue
        if as_json:
            click.echo(json.dumps({"image": path, **m.to_json()}, allow_nan=False))
        else:
            click.echo(_summary(path, m))
    if failed:
        sys.exit(2)
