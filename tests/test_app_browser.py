"""End to end in a real browser: Debian's chromium, headless with software WebGL, driven by
Playwright. Loads the page, clicks through every tab, drags a slider, starts the walk,
checks that the live charts draw and change, and saves screenshots to test-output/.

Skipped (with the reason) only when no chromium binary is installed.
"""

from __future__ import annotations

import pathlib
import shutil

import pytest
from PIL import Image

from app.protocol import Reset, SetParam
from tests.app_helpers import wait_for as shared_wait_for

# Flags that render viser headless without a GPU and keep chromium off the network.
from view.browser import CHROMIUM_FLAGS, PAGE_TIMEOUT_MS, VIEWPORT
from walking.params import param_field
from walking.presets import PRESETS

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None,
                                reason="chromium is not installed (apt-get install chromium)")

OUTPUT = pathlib.Path(__file__).resolve().parents[1] / "test-output"
WAIT_S = 20.0
SLIDER_DRAG_PX = 30  # drag the step-length thumb this far to the right
SLIDER_DRAG_STEPS = 6
WALK_S = 0.2  # sim time walked before the screenshot
SCENE_FRACTION = 0.6  # the left part of the page shows only the 3D scene
MIN_CANVAS_COLOURS = 50  # a rendered 3D scene has many; a blank canvas has one or two


def wait_for(condition, timeout_s: float = WAIT_S, what: str = "condition") -> None:
    shared_wait_for(condition, timeout_s, what)


@pytest.fixture(scope="module")
def page(app):
    playwright_api = pytest.importorskip("playwright.sync_api")
    with playwright_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        try:
            the_page = browser.new_page(viewport=VIEWPORT)
            the_page.set_default_timeout(PAGE_TIMEOUT_MS)
            the_page.goto(app.url)
            yield the_page
        finally:
            browser.close()


TABS = ("Walk", "Gait", "Controller", "QP", "Plots", "Plan", "Explain")
MIN_CHARTS_DRAWN = 4
LONG_WALK_M = 2.0
CHART_CHANGE_WAIT_S = 1.5  # sim keeps walking this long between two looks at the charts


def _charts(page) -> list[float]:
    """A checksum of the pixels of every visible uPlot chart's canvas (0 for a blank one),
    in page order."""
    return page.evaluate("""() => Array.from(document.querySelectorAll('.uplot canvas'))
        .filter(c => c.offsetParent !== null && c.width > 0)
        .map(c => {
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            let sum = 0;
            for (let i = 0; i < d.length; i += 4) sum += (i % 9973) * d[i + 3];
            return sum;
        })""")


# Each full-page screenshot takes seconds with software WebGL (measured: about 50 s for
# the whole test).
@pytest.mark.timeout(240)
def test_every_tab_a_slider_and_live_charts(app, page):
    """Click through every tab (a screenshot of each in test-output/), drag the step-length
    slider in the Gait tab, walk, and see at least four uPlot charts drawn in the Plots tab
    that change while the robot walks."""
    OUTPUT.mkdir(exist_ok=True)
    page.wait_for_selector("canvas")
    walk = page.get_by_role("button", name="Walk", exact=True)
    walk.wait_for()
    for tab in TABS:
        page.get_by_role("tab", name=tab).click()
        page.screenshot(path=str(OUTPUT / f"tab-{tab.lower()}.png"))
    text = page.inner_text("body")
    assert "When changes apply" in text and "centre of pressure" in text.lower()

    page.get_by_role("tab", name="Gait").click()
    # The step-length slider is the one whose range is step_length's.
    meta = param_field("step_length").metadata
    slider = page.locator(f'[role="slider"][aria-valuemin="{meta["lo"]:g}"]'
                          f'[aria-valuemax="{meta["hi"]:g}"]').first
    slider.scroll_into_view_if_needed()
    before = app.runner.state().params.step_length
    assert before == PRESETS["classroom"].step_length
    box = slider.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + SLIDER_DRAG_PX, y, steps=SLIDER_DRAG_STEPS)
    page.mouse.up()
    wait_for(lambda: app.runner.state().params.step_length > before,
             what="the slider to reach the backend")
    after = app.runner.state().params.step_length
    assert before < after <= meta["hi"]

    # A walk long enough to outlast the slow software-rendered page.
    app.runner.submit(SetParam("distance", LONG_WALK_M))
    page.get_by_role("tab", name="Walk").click()
    walk.click()
    wait_for(lambda: app.runner.state().snapshot.t > WALK_S, what="some walking")
    page.get_by_role("tab", name="Plots").click()
    wait_for(lambda: len(_charts(page)) >= MIN_CHARTS_DRAWN, what="the charts")
    first = _charts(page)
    assert sum(c > 0 for c in first) >= MIN_CHARTS_DRAWN, first
    t0 = app.runner.state().snapshot.t
    state = app.runner.state()
    wait_for(lambda: app.runner.state().snapshot.t > t0 + CHART_CHANGE_WAIT_S,
             what=f"more walking (t = {t0}, running {state.running}, outcome "
                  f"{state.snapshot.outcome!r}, {app.notices.latest(3)})")
    second = _charts(page)
    changed = sum(a != b for a, b in zip(first, second, strict=False))
    assert changed >= MIN_CHARTS_DRAWN, f"{changed} of {len(first)} charts changed"
    state = app.runner.state()
    assert not state.snapshot.fell
    page.screenshot(path=str(OUTPUT / "app-browser.png"))
    # The canvas fills the page and the panel floats on its right. (An element screenshot
    # of the WebGL canvas takes tens of seconds with software rendering; crop instead.)
    shot = Image.open(OUTPUT / "app-browser.png").convert("RGB")
    canvas = shot.crop((0, 0, int(SCENE_FRACTION * shot.width), shot.height))
    colours = canvas.getcolors(maxcolors=1 << 20)
    assert colours is not None and len(colours) > MIN_CANVAS_COLOURS, "the canvas is blank"
    app.runner.submit(SetParam("distance", PRESETS["classroom"].distance))
    app.runner.submit(Reset())
