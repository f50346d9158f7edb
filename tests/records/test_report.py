"""The inspection report, opened in headless Chromium: renders, asks for nothing, shows the verdict and charts."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from seamtrack.records.report import build_report, judge
from seamtrack.records.store import Store
from seamtrack.records.tolerances import Tolerances

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
SCREENSHOT = Path(__file__).parents[2] / "docs" / "images" / "report.png"


def _report(short_run, tmp_path) -> tuple[Path, dict]:
    db, _, run_id, _ = short_run
    with Store(db) as st:
        run, images, readings = st.run(run_id), st.images(run_id), st.readings(run_id)
    tol = Tolerances.from_json(run["tolerances"])
    path = tmp_path / "report.html"
    path.write_text(build_report(run, images, readings, tol, db_path=str(db)), encoding="utf-8")
    return path, judge(run, readings, tol)


def _judged(short_run) -> list[dict]:
    db, _, run_id, _ = short_run
    with Store(db) as st:
        run, readings = st.run(run_id), st.readings(run_id)
    judge(run, readings, Tolerances.from_json(run["tolerances"]))
    return readings


def test_report_is_self_contained(short_run, tmp_path):
    path, _ = _report(short_run, tmp_path)
    text = path.read_text(encoding="utf-8")
    for needle in ("http://", "https://", "<script src", "<link ", "@import", "url(http"):
        assert needle not in text.replace('xmlns="http://www.w3.org/2000/svg"', "")


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None or not _has_playwright():
        if os.environ.get("CI"):
            pytest.fail("headless Chromium (Debian package chromium) and playwright are needed; .ci/run installs them")
        pytest.skip("no chromium / playwright here (apt-get install chromium; pip install playwright)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
        yield b
        b.close()


def _has_playwright() -> bool:
    try:
        import playwright  # noqa: F401
    except ImportError:
        return False
    return True


def test_report_renders_in_chromium_offline_with_verdict_and_charts(short_run, tmp_path, browser):
    path, verdict = _report(short_run, tmp_path)
    page = browser.new_page(viewport={"width": 1000, "height": 1300})
    errors, requests = [], []
    page.on("console", lambda m: errors.append(m.text) if m.type in ("error", "warning") else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("request", lambda r: requests.append(r.url))
    page.goto(path.as_uri())
    page.wait_for_load_state("load")
    assert errors == []
    assert requests == [path.as_uri()]  # the file itself, nothing else
    v = page.locator("#verdict")
    assert v.get_attribute("data-verdict") == verdict["verdict"]
    assert v.inner_text().splitlines()[0] == verdict["verdict"].upper()
    # the verdict comes first: above every chart
    first_chart_y = page.locator("svg.chart").first.bounding_box()["y"]
    assert v.bounding_box()["y"] < first_chart_y
    charts = page.locator("svg.chart")
    names = [charts.nth(i).get_attribute("data-chart") for i in range(charts.count())]
    # the run folder's charts (seamtrack.charts) and the process chart (records.process)
    assert names == ["map", "gap_flush", "process", "tracking"]
    for i in range(charts.count()):
        box = charts.nth(i).bounding_box()
        assert box["width"] > 600 and box["height"] > 300
    # the path of O is drawn on the map, and every in-tolerance gap reading is a marker
    assert page.locator("svg.chart[data-chart=map] g#map-path path").count() == 1
    n_ok = sum(r["verdict"] == "ok" and r["gap_mm"] is not None for r in _judged(short_run))
    assert n_ok > 10
    assert page.locator("svg.chart[data-chart=gap_flush] g#gap-readings use").count() == n_ok
    # ids stay unique with several charts on one page (clip paths, markers)
    ids = page.eval_on_selector_all("[id]", "els => els.map(e => e.id)")
    assert len(ids) == len(set(ids))
    assert page.locator("#worst tr").count() > 2
    shot = tmp_path / "report.png"
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 20_000
    if os.environ.get("SEAMTRACK_SAVE_SCREENSHOTS"):
        SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, SCREENSHOT)
    page.emulate_media(media="print")
    pdf = page.pdf(format="A4")  # printing works (headless Chromium)
    assert pdf[:4] == b"%PDF"
    page.close()
