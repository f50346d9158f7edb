"""The inspection report of one run: a single self-contained HTML file.

No scripts, fonts or pictures are fetched: the charts are inline SVG (hover a
point for its values), the styles inline, so the file opens offline, prints
as it looks, and can be mailed or archived alone. The verdict comes first,
then the seam map with the out-of-tolerance spots, gap and flush along the
seam against their tolerance bands, the worst readings, the tracking errors
and the run's metadata.
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass

import numpy as np

from seamtrack.records.tolerances import Tolerances, leg_verdicts, reading_verdict, run_verdict

__all__ = ["build_report", "judge", "worst_readings"]

_OK, _OUT, _UNK = "#1a9850", "#d73027", "#e6a100"
_VERDICT_COLOUR = {"pass": "#1a9850", "fail": "#d73027", "incomplete": "#e6a100"}


def _e(v) -> str:
    return html.escape(str(v), quote=True)


def _f(v, nd=2, unit="") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{v:.{nd}f}{unit}"


def judge(run: dict, readings: list[dict], tol: Tolerances) -> dict:
    """Verdicts of a run: per reading (added as ``verdict``), per leg, and overall."""
    for r in readings:
        r["verdict"] = reading_verdict(tol, r["gap_mm"], r["flush_mm"])
    legs = leg_verdicts(tol, readings)
    completed = run.get("ended") == "finished"
    return {"verdict": run_verdict(legs, completed=completed), "legs": legs, "completed": completed,
            "readings": len(readings), "out": sum(r["verdict"] == "out" for r in readings),
            "unknown": sum(r["verdict"] == "unknown" for r in readings)}


def _exceed(tol: Tolerances, r: dict) -> float:
    """How far a reading is beyond its tolerance, in units of the tolerance (>0 out)."""
    half_gap = 0.5 * (tol.gap_max_mm - tol.gap_min_mm)
    e = -math.inf
    if r["gap_mm"] is not None:
        e = max(e, (tol.gap_min_mm - r["gap_mm"]) / half_gap, (r["gap_mm"] - tol.gap_max_mm) / half_gap)
    if r["flush_mm"] is not None:
        e = max(e, (abs(r["flush_mm"]) - tol.flush_max_abs_mm) / tol.flush_max_abs_mm)
    return e


def worst_readings(tol: Tolerances, readings: list[dict], n: int = 15) -> list[dict]:
    """The ``n`` readings nearest to (or furthest beyond) their tolerance."""
    return sorted(readings, key=lambda r: -_exceed(tol, r))[:n]


def leg_label(key) -> str:
    seam, leg = key
    if leg is None:
        return "off seam"
    return f"leg {leg}" if seam in (None, 0) else f"seam {seam} leg {leg}"


# --- SVG charts ---------------------------------------------------------------
def _nice_ticks(lo: float, hi: float, n: int = 6) -> list[float]:
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return [lo]
    raw = (hi - lo) / n
    mag = 10 ** math.floor(math.log10(raw))
    step = min((m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw), default=10 * mag)
    start = math.ceil(lo / step) * step
    return [round(start + i * step, 10) for i in range(int((hi - start) / step) + 1)]


@dataclass
class _Chart:
    """A plot area with linear axes, drawn as SVG."""

    x0: float
    x1: float
    y0: float
    y1: float
    width: int = 900
    height: int = 260
    left: int = 64
    right: int = 16
    top: int = 14
    bottom: int = 40
    equal: bool = False

    def __post_init__(self) -> None:
        for a, b in (("x0", "x1"), ("y0", "y1")):
            if not getattr(self, b) > getattr(self, a):
                setattr(self, b, getattr(self, a) + 1.0)
        if self.equal:  # same scale on both axes; grow the short range
            pw, ph = self.width - self.left - self.right, self.height - self.top - self.bottom
            sx, sy = (self.x1 - self.x0) / pw, (self.y1 - self.y0) / ph
            s = max(sx, sy)
            cx, cy = 0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1)
            self.x0, self.x1 = cx - 0.5 * s * pw, cx + 0.5 * s * pw
            self.y0, self.y1 = cy - 0.5 * s * ph, cy + 0.5 * s * ph
        self.parts: list[str] = []

    def X(self, x) -> float:
        return self.left + (x - self.x0) / (self.x1 - self.x0) * (self.width - self.left - self.right)

    def Y(self, y) -> float:
        return self.height - self.bottom - (y - self.y0) / (self.y1 - self.y0) * (self.height - self.top - self.bottom)

    def band(self, lo, hi, colour="#1a9850", opacity=0.12) -> None:
        lo, hi = max(lo, self.y0), min(hi, self.y1)
        if hi > lo:
            self.parts.append(f'<rect x="{self.left}" y="{self.Y(hi):.1f}" '
                              f'width="{self.width - self.left - self.right}" '
                              f'height="{self.Y(lo) - self.Y(hi):.1f}" fill="{colour}" fill-opacity="{opacity}"/>')

    def hline(self, y, colour="#1a9850", dash="5,3") -> None:
        if self.y0 <= y <= self.y1:
            self.parts.append(f'<line x1="{self.left}" x2="{self.width - self.right}" y1="{self.Y(y):.1f}" '
                              f'y2="{self.Y(y):.1f}" stroke="{colour}" stroke-dasharray="{dash}"/>')

    def polyline(self, xs, ys, colour="#555", width=1.2, dash=None, cls="") -> None:
        pts = []
        segs = []
        for x, y in zip(xs, ys, strict=True):
            if x is None or y is None or not (math.isfinite(x) and math.isfinite(y)):
                if pts:
                    segs.append(pts)
                pts = []
                continue
            pts.append(f"{self.X(x):.1f},{self.Y(y):.1f}")
        if pts:
            segs.append(pts)
        d = f' stroke-dasharray="{dash}"' if dash else ""
        c = f' class="{cls}"' if cls else ""
        for s in segs:
            self.parts.append(f'<polyline{c} fill="none" stroke="{colour}" stroke-width="{width}"{d} '
                              f'points="{" ".join(s)}"/>')

    def dot(self, x, y, colour, r=2.2, title=None, ring=False) -> None:
        if x is None or y is None:
            return
        style = f'fill="none" stroke="{colour}" stroke-width="1.6"' if ring else f'fill="{colour}"'
        t = f"<title>{_e(title)}</title>" if title else ""
        self.parts.append(f'<circle cx="{self.X(x):.1f}" cy="{self.Y(y):.1f}" r="{r}" {style}>{t}</circle>')

    def svg(self, xlabel: str, ylabel: str, label: str) -> str:
        w, h, L, R, T, B = self.width, self.height, self.left, self.right, self.top, self.bottom
        axes = [f'<rect x="{L}" y="{T}" width="{w - L - R}" height="{h - T - B}" fill="none" stroke="#999"/>']
        for t in _nice_ticks(self.x0, self.x1, 8):
            x = self.X(t)
            axes.append(f'<line x1="{x:.1f}" x2="{x:.1f}" y1="{T}" y2="{h - B}" stroke="#eee"/>'
                        f'<text x="{x:.1f}" y="{h - B + 14}" text-anchor="middle">{t:g}</text>')
        for t in _nice_ticks(self.y0, self.y1, 5):
            y = self.Y(t)
            axes.append(f'<line x1="{L}" x2="{w - R}" y1="{y:.1f}" y2="{y:.1f}" stroke="#eee"/>'
                        f'<text x="{L - 6}" y="{y + 4:.1f}" text-anchor="end">{t:g}</text>')
        axes.append(f'<text x="{L + (w - L - R) / 2}" y="{h - 6}" text-anchor="middle">{_e(xlabel)}</text>')
        axes.append(f'<text transform="translate(14,{T + (h - T - B) / 2}) rotate(-90)" text-anchor="middle">'
                    f'{_e(ylabel)}</text>')
        clip = f'clip-path="url(#clip-{_e(label)})"'
        return (f'<svg class="chart" role="img" aria-label="{_e(label)}" data-chart="{_e(label)}" '
                f'viewBox="0 0 {w} {h}" xmlns="http://www.w3.org/2000/svg">'
                f'<defs><clipPath id="clip-{_e(label)}"><rect x="{L}" y="{T}" width="{w - L - R}" '
                f'height="{h - T - B}"/></clipPath></defs>'
                + "".join(axes) + f'<g {clip}>' + "".join(self.parts) + "</g></svg>")


def _range(values, pad=0.05, at_least=None):
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if at_least:
        v = np.concatenate([v, np.asarray(at_least, dtype=float)])
    if v.size == 0:
        return 0.0, 1.0
    lo, hi = float(v.min()), float(v.max())
    span = hi - lo if hi > lo else max(abs(hi), 1.0)
    return lo - pad * span, hi + pad * span


def _reading_title(r: dict) -> str:
    return (f"image {r['image_idx']} stripe {r['stripe']} s={_f(r['s_mm'], 1)} mm: gap {_f(r['gap_mm'], 3)} mm, "
            f"flush {_f(r['flush_mm'], 3)} mm ({r['verdict']})")


def _map_svg(run, images, readings) -> str:
    sim = run["simulated"] and any(i["true_x_mm"] is not None for i in images)
    frame = "world" if sim else "odom"
    xs, ys = [], []
    seams = run.get("seam_polylines") or []
    for s in seams:
        a = np.asarray(s)
        xs += list(a[:, 0])
        ys += list(a[:, 1])
    px = [i["true_x_mm"] if sim else i["odom_x_mm"] for i in images]
    py = [i["true_y_mm"] if sim else i["odom_y_mm"] for i in images]
    rx = [r["world_x_mm"] if sim else r["odom_x_mm"] for r in readings]
    ry = [r["world_y_mm"] if sim else r["odom_y_mm"] for r in readings]
    x0, x1 = _range(xs + px + rx, 0.04)
    y0, y1 = _range(ys + py + ry, 0.04)
    ch = _Chart(x0, x1, y0, y1, width=900, height=520, equal=True)
    for s in seams:
        a = np.asarray(s)
        ch.polyline(a[:, 0], a[:, 1], "#888", 3.0)
    if sim:
        ch.polyline([i["odom_x_mm"] for i in images], [i["odom_y_mm"] for i in images], "#9ecae1", 1.0, "4,3")
    ch.polyline(px, py, "#2171b5", 1.4, cls="path")
    if images:
        ch.dot(px[0], py[0], "#2171b5", 5, "start")
        ch.dot(px[-1], py[-1], "#08306b", 5, f"end (image {images[-1]['idx']})")
    for r, x, y in zip(readings, rx, ry, strict=True):
        if r["verdict"] == "ok":
            ch.dot(x, y, _OK, 1.6)
    for r, x, y in zip(readings, rx, ry, strict=True):
        if r["verdict"] == "unknown":
            ch.dot(x, y, _UNK, 1.8, _reading_title(r))
    for r, x, y in zip(readings, rx, ry, strict=True):
        if r["verdict"] == "out":
            ch.dot(x, y, _OUT, 5.5, _reading_title(r), ring=True)
    return ch.svg(f"x ({frame}), mm", f"y ({frame}), mm", "map")


def _along_svg(readings, key: str, tol: Tolerances, label: str) -> str:
    s = [r["s_mm"] for r in readings]
    v = [r[key] for r in readings]
    true_key = f"true_{key}"
    tv = [r.get(true_key) for r in readings]
    if key == "gap_mm":
        lo, hi = tol.gap_min_mm, tol.gap_max_mm
    else:
        lo, hi = -tol.flush_max_abs_mm, tol.flush_max_abs_mm
    y0, y1 = _range(v + tv, 0.08, at_least=[lo, hi])
    x0, x1 = _range(s, 0.01)
    ch = _Chart(x0, x1, y0, y1)
    ch.band(lo, hi)
    ch.hline(lo)
    ch.hline(hi)
    order = np.argsort(np.asarray(s, dtype=float)) if s else []
    if any(t is not None for t in tv):
        ch.polyline([s[i] for i in order], [tv[i] for i in order], "#777", 1.0, cls="truth")
    for i in order:
        r = readings[i]
        if v[i] is None:
            continue
        colour = _OUT if r["verdict"] == "out" else (_UNK if r["verdict"] == "unknown" else _OK)
        ch.dot(s[i], v[i], colour, 3.2 if r["verdict"] == "out" else 2.0,
               _reading_title(r) if r["verdict"] != "ok" else None)
    return ch.svg("position along the seam s, mm", label, key)


def _robust_range(values, at_least=(0.0,)):
    """A y range that shows the bulk of the values (5th–95th percentile, widened);
    points beyond it are drawn at its edge as open markers."""
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return _range([], at_least=list(at_least))
    lo, hi = np.percentile(v, [5, 95])
    span = max(hi - lo, 1e-6)
    lo, hi = min(lo - 0.5 * span, *at_least), max(hi + 0.5 * span, *at_least)
    lo, hi = float(max(lo, min(v.min(), *at_least))), float(min(hi, max(v.max(), *at_least)))
    return (lo, hi) if hi > lo else (lo, lo + 1.0)


def _tracking_svg(images, key_meas, key_true, label, scale=1.0, offset=0.0, chart=""):
    idx = [i["idx"] for i in images]
    meas = [None if i[key_meas] is None else (i[key_meas] - offset) * scale for i in images]
    true = [None if (key_true is None or i.get(key_true) is None) else i[key_true] * scale for i in images]
    y0, y1 = _robust_range(meas + true)
    pad = 0.06 * (y1 - y0 if y1 > y0 else 1.0)
    y0, y1 = y0 - pad, y1 + pad
    ch = _Chart(-0.5, max(idx, default=0) + 0.5, y0, y1, height=220)
    ch.hline(0.0, "#999", "2,2")
    r = 1.8 if len(idx) < 400 else 1.2
    for series, colour in ((meas, "#2171b5"), (true, "#d94801")):
        for k, v in zip(idx, series, strict=True):
            if v is None:
                continue
            if v < y0 or v > y1:
                ch.dot(k, min(max(v, y0 + pad / 2), y1 - pad / 2), colour, 2.6, f"image {k}: {v:.2f} (off scale)",
                       ring=True)
            else:
                ch.dot(k, v, colour, r)
    return ch.svg("image", label, chart)


# --- the page ---------------------------------------------------------------------
_CSS = """
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;color:#222;
max-width:960px;margin:0 auto;padding:16px}
h1{font-size:22px;margin:0 0 4px}h2{font-size:17px;margin:26px 0 8px;border-bottom:1px solid #ddd}
.verdict{border-radius:8px;padding:14px 18px;color:#fff;margin:10px 0 6px}
.verdict .big{font-size:30px;font-weight:700;letter-spacing:.04em}
table{border-collapse:collapse;width:100%;font-size:13px}th,td{padding:3px 6px;border-bottom:1px solid #eee;
text-align:right}th:first-child,td:first-child{text-align:left}th{background:#f6f6f6}
td.pass,td.ok{color:#1a7f37;font-weight:600}td.fail,td.out{color:#c62828;font-weight:600}
td.unknown,td.incomplete,td.notmeasured{color:#a66b00}
svg.chart{width:100%;height:auto;font-size:11px;fill:#333;background:#fff}
.legend{font-size:12px;color:#555}.legend span{display:inline-block;margin-right:14px}
.sw{display:inline-block;width:10px;height:10px;border-radius:50%;margin-right:4px;vertical-align:-1px}
dl.meta{display:grid;grid-template-columns:max-content 1fr;gap:2px 14px;font-size:13px}dl.meta dt{color:#666}
dl.meta dd{margin:0}pre{font-size:11px;background:#f7f7f7;padding:8px;overflow:auto}
.fig{break-inside:avoid;page-break-inside:avoid}
@media print{body{max-width:none;padding:0}h2{break-after:avoid}.verdict{-webkit-print-color-adjust:exact;
print-color-adjust:exact}details{display:block}details>summary{display:none}}
"""


def _stat_rows(summary: dict | None) -> str:
    if not summary:
        return ""
    st = summary.get("straight") or {}
    rows = []

    def row(name, d, unit):
        if d and d.get("max") is not None:
            rows.append(f"<tr><td>{_e(name)}</td><td>{_f(d['max'], 2)}</td><td>{_f(d['rms'], 2)}</td>"
                        f"<td>{_f(d['mean'], 2)}</td><td>{unit}</td></tr>")

    row("true position error at the image centre (x = b)", st.get("position_error_mm"), "mm")
    row("true position error at O", st.get("position_error_at_o_mm"), "mm")
    row("true angle error", st.get("angle_error_deg"), "°")
    meas = summary.get("measured") or {}
    row("measured |l|", meas.get("position_mm"), "mm")
    row("measured |θ − 90°|", meas.get("angle_deg"), "°")
    if not rows:
        return ""
    n = st.get("images")
    return (f"<p>Over the straight-run images ({_e(n)} of {_e(summary.get('images'))}: O at least 100 mm from "
            "both ends of its leg, heading within 30° of it, after the approach), as the reference experiment "
            "reported them:</p><table><tr><th>figure</th><th>max</th><th>rms</th><th>mean</th><th></th></tr>"
            + "".join(rows) + "</table>")


def build_report(run: dict, images: list[dict], readings: list[dict], tol: Tolerances, *,
                 db_path: str = "") -> str:
    """The report's HTML (one self-contained document)."""
    j = judge(run, readings, tol)
    verdict = j["verdict"]
    legs = j["legs"]
    n_fail = sum(d["verdict"] == "fail" for d in legs.values())
    summary = run.get("summary") or {}
    cover = summary.get("coverage") or None
    title = f"Seam inspection — run {run['id']} — {run.get('world') or run.get('site') or 'robot'}"
    why = {
        "pass": "every leg measured and within tolerance, and the run went once round",
        "fail": f"{j['out']} reading{'s' if j['out'] != 1 else ''} out of tolerance on {n_fail} "
                f"leg{'s' if n_fail != 1 else ''}",
        "incomplete": "no reading out of tolerance, but " + (
            f"the run did not finish ({run.get('state')}: {run.get('reason') or 'no reason recorded'})"
            if not j["completed"] else "some legs have too few readings to vouch for them"),
    }[verdict]
    out = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{_e(title)}</title>"
           f"<meta name='viewport' content='width=device-width,initial-scale=1'><style>{_CSS}</style></head><body>"]
    out.append(f"<h1>{_e(title)}</h1><div class='sub'>{_e(run['started_utc'])} · {_e(run['controller'])} controller"
               f"{' · simulation (' + _e(run['noise']) + ', seed ' + _e(run['seed']) + ')' if run['simulated'] else ''}"
               "</div>")
    out.append(f"<div class='verdict' id='verdict' data-verdict='{verdict}' "
               f"style='background:{_VERDICT_COLOUR[verdict]}'><div class='big'>{verdict.upper()}</div>"
               f"<div>{_e(why)}.</div><div>{j['readings']} readings on {len(legs)} legs; tolerances "
               f"{_e(tol.describe())}"
               + (f"; {100 * cover['fraction']:.1f} % of the seam's {cover['seam_mm']:.0f} mm within 5 mm of a "
                  "reading" if cover and cover.get("fraction") is not None else "") + ".</div></div>")
    # legs
    out.append("<h2>Seam legs</h2><table><tr><th>leg</th><th>readings</th><th>out</th><th>gap unknown</th>"
               "<th>gap min–max, mm</th><th>flush min–max, mm</th><th>s, mm</th><th>verdict</th></tr>")
    for key, d in legs.items():
        rs = [r for r in readings if (r.get("seam"), r["leg"]) == key]
        g = [r["gap_mm"] for r in rs if r["gap_mm"] is not None]
        f = [r["flush_mm"] for r in rs if r["flush_mm"] is not None]
        s = [r["s_mm"] for r in rs]
        cls = d["verdict"].replace(" ", "")
        out.append(f"<tr><td>{_e(leg_label(key))}</td><td>{d['readings']}</td><td>{d['out']}</td><td>{d['unknown']}</td>"
                   f"<td>{_f(min(g, default=None), 3)}–{_f(max(g, default=None), 3)}</td>"
                   f"<td>{_f(min(f, default=None), 3)}–{_f(max(f, default=None), 3)}</td>"
                   f"<td>{_f(min(s, default=None), 0)}–{_f(max(s, default=None), 0)}</td>"
                   f"<td class='{cls}'>{_e(d['verdict'])}</td></tr>")
    out.append("</table>")
    if readings and readings[0]["leg_source"] == "odom":
        out.append("<p class='legend'>Legs told apart by the seam's heading in the odometry frame (no world "
                   "model); positions along the seam are distances travelled.</p>")
    # map
    frame = "world" if run["simulated"] else "odometry"
    out.append(f"<h2>Seam map</h2><div class='fig'>{_map_svg(run, images, readings)}"
               f"<div class='legend'><span><i class='sw' style='background:#888'></i>seam"
               f"{' (true)' if run.get('seam_polylines') else ''}</span>"
               f"<span><i class='sw' style='background:#2171b5'></i>robot path (O, {frame} frame)</span>"
               + ("<span><i class='sw' style='background:#9ecae1'></i>odometry path</span>" if run["simulated"] else "")
               + f"<span><i class='sw' style='background:{_OK}'></i>in tolerance</span>"
               f"<span><i class='sw' style='border:2px solid {_OUT}'></i>out of tolerance</span>"
               f"<span><i class='sw' style='background:{_UNK}'></i>gap unknown</span></div></div>")
    # gap and flush
    out.append("<h2>Gap and flush along the seam</h2>")
    out.append(f"<div class='fig'>{_along_svg(readings, 'gap_mm', tol, 'gap, mm')}</div>")
    out.append(f"<div class='fig'>{_along_svg(readings, 'flush_mm', tol, 'flush (right − left), mm')}</div>")
    out.append("<div class='legend'><span><i class='sw' style='background:#1a9850;opacity:.3'></i>tolerance band"
               f"</span><span><i class='sw' style='background:{_OK}'></i>reading in</span>"
               f"<span><i class='sw' style='background:{_OUT}'></i>reading out</span>"
               + ("<span><i class='sw' style='background:#777'></i>true value (simulation)</span>"
                  if any(r.get("true_gap_mm") is not None for r in readings) else "") + "</div>")
    # worst readings
    worst = worst_readings(tol, readings)
    out.append("<h2>Worst readings</h2><table id='worst'><tr><th>#</th><th>image</th><th>stripe</th><th>leg</th>"
               "<th>s, mm</th><th>x, mm</th><th>y, mm</th><th>gap, mm</th><th>flush, mm</th>"
               + ("<th>true gap</th><th>true flush</th>" if run["simulated"] else "")
               + "<th>quality</th><th>verdict</th></tr>")
    for k, r in enumerate(worst, 1):
        x = r["world_x_mm"] if r["world_x_mm"] is not None else r["odom_x_mm"]
        y = r["world_y_mm"] if r["world_y_mm"] is not None else r["odom_y_mm"]
        out.append(f"<tr><td>{k}</td><td>{r['image_idx']}</td><td>{_e(r['stripe'])}</td>"
                   f"<td>{_e(leg_label((r.get('seam'), r['leg'])))}</td><td>{_f(r['s_mm'], 1)}</td><td>{_f(x, 1)}</td>"
                   f"<td>{_f(y, 1)}</td><td>{_f(r['gap_mm'], 3)}</td><td>{_f(r['flush_mm'], 3)}</td>"
                   + (f"<td>{_f(r['true_gap_mm'], 3)}</td><td>{_f(r['true_flush_mm'], 3)}</td>"
                      if run["simulated"] else "")
                   + f"<td>{_f(r['quality'], 2)}</td><td class='{r['verdict']}'>{r['verdict']}</td></tr>")
    out.append("</table>")
    # tracking
    out.append("<h2>Tracking</h2>")
    out.append(_stat_rows(summary))
    has_truth = any(i.get("position_error_mm") is not None for i in images)
    out.append("<div class='fig'>" + _tracking_svg(images, "offset_mm", "position_error_mm" if has_truth else None,
                                                   "l (measured) / true position error, mm", chart="position")
               + "</div><div class='fig'>"
               + _tracking_svg(images, "theta_rad", "angle_error_rad" if has_truth else None,
                               "θ − 90° (measured) / true angle error, °", scale=180 / math.pi, offset=math.pi / 2,
                               chart="angle") + "</div>")
    out.append("<div class='legend'><span><i class='sw' style='background:#2171b5'></i>measured by the robot "
               "(l, θ − 90°)</span><span><i class='sw' style='border:2px solid #2171b5'></i>off scale (hover for "
               "the value)</span>" + ("<span><i class='sw' style='background:#d94801'></i>true error "
                                       "(simulation)</span>" if has_truth else "") + "</div>")
    cases = {}
    for i in images:
        cases[i["case_"]] = cases.get(i["case_"], 0) + 1
    searches = sum(i["search"] for i in images)
    vis = [i["vision_ms"] for i in images if i["vision_ms"] is not None]
    out.append(f"<p>{len(images)} images ({', '.join(f'{v} {k}' for k, v in sorted(cases.items()))}); "
               f"{searches} search rotations; "
               f"vision {_f(float(np.median(vis)) if vis else None, 1)} ms median per image"
               + (f"; corners passed {summary['corners']['passed']} of {summary['corners']['total']}"
                  if summary.get("corners") else "") + ".</p>")
    # metadata
    meta = [("run id", run["id"]), ("started (UTC)", run["started_utc"]), ("ended (UTC)", run["ended_utc"] or "–"),
            ("how it ended", f"{run['state']}: {run.get('reason') or ''}"),
            ("world / site", run.get("world") or run.get("site")),
            ("robot", run.get("robot")), ("controller", run["controller"]),
            ("simulation", f"noise {run['noise']}, seed {run['seed']}" if run["simulated"] else "no (hardware)"),
            ("sensor head", run.get("sensor_name")), ("software", f"seamtrack {run['software_version']}"),
            ("host", run.get("host")), ("tolerances", tol.describe()), ("database", db_path),
            ("log (MCAP)", run.get("mcap_path") or "–"),
            ("images / readings", f"{run['n_images']} / {run['n_readings']}")]
    out.append("<h2>Run</h2><dl class='meta'>" + "".join(f"<dt>{_e(k)}</dt><dd>{_e(v)}</dd>" for k, v in meta)
               + "</dl>")
    if run.get("sensor_calibration"):
        out.append(f"<details><summary>Sensor calibration used by the vision</summary><pre>"
                   f"{_e(run['sensor_calibration'])}</pre></details>")
    if run.get("robot_config"):
        out.append(f"<details><summary>Robot configuration</summary><pre>"
                   f"{_e(json.dumps(run['robot_config'], indent=1))}</pre></details>")
    out.append("</body></html>")
    return "".join(out)
