"""The interactive report in a real browser: headless Chromium, driven by Selenium.

``smarttire plot TABLE RECORDING`` and the HTML report of a recording are
opened from disk; each must draw with no console error and request nothing
but the file itself (plotly.js is embedded), a zoom must change the axis
range, and the screenshot of every panel must show something drawn.
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from smarttire.cli import main
from smarttire.io import write
from smarttire.recording import Recording
from smarttire.simulate import simulate_drive
from tests.browser import chromium_driver, page_url, requests_made

pytestmark = pytest.mark.slow  # starting Chromium and drawing: about 10 s

#: The panels of a figure, in CSS pixels of its element: [left, top, width, height].
PANELS_JS = """
const el = document.getElementById(arguments[0]);
const layout = el._fullLayout;
return Object.keys(layout).filter(k => /^yaxis\\d*$/.test(k)).map(k => {
  const y = layout[k], x = layout[y.anchor.replace('x', 'xaxis')];
  return [x._offset, y._offset, x._length, y._length];
});
"""

RELAYOUT_JS = """
const done = arguments[arguments.length - 1];
const el = document.getElementById(arguments[0]);
Plotly.relayout(el, {'xaxis.range': [arguments[1], arguments[2]]})
  .then(() => done(el._fullLayout.xaxis.range));
"""


@pytest.fixture(scope="module")
def pages(tmp_path_factory, small_model_file):
    """``smarttire plot`` of a drive's table with its labels, and its HTML report."""
    folder = tmp_path_factory.mktemp("browser")
    drive = folder / "drive.parquet"
    rec = simulate_drive("load-steps", seed=11, duration=6.0)
    # A short dropout on the lateral axis, so that some revolutions are flagged.
    lateral = rec.acc_lateral.copy()
    lateral[(rec.time > 3.0) & (rec.time < 3.15)] = np.nan
    write(Recording({**rec.channels, "acc_lateral": lateral}, rec.sample_rate, rec.metadata),
          drive)
    runner = CliRunner()
    table = folder / "table.parquet"
    for args in (["estimate", str(drive), "-m", str(small_model_file), "-o", str(table)],
                 ["plot", str(table), str(drive), "-o", str(folder / "plot.html")],
                 ["report", str(drive), "-m", str(small_model_file), "-o",
                  str(folder / "report.html")]):
        res = runner.invoke(main, args)
        assert res.exit_code == 0, res.output
    return folder


@pytest.fixture(scope="module")
def browser():
    with chromium_driver() as driver:
        driver.get("about:blank")
        driver.get_log("performance")  # what Chromium did before the page: not its
        driver.get_log("browser")
        yield driver


def open_page(driver, path):
    """Open ``path``; return the console errors and the URLs requested."""
    page = page_url(path)
    driver.get(page)
    driver.execute_async_script(  # wait until every figure has drawn
        "const done = arguments[arguments.length - 1];"
        "Promise.all([...document.querySelectorAll('.js-plotly-plot')]"
        ".map(el => el._fullLayout ? Promise.resolve() : new Promise(r => el.on"
        "('plotly_afterplot', r)))).then(() => done(true));")
    errors = [e for e in driver.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
    return errors, requests_made(driver.get_log("performance"), page)


def drawn_fraction(png, box):
    """Fraction of the box's pixels that are a trace's colour or a dark line."""
    left, top, width, height = (round(v) for v in box)
    region = png[top:top + height, left:left + width, :3]
    assert region.size, f"panel {box} is outside the screenshot"
    spread = region.max(axis=2) - region.min(axis=2)
    dark = region.max(axis=2) < 0.35
    return float(np.mean((spread > 0.25) | dark))


def test_plot_renders_offline_zooms_and_draws_every_panel(browser, pages, tmp_path):
    import matplotlib.image

    errors, urls = open_page(browser, pages / "plot.html")
    assert not errors, errors
    own = page_url(pages / "plot.html")
    assert [u for u in urls if u != own and not u.startswith("data:")] == []
    assert own in urls
    title = browser.execute_script(
        "return document.getElementById('estimates-time')._fullLayout.title.text")
    assert "against the labels" in title  # the recording's labels are overlaid
    names = browser.execute_script(
        "return document.getElementById('estimates-time').data.map(t => t.name)")
    assert {"load (tracked)", "load (tracked) ±2σ", "load label", "flagged"} <= set(names)

    shot = tmp_path / "time.png"
    browser.find_element("id", "estimates-time").screenshot(str(shot))
    png = matplotlib.image.imread(shot)
    panels = browser.execute_script(PANELS_JS, "estimates-time")
    assert len(panels) == 5  # load, slip angle, tread depth, speed, contact length
    fractions = [drawn_fraction(png, box) for box in panels]
    assert min(fractions) > 0.001, fractions  # a thin line over a panel: about 0.2 %
    blank = np.ones_like(png)  # the check itself can fail: a blank panel is nothing drawn
    assert drawn_fraction(blank, panels[0]) == 0.0

    # hover on the load panel names the quantities with their units
    from selenium.webdriver.common.action_chains import ActionChains

    element = browser.find_element("id", "estimates-time")
    drag = element.find_element("css selector", ".nsewdrag")
    ActionChains(browser).move_to_element(drag).perform()
    text = browser.execute_script(
        "return document.querySelector('#estimates-time .hoverlayer').textContent")
    assert "load (tracked):" in text and "kN" in text

    before = browser.execute_script(
        "return document.getElementById('estimates-time')._fullLayout.xaxis.range")
    mid = 0.5 * (before[0] + before[1])
    after = browser.execute_async_script(RELAYOUT_JS, "estimates-time", before[0], mid)
    assert after[1] == pytest.approx(mid) and after[1] < before[1]

    # a real drag on the distance figure's top panel zooms it too
    element = browser.find_element("id", "estimates-distance")
    browser.execute_script("arguments[0].scrollIntoView()", element)
    drag = element.find_element("css selector", ".nsewdrag")
    start = browser.execute_script(
        "return document.getElementById('estimates-distance')._fullLayout.xaxis.range")
    width = drag.size["width"]
    (ActionChains(browser).move_to_element_with_offset(drag, int(-0.3 * width), 0)
     .click_and_hold().move_by_offset(int(0.4 * width), 0).release().perform())
    zoomed = browser.execute_script(
        "return document.getElementById('estimates-distance')._fullLayout.xaxis.range")
    assert zoomed[1] - zoomed[0] < 0.6 * (start[1] - start[0])
    assert not [e for e in browser.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]


def test_report_renders_offline(browser, pages):
    errors, urls = open_page(browser, pages / "report.html")
    assert not errors, errors
    own = page_url(pages / "report.html")
    assert [u for u in urls if u != own and not u.startswith("data:")] == []
    n = browser.execute_script("return document.querySelectorAll('.js-plotly-plot').length")
    assert n == 2  # against time and against distance
