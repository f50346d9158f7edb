"""The charts of a run, drawn once: the run folder saves them as PNG, the report embeds them as SVG.

Each function takes rows in the record vocabulary (docs/records.md): an image
row as images.csv and the database's ``images`` table hold it
(``image_idx``, ``odom_x_mm``, ``true_x_mm``, ``offset_mm``, ``theta_rad``,
``position_error_mm``, ``angle_error_rad``, ``straight``, ``search`` ...), a
reading row as the ``readings`` table holds it (``s_mm``, ``gap_mm``,
``flush_mm``, ``true_gap_mm``, ``world_x_mm``, ``odom_x_mm`` and, where
judged, ``verdict``). Each returns a :class:`Chart`: a matplotlib figure
(Agg and SVG backends: no display needed) with its name.

- :func:`seam_map`: the seams, the path of O (true and odometry), the
  readings coloured by verdict, search images, corners;
- :func:`gap_flush`: gap and flush along the seam, measured and true, with
  the tolerance bands;
- :func:`tracking`: per image, the measured l and θ − 90° and (simulation)
  the true position and angle errors, straight-run images apart.
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Chart", "inline_svg", "seam_map", "gap_flush", "tracking", "VERDICT_COLOURS"]

#: in tolerance, out of tolerance, gap unknown
VERDICT_COLOURS = {"ok": "#1a9850", "out": "#d73027", "unknown": "#e6a100"}
_PATH, _ODOM, _TRUE_ERR, _OTHER = "#2171b5", "#f28e2b", "#d94801", "#b0b0b0"
_TRACKING_LIMIT = 150.0  # mm or °: the tracking chart's range (the stripes reach 70 mm each side)
_MAX_TOOLTIPS = 200  # readings that get a hover title in the SVG (the worst ones come first)

Row = Mapping[str, Any]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@dataclass
class Chart:
    """A drawn chart: its figure, its name (``data-chart`` in the report) and hover titles by element id."""

    fig: Any
    name: str
    titles: dict[str, str] = field(default_factory=dict)

    def save_png(self, path: Path, dpi: int = 110) -> Path:
        self.fig.savefig(path, dpi=dpi)
        _plt().close(self.fig)
        return path

    def svg(self) -> str:
        """The chart as an inline ``<svg class="chart" data-chart=NAME>`` element (:func:`inline_svg`)."""
        return inline_svg(self.fig, self.name, self.titles)


def inline_svg(fig: Any, name: str, titles: Mapping[str, str] | None = None, *, tight: bool = False) -> str:
    """A matplotlib figure as an ``<svg class="chart" data-chart=NAME>`` element for an HTML page.

    No XML prologue and no external reference; the element ids are the chart's own (prefixed with
    ``name``, so that several charts on one page keep their ids and clip paths apart); text stays
    text; ``titles`` (element id -> text) become hover titles. The figure is closed.
    ``tight``: crop to the drawn area (``bbox_inches="tight"``).
    """
    plt = _plt()
    buf = io.StringIO()
    with plt.rc_context({"svg.fonttype": "none", "svg.hashsalt": f"seamtrack-{name}"}):
        fig.savefig(buf, format="svg", metadata={"Date": None}, bbox_inches="tight" if tight else None)
    plt.close(fig)
    text = buf.getvalue()
    text = text[text.index("<svg") :]
    text = re.sub(r"<metadata>.*?</metadata>", "", text, flags=re.S)
    head_end = text.index(">")
    head = text[:head_end]
    head = re.sub(r'\s(width|height)="[^"]*"', "", head)
    head = head.replace(' xmlns:xlink="http://www.w3.org/1999/xlink"', "")
    head += f' class="chart" role="img" aria-label="{name}" data-chart="{name}"'
    text = head + text[head_end:]
    # matplotlib names its elements per figure (figure_1, axes_1, ...)
    text = re.sub(
        r'id="((?:figure|axes|patch|line2d|text|matplotlib\.axis|xtick|ytick|legend|'
        r'PathCollection|LineCollection|Poly)[\w.]*)"',
        rf'id="{name}-\1"',
        text,
    )
    for gid, title in (titles or {}).items():
        esc = title.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
        text = text.replace(f'<g id="{gid}">', f'<g id="{gid}"><title>{esc}</title>', 1)
    return text


def _col(rows: Sequence[Row], key: str) -> np.ndarray:
    """The ``key`` column of ``rows`` as floats (None and missing as NaN)."""
    return np.array([np.nan if r.get(key) is None else float(r[key]) for r in rows], dtype=float)


def _reading_title(r: Row) -> str:
    def f(v: Any, nd: int) -> str:
        return "–" if v is None else f"{v:.{nd}f}"

    return (
        f"image {r.get('image_idx')} stripe {r.get('stripe', '')} s={f(r.get('s_mm'), 1)} mm: "
        f"gap {f(r.get('gap_mm'), 3)} mm, flush {f(r.get('flush_mm'), 3)} mm ({r.get('verdict', '')})"
    )


def seam_map(
    images: Sequence[Row],
    readings: Sequence[Row] = (),
    *,
    seams: Iterable[Any] = (),
    corners: Iterable[Sequence[float]] = (),
    start_pose: Any = None,
    title: str | None = None,
) -> Chart:
    """The run on the map: seams (polylines, mm), the path of O, readings, searches.

    Where the images carry the truth (``true_x_mm``) the map is in the world
    frame: the true path, and the odometry path placed at the true start
    (``start_pose``, a pose with ``x``, ``y``, ``yaw``; by default where the
    first image's true and odometry poses say the odometry frame lies);
    otherwise in the odometry frame.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 5.2))
    ch = Chart(fig, "map")
    sim = bool(images) and any(i.get("true_x_mm") is not None for i in images)
    frame = "world" if sim else "odom"
    for n_seam, s in enumerate(seams):
        a = np.asarray(s, dtype=float)
        ax.plot(a[:, 0], a[:, 1], color="0.55", lw=3, label="seam" if n_seam == 0 else None, zorder=1)
    cs = np.asarray(list(corners), dtype=float)
    if cs.size:
        ax.plot(cs[:, 0], cs[:, 1], "s", ms=6, mfc="none", mec="k", zorder=3, label="corner")
    ox, oy = _col(images, "odom_x_mm"), _col(images, "odom_y_mm")
    if sim:
        px, py = _col(images, "true_x_mm"), _col(images, "true_y_mm")
        if start_pose is not None:
            x0, y0, yaw0 = start_pose.x, start_pose.y, start_pose.yaw
        else:  # world <- odom from the first image: its true pose composed with its odometry's inverse
            i0 = images[0]
            yaw0 = float(i0["true_yaw_rad"]) - float(i0["odom_yaw_rad"])
            c, s_ = math.cos(yaw0), math.sin(yaw0)
            x0 = float(i0["true_x_mm"]) - (c * float(i0["odom_x_mm"]) - s_ * float(i0["odom_y_mm"]))
            y0 = float(i0["true_y_mm"]) - (s_ * float(i0["odom_x_mm"]) + c * float(i0["odom_y_mm"]))
        c, s_ = math.cos(yaw0), math.sin(yaw0)
        ox, oy = x0 + c * ox - s_ * oy, y0 + s_ * ox + c * oy
        odom_label = "odometry path (from the true start)"
        ax.plot(ox, oy, "--", color=_ODOM, lw=1.0, label=odom_label, zorder=2)
        path_label = "true path of O"
    else:
        px, py = ox, oy
        path_label = "path of O (odometry)"
    (line,) = ax.plot(px, py, "-", color=_PATH, lw=1.3, label=path_label, zorder=2)
    line.set_gid("map-path")
    if len(px):
        ax.plot(px[:1], py[:1], "o", color=_PATH, ms=7, zorder=4, label="start")
        ax.plot(px[-1:], py[-1:], "o", color="#08306b", ms=7, zorder=4, label="end")
    search = np.array([bool(i.get("search")) for i in images], dtype=bool)
    if search.any():
        ax.plot(px[search], py[search], "x", color="tab:red", zorder=4, label="search images")
    if readings:
        use_world = sim and any(r.get("world_x_mm") is not None for r in readings)
        rx = _col(readings, "world_x_mm" if use_world else "odom_x_mm")
        ry = _col(readings, "world_y_mm" if use_world else "odom_y_mm")
        verdict = np.array([r.get("verdict", "ok") for r in readings])
        ok = verdict == "ok"
        ax.plot(rx[ok], ry[ok], ".", color=VERDICT_COLOURS["ok"], ms=2.5, zorder=3, label="reading in tolerance")
        styles: tuple[tuple[str, str, dict[str, Any]], ...] = (
            ("unknown", "gap unknown", {"marker": "o", "ms": 3.5, "mfc": VERDICT_COLOURS["unknown"], "mec": "none"}),
            (
                "out",
                "out of tolerance",
                {"marker": "o", "ms": 9, "mfc": "none", "mew": 1.6, "mec": VERDICT_COLOURS["out"]},
            ),
        )
        for v, label, style in styles:
            idx = np.flatnonzero(verdict == v)
            for n, k in enumerate(idx):
                (pt,) = ax.plot(
                    rx[k : k + 1], ry[k : k + 1], ls="none", zorder=5, label=label if n == 0 else None, **style
                )
                if n < _MAX_TOOLTIPS:
                    gid = f"map-{v}-{n}"
                    pt.set_gid(gid)
                    ch.titles[gid] = _reading_title(readings[int(k)])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"x ({frame}), mm")
    ax.set_ylabel(f"y ({frame}), mm")
    if title:
        ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return ch


def gap_flush(
    readings: Sequence[Row],
    *,
    gap_band_mm: tuple[float, float] | None = None,
    flush_band_mm: tuple[float, float] | None = None,
) -> Chart:
    """Gap and flush along the seam (``s_mm``): measured (by verdict where judged), true, tolerance bands."""
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(9, 5.6), sharex=True)
    ch = Chart(fig, "gap_flush")
    order = np.argsort(_col(readings, "s_mm"), kind="stable")
    rows = [readings[k] for k in order]
    s = _col(rows, "s_mm")
    verdict = np.array([r.get("verdict", "ok") for r in rows])
    for ax, key, band, ylabel in (
        (axes[0], "gap_mm", gap_band_mm, "gap, mm"),
        (axes[1], "flush_mm", flush_band_mm, "flush (right − left), mm"),
    ):
        name = key.removesuffix("_mm")
        if band is not None:
            ax.axhspan(band[0], band[1], color=VERDICT_COLOURS["ok"], alpha=0.12, lw=0, label="tolerance")
            for b in band:
                ax.axhline(b, color=VERDICT_COLOURS["ok"], lw=0.8, ls="--")
        true = _col(rows, f"true_{key}")
        if np.isfinite(true).any():
            ax.plot(s, true, "-", color="0.5", lw=1.0, label="true (simulation)")
        v = _col(rows, key)
        ok = verdict == "ok"
        (pts,) = ax.plot(
            s[ok],
            v[ok],
            ".",
            color=_PATH if band is None else VERDICT_COLOURS["ok"],
            ms=3.5,
            label="measured" if band is None else "measured, in tolerance",
        )
        pts.set_gid(f"{name}-readings")
        for bad, label in (("unknown", "gap unknown"), ("out", "out of tolerance")):
            idx = np.flatnonzero(verdict == bad)
            for n, k in enumerate(idx):
                if not math.isfinite(v[k]):
                    continue
                (pt,) = ax.plot(
                    s[k : k + 1],
                    v[k : k + 1],
                    "o",
                    color=VERDICT_COLOURS[bad],
                    ms=5 if bad == "out" else 4,
                    label=label if n == 0 else None,
                )
                if n < _MAX_TOOLTIPS:
                    gid = f"{name}-{bad}-{n}"
                    pt.set_gid(gid)
                    ch.titles[gid] = _reading_title(rows[int(k)])
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[1].set_xlabel("position along the seam s, mm")
    axes[0].set_title("gap and flush along the seam")
    fig.tight_layout()
    return ch


def tracking(images: Sequence[Row]) -> Chart:
    """Per image: the measured l (mm) and θ − 90° (°), and in simulation the true position and
    angle errors, the straight-run images the figures count (``straight`` and ``following``, the
    run folder's rows) apart from the rest. Rows without ``following`` (the database's, where the
    approach is not marked) show the true errors in one colour, with no straight-run maximum.
    The scale is linear within ±0.1 (mm or °) and logarithmic beyond, so that a tenth of a
    millimetre on a straight run and tens of millimetres at a corner show on one chart; it ends
    at ±150 (beyond the stripes' reach and a quarter turn), where farther points are drawn open."""
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(9, 5.6), sharex=True)
    ch = Chart(fig, "tracking")
    idx = _col(images, "image_idx")
    counted = bool(images) and all("following" in i for i in images)
    straight = np.array([counted and bool(i.get("straight")) and bool(i.get("following")) for i in images], dtype=bool)
    has_truth = any(i.get("position_error_mm") is not None for i in images)
    measured = (_col(images, "offset_mm"), np.degrees(_col(images, "theta_rad") - math.pi / 2))
    true = (_col(images, "position_error_mm"), np.degrees(_col(images, "angle_error_rad")))
    for ax, meas, err, unit, what in (
        (axes[0], measured[0], true[0], "mm", ("l", "position error at x = b")),
        (axes[1], measured[1], true[1], "°", ("θ − 90°", "angle error")),
    ):
        ax.axhline(0.0, color="0.6", lw=0.8, ls=":")
        series = [(meas, np.ones_like(straight), "#6baed6", f"measured {what[0]}")]
        if has_truth and counted:
            series += [
                (err, ~straight, _OTHER, f"true {what[1]}: approach, corners, turns"),
                (err, straight, _TRUE_ERR, f"true {what[1]}: straight runs"),
            ]
        elif has_truth:
            series += [(err, np.ones_like(straight), _TRUE_ERR, f"true {what[1]}")]
        for v, sel, colour, label in series:
            inside = sel & (np.abs(v) <= _TRACKING_LIMIT)
            beyond = sel & (np.abs(v) > _TRACKING_LIMIT)
            ax.plot(idx[inside], v[inside], ".", color=colour, ms=3.5, label=label)
            if beyond.any():
                ax.plot(
                    idx[beyond],
                    np.clip(v[beyond], -_TRACKING_LIMIT, _TRACKING_LIMIT),
                    "o",
                    mfc="none",
                    mec=colour,
                    ms=4.5,
                )
        if has_truth and straight.any() and np.isfinite(err[straight]).any():
            m = float(np.nanmax(np.abs(err[straight])))
            ax.text(
                0.01, 0.95, f"straight-run max |error| {m:.2f} {unit}", transform=ax.transAxes, va="top", fontsize=8
            )
        ax.set_yscale("symlog", linthresh=0.1, linscale=0.5)
        ax.set_ylim(-_TRACKING_LIMIT * 1.3, _TRACKING_LIMIT * 1.3)
        ax.set_ylabel(f"{what[0]} / error, {unit}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[1].set_xlabel("image")
    axes[0].set_title("tracking, per image" + (" (true errors from the simulation)" if has_truth else ""))
    fig.tight_layout()
    return ch
