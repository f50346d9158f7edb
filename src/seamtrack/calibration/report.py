"""The calibration report: one self-contained HTML page (Jinja2 template, inline SVG charts).

Nothing is fetched when it opens: styles and charts are inline. It shows the
head's parameters with their uncertainties, the intrinsic fit's per-view
reprojection errors and the board's coverage of the image, each laser plane's
residuals by view, the mount fit (turn-centre wander, drive path) and every
image that was rejected with its reason.
"""

from __future__ import annotations

import io

from seamtrack.pages import page_environment

__all__ = ["report_html"]


def _svg(fig) -> str:
    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    text = buf.getvalue()
    return text[text.index("<svg") :]


def _charts(cal, m) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = {}
    cam = cal.camera
    # per-view reprojection error
    fig, ax = plt.subplots(figsize=(9, 2.6))
    names = [v.name for v in cam.views]
    ax.bar(range(len(names)), [v.rms_px for v in cam.views], color="#4575b4")
    ax.set_xticks(range(len(names)), names, rotation=70, fontsize=7)
    ax.set_ylabel("RMS reprojection (px)")
    ax.axhline(cam.rms_px, color="#d73027", lw=1, label=f"all views {cam.rms_px:.3f} px")
    ax.legend(fontsize=8)
    out["views"] = _svg(fig)
    # coverage: every corner used, over the image
    fig, ax = plt.subplots(figsize=(9, 2.6))
    w, h = cam.camera.width, cam.camera.height
    for v in cam.views:
        pts = m.detections[v.name].image_points
        ax.plot(pts[:, 0], pts[:, 1], ".", ms=1.5)
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.set_title(f"board corners over the image ({cam.coverage:.0%} of the {w}x{h} image's grid cells)", fontsize=9)
    out["coverage"] = _svg(fig)
    # laser residuals by view
    fig, ax = plt.subplots(figsize=(9, 2.6))
    for _k, (name, f) in enumerate(cal.lasers.items()):
        views = list(f.view_rms_mm)
        ax.plot(range(len(views)), [1000 * f.view_rms_mm[v] for v in views], "o-", label=f"laser {name}")
        ax.set_xticks(range(len(views)), views, rotation=70, fontsize=7)
    ax.set_ylabel("plane residual RMS (µm)")
    ax.legend(fontsize=8)
    out["lasers"] = _svg(fig)
    return out


def report_html(cal, m, *, title: str) -> str:
    """The page's HTML text for a Calibration ``cal`` and its set's measurements ``m``."""
    from seamtrack.calibration.summary import full_summary

    summary = full_summary(cal)
    rejected = dict(summary["camera"]["rejected"])
    rejected.update(summary["lasers"]["rejected"])
    rejected.update({n: d.reason for n, d in m.detections.items() if not d and n not in rejected})
    # the project's page environment (autoescaped, strict about undefined names), four decimals
    template = page_environment("seamtrack.calibration", decimals=4).get_template("report.html.j2")
    return template.render(
        title=title,
        s=summary,
        charts=_charts(cal, m),
        rejected=rejected,
        views=cal.camera.views,
        n_images=len(m.detections),
    )
