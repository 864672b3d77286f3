"""End to end in a real browser: Debian's chromium, headless with software WebGL, driven by
Playwright. Loads the page, finds the 3D canvas and the panel, moves a slider with the
keyboard, starts the walk and saves a screenshot to test-output/.

Skipped (with the reason) only when no chromium binary is installed.
"""

from __future__ import annotations

import pathlib
import shutil
import socket
import time
from unittest import mock

import pytest

from app.runner import Reset
from app.server import TeachingApp
from walking.params import param_field
from walking.presets import PRESETS

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None,
                                reason="chromium is not installed (apt-get install chromium)")

OUTPUT = pathlib.Path(__file__).resolve().parents[1] / "test-output"
# Flags that render viser headless without a GPU and keep chromium off the network.
CHROMIUM_FLAGS = [
    "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--no-first-run",
]
VIEWPORT = {"width": 1400, "height": 900}
PAGE_TIMEOUT_MS = 60_000
WAIT_S = 20.0
SLIDER_KEY_PRESSES = 5


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(condition, timeout_s: float = WAIT_S, what: str = "condition") -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if condition():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


@pytest.fixture(scope="module")
def app():
    with mock.patch("viser._client_autobuild.ensure_client_is_built"):
        the_app = TeachingApp(port=free_port())
    the_app.start()
    yield the_app
    the_app.stop()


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
    walk = page.get_by_role("button", name="Walk")
    walk.wait_for()
    assert page.get_by_text("Simulation control").is_visible()
    assert page.get_by_text("When changes apply").is_visible()

    # The step-length slider is the one whose range is step_length's.
    meta = param_field("step_length").metadata
    slider = page.locator(f'[role="slider"][aria-valuemin="{meta["lo"]:g}"]'
                          f'[aria-valuemax="{meta["hi"]:g}"]').first
    slider.scroll_into_view_if_needed()
    slider.focus()
    before = app.runner.state().params.step_length
    assert before == PRESETS["classroom"].step_length
    for _ in range(SLIDER_KEY_PRESSES):
        page.keyboard.press("ArrowRight")
    wait_for(lambda: app.runner.state().params.step_length > before,
             what="the slider to reach the backend")
    after = app.runner.state().params.step_length
    assert before < after <= meta["hi"]

    walk.click()
    wait_for(lambda: app.runner.state().snapshot.t > 0.5, what="0.5 s of walking")
    state = app.runner.state()
    assert not state.snapshot.fell
    page.screenshot(path=str(OUTPUT / "app-browser.png"))
    assert (OUTPUT / "app-browser.png").stat().st_size > 10_000
    app.runner.submit(Reset())
