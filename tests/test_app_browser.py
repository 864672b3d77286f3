"""End to end in a real browser: Debian's chromium, headless with software WebGL, driven by
Playwright. Loads the page, finds the 3D canvas and the panel, moves a slider with the
keyboard, starts the walk and saves a screenshot to test-output/.

Skipped (with the reason) only when no chromium binary is installed.
"""

from __future__ import annotations

import pathlib
import shutil

import pytest
from PIL import Image

from app.runner import Reset

# Flags that render viser headless without a GPU and keep chromium off the network.
from app.screenshot import CHROMIUM_FLAGS, PAGE_TIMEOUT_MS, VIEWPORT
from tests.app_helpers import wait_for as shared_wait_for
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


def test_page_shows_canvas_and_panel_and_a_slider_drives_the_walk(app, page):
    OUTPUT.mkdir(exist_ok=True)
    page.wait_for_selector("canvas")
    walk = page.get_by_role("button", name="Walk", exact=True)
    walk.wait_for()
    text = page.inner_text("body")
    assert "Simulation control" in text and "When changes apply" in text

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

    walk.click()
    wait_for(lambda: app.runner.state().snapshot.t > WALK_S, what="some walking")
    state = app.runner.state()
    assert not state.snapshot.fell
    page.screenshot(path=str(OUTPUT / "app-browser.png"))
    # The canvas fills the page and the panel floats on its right. (An element screenshot
    # of the WebGL canvas takes tens of seconds with software rendering; crop instead.)
    shot = Image.open(OUTPUT / "app-browser.png").convert("RGB")
    canvas = shot.crop((0, 0, int(SCENE_FRACTION * shot.width), shot.height))
    colours = canvas.getcolors(maxcolors=1 << 20)
    assert colours is not None and len(colours) > MIN_CANVAS_COLOURS, "the canvas is blank"
    app.runner.submit(Reset())
