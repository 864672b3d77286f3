"""End to end in a real browser: Debian's chromium, headless with software WebGL, driven by
Playwright. Loads the page, clicks through every tab, drags a slider, starts the walk,
checks that the live charts draw and change, checks an exercise in the Exercises tab
while the walk goes on, and saves screenshots to test-output/.

Skipped (with the reason) only when no chromium binary is installed.
"""

from __future__ import annotations

import pathlib
import re
import shutil
import time

import numpy as np
import pytest
from PIL import Image

from app.protocol import LoadPreset, Pause, Push, Reset, SetParam, ShowMoment, Walk
from tests.app_helpers import RUNAWAY_S, wait_event, wait_processed, wait_sim

# Flags that render viser headless without a GPU and keep chromium off the network.
from view.browser import CHROMIUM_FLAGS, VIEWPORT
from walking.params import param_field
from walking.presets import PRESETS

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None,
                                reason="chromium is not installed (apt-get install chromium)")

OUTPUT = pathlib.Path(__file__).resolve().parents[1] / "test-output"
BROWSER_TEST_TIMEOUT_S = 1800  # a runaway guard only
PAGE_POLL_S = 0.5  # a look at the page (its charts' pixels) costs the page too
SLIDER_DRAG_PX = 30  # drag the step-length thumb this far to the right
SLIDER_DRAG_STEPS = 6
WALK_S = 0.2  # sim time walked before the screenshot
SCENE_FRACTION = 0.6  # the left part of the page shows only the 3D scene
MIN_CANVAS_COLOURS = 50  # a rendered 3D scene has many; a blank canvas has one or two


@pytest.fixture(scope="module")
def page(app):
    playwright_api = pytest.importorskip("playwright.sync_api")
    with playwright_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        try:
            the_page = browser.new_page(viewport=VIEWPORT)
            # Playwright waits for what the page shows; its timeout is a runaway guard
            # (with software WebGL on a loaded 2-core machine a tab takes many seconds).
            the_page.set_default_timeout(RUNAWAY_S * 1000)
            the_page.goto(app.url)
            # As on any machine without a GPU: software WebGL draws a frame of the full
            # lighting in seconds (benchmarks/browser_load.py), so the light display
            # goes on, from the page's own checkbox, before the tests look at the page.
            the_page.get_by_text("Display", exact=True).first.click()  # its folder
            the_page.get_by_label("light display").check()
            wait_event(lambda: app.controls.values.light_display, "the light display")
            yield the_page
        finally:
            browser.close()


TABS = ("Walk", "Gait", "Controller", "QP", "Plots", "Plan", "Exercises", "Explain")
MIN_CHARTS_DRAWN = 4
LONG_WALK_M = 2.0
CHART_CHANGE_WAIT_S = 1.5  # sim keeps walking this long between two looks at the charts
SIM_TIME = re.compile(r"Sim time:\s*([0-9.]+) s")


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


def _page_sim_time(page) -> float:
    """The sim time the page's status shows (-1 before it shows one)."""
    match = SIM_TIME.search(page.inner_text("body"))
    return float(match.group(1)) if match else -1.0


def _changed(first: list[float], second: list[float]) -> int:
    return sum(a != b for a, b in zip(first, second, strict=False))


class Stages:
    """Prints how long each stage of the test took (software WebGL on a loaded machine
    makes some of them minutes long)."""

    def __init__(self) -> None:
        self._last = time.perf_counter()

    def done(self, stage: str) -> None:
        now = time.perf_counter()
        print(f"browser test: {stage} in {now - self._last:.1f} s", flush=True)
        self._last = now


# Each full-page screenshot takes seconds with software WebGL (measured: about 50 s for
# the whole test on a quiet machine, 10 min with other work on both cores); the timeout is
# a runaway guard only.
@pytest.mark.timeout(BROWSER_TEST_TIMEOUT_S)
def test_every_tab_a_slider_and_live_charts(app, page):
    """Click through every tab (a screenshot of each in test-output/), drag the step-length
    slider in the Gait tab, walk, and see at least four uPlot charts drawn in the Plots tab
    that change while the robot walks."""
    OUTPUT.mkdir(exist_ok=True)
    stages = Stages()
    page.wait_for_selector("canvas")
    walk = page.get_by_role("button", name="Walk", exact=True)
    walk.wait_for()
    stages.done("the page")
    for tab in TABS:
        page.get_by_role("tab", name=tab).click()
        page.screenshot(path=str(OUTPUT / f"tab-{tab.lower()}.png"))
    stages.done(f"{len(TABS)} tabs photographed")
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
    wait_event(lambda: app.runner.state().params.step_length > before,
               "the slider to reach the backend")
    after = app.runner.state().params.step_length
    assert before < after <= meta["hi"]
    stages.done("the slider")

    # A walk long enough to outlast the slow software-rendered page.
    app.runner.submit(SetParam("distance", LONG_WALK_M))
    page.get_by_role("tab", name="Walk").click()
    walk.click()
    wait_event(lambda: _page_sim_time(page) > WALK_S, "the page to show some walking",
               PAGE_POLL_S)
    page.get_by_role("tab", name="Plots").click()
    wait_event(lambda: sum(c > 0 for c in _charts(page)) >= MIN_CHARTS_DRAWN,
               "the page to draw the charts", PAGE_POLL_S)
    stages.done("walking, the charts drawn")
    first = _charts(page)
    assert sum(c > 0 for c in first) >= MIN_CHARTS_DRAWN, first
    t0 = app.runner.state().snapshot.t
    wait_sim(app, lambda s: s.snapshot.t > t0 + CHART_CHANGE_WAIT_S, "more walking")
    wait_event(lambda: _changed(first, _charts(page)) >= MIN_CHARTS_DRAWN,
               "the page to redraw the charts", PAGE_POLL_S)
    second = _charts(page)
    changed = _changed(first, second)
    stages.done("the charts redrawn")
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


@pytest.mark.timeout(BROWSER_TEST_TIMEOUT_S)
def test_exercises_tab_checks_the_sliders_gait_while_the_page_goes_on(app, page):
    """Choose an exercise in the Exercises tab and press Check: the check of the sliders'
    gait (classroom: T_DSP 0.75 s, above dsp-timing's 0.5 s) runs off the page and comes
    back as FAIL with its numbers, while the walk goes on and the page keeps showing it."""
    OUTPUT.mkdir(exist_ok=True)
    stages = Stages()
    app.runner.submit(SetParam("distance", LONG_WALK_M))
    page.get_by_role("tab", name="Walk").click()
    page.get_by_role("button", name="Walk", exact=True).click()
    wait_sim(app, lambda s: s.running and s.snapshot.t > WALK_S, "the walk to start")
    page.get_by_role("tab", name="Exercises").click()
    page.locator("input[value^='1. Balance']").first.click()
    page.get_by_role("option", name="2. A quick double support", exact=False).click()
    page.get_by_text("T_DSP at most 0.5 s", exact=False).first.wait_for()
    stages.done("an exercise chosen")
    checks_before = app.checks.checks_run
    t0 = app.runner.state().snapshot.t
    page.get_by_role("button", name="Check", exact=True).click()
    page.get_by_text("FAIL", exact=True).first.wait_for()
    stages.done("the check's verdict shown")
    assert app.checks.checks_run == checks_before + 1
    text = page.inner_text("body")
    t_dsp = f"{PRESETS['classroom'].t_dsp:g} s"
    assert "T_DSP" in text and t_dsp in text and "<= 0.5 s" in text, text[-2000:]
    assert "python -m walking.exercises check dsp-timing" in text
    # The walk went on while the check ran, and the page showed it.
    wait_sim(app, lambda s: s.snapshot.t > t0 + CHART_CHANGE_WAIT_S, "more walking")
    page.screenshot(path=str(OUTPUT / "tab-exercises-checked.png"))
    assert not app.runner.state().snapshot.fell
    app.runner.submit(SetParam("distance", PRESETS["classroom"].distance))
    app.runner.submit(Reset())


# Forward on classroom, pushed anywhere in 1.2-1.9 s of its walk, 12 N s fells it within
# 1.7 s (`python -m walking --preset classroom --distance 2 --push AT:12:0`); 8 N s fell at
# 1.2 s but walked on from 1.3 s, and the page may land the push a few polls late.
REWIND_PUSH_NS = 12.0
PUSH_AT_S = 1.2
REWIND_TO_S = 1.1  # the moment rewound to, before the push (then Back: 1.0 s)
BRANCH_STEP_LENGTH_M = 0.07  # the branch's changed parameter (classroom: 0.05 m)
BRANCH_WALK_S = 0.3  # the branch walks this long past the abandoned future's fall


@pytest.mark.timeout(BROWSER_TEST_TIMEOUT_S)
def test_rewind_and_branch(app, page):
    """The first future: a push makes the robot fall. Rewind to before the push on the
    page's timeline (the Back button), change the step length, Branch from here: the
    branch walks on, and the page draws both futures (the abandoned one as muted paths
    in the scene and faded lines in the charts). Screenshots in test-output/."""
    OUTPUT.mkdir(exist_ok=True)
    stages = Stages()
    run = app.runner
    wait_processed(app, run.submit(Reset()), "the reset")
    run.submit(SetParam("distance", LONG_WALK_M))
    page.wait_for_selector("canvas")
    page.get_by_role("tab", name="Walk").click()
    page.get_by_role("button", name="Walk", exact=True).click()
    wait_sim(app, lambda s: s.snapshot.t >= PUSH_AT_S, "walking to the push")
    run.submit(Push((REWIND_PUSH_NS, 0.0, 0.0)))
    wait_sim(app, lambda s: s.snapshot.fell, "the fall")
    fall_s = run.state().snapshot.t
    stages.done(f"the first future: fell at {fall_s:.2f} s")

    wait_processed(app, run.submit(ShowMoment(REWIND_TO_S)), "the rewind")
    page.get_by_role("button", name="Back 0.1 s").click()
    wait_event(lambda: (run.state().timeline.viewing_s or 0.0) < REWIND_TO_S - 0.05,
               "the Back button", PAGE_POLL_S)
    viewing_s = run.state().timeline.viewing_s
    wait_event(lambda: f"Rewound to t = {viewing_s:.3f} s" in page.inner_text("body"),
               "the page to show the moment", PAGE_POLL_S)
    page.screenshot(path=str(OUTPUT / "rewind-moment.png"))
    stages.done(f"rewound to {viewing_s:.3f} s")

    run.submit(SetParam("step_length", BRANCH_STEP_LENGTH_M))
    page.get_by_role("button", name="Branch from here").click()
    wait_sim(app, lambda s: s.timeline.branch == 1, "the branch")
    branched_at = run.state().timeline.branched_at_s
    assert branched_at <= viewing_s + 1e-9 and branched_at < PUSH_AT_S
    wait_sim(app, lambda s: s.snapshot.t > fall_s + BRANCH_WALK_S or s.snapshot.fell,
             "the branch to walk on")
    state = run.state()
    assert not state.snapshot.fell, "the branch (no push) fell"
    assert run.abandoned is not None and run.abandoned.outcome == "fell"
    wait_processed(app, run.submit(Pause()), "a pause")
    wait_event(lambda: "branch 1, from t =" in page.inner_text("body"),
               "the status to name the branch", PAGE_POLL_S)
    page.get_by_text("Live:").scroll_into_view_if_needed()  # the status in the picture
    page.screenshot(path=str(OUTPUT / "branch-scene.png"))
    page.get_by_role("tab", name="Plots").click()
    wait_event(lambda: "(first future)" in page.inner_text("body"),
               "the charts' faded lines", PAGE_POLL_S)
    page.screenshot(path=str(OUTPUT / "branch-plots.png"))
    stages.done("both futures drawn")
    assert app.renderer.scene.abandoned_shown == ("com", "left", "right")
    page.get_by_role("tab", name="Walk").click()
    run.submit(SetParam("distance", PRESETS["classroom"].distance))
    run.submit(SetParam("step_length", PRESETS["classroom"].step_length))
    run.submit(Reset())


# --- the follow camera (issue 23): fast, a 90 deg turn and a push ---
TURN_WALK_M = 1.0  # fast over 1 m turning 90 deg: about 5 s of sim time
TURN_DEG = 90.0
PUSH_NS = 4.0  # forward, at the next single support: fast catches it
FREE_MARGIN_PX = 10  # the robot's projection keeps this far from the free part's edges


def _page_camera(app):
    """The camera of the page (the only client), as the page last reported it."""
    (client,) = app.server.get_clients().values()
    return client.camera


def _robot_on_canvas(app, page) -> tuple[float, float, float]:
    """(x, y) of the pelvis in the page's canvas, by the page's own camera, and the x
    where the side panel starts (its tab list's left edge)."""
    from view.camera import projected_px

    cam = _page_camera(app)
    pelvis = np.asarray(app.runner.state().snapshot.q[:3], float)
    x, y = projected_px(pelvis, cam.position, cam.look_at, cam.fov, cam.image_width,
                        cam.image_height)
    panel_x = page.get_by_role("tab", name="Walk").bounding_box()["x"]
    return x, y, panel_x


def _assert_in_free_view(app, page, when: str) -> None:
    x, y, panel_x = _robot_on_canvas(app, page)
    height = _page_camera(app).image_height
    assert FREE_MARGIN_PX < x < panel_x - FREE_MARGIN_PX, (when, x, panel_x)
    assert FREE_MARGIN_PX < y < height - FREE_MARGIN_PX, (when, y, height)


@pytest.mark.timeout(BROWSER_TEST_TIMEOUT_S)
def test_the_camera_keeps_the_robot_in_the_free_view(app, page):
    """fast, turning 90 deg over 1 m, pushed forward at a single support: at every look
    the robot's projection (the page's camera) lies left of the side panel; the status
    says how the push ended; with the follow off, Reset frames the robot again."""
    OUTPUT.mkdir(exist_ok=True)
    stages = Stages()
    page.get_by_role("tab", name="Walk").click()
    app.runner.submit(LoadPreset("fast"))
    app.runner.submit(SetParam("distance", TURN_WALK_M))
    app.runner.submit(SetParam("turn_deg", TURN_DEG))
    seq = app.runner.submit(Reset())
    wait_processed(app, seq, "fast, turning, reset")
    app.runner.submit(Walk())
    pushed = False
    looks = 0
    while True:
        state = app.runner.state()
        snap = state.snapshot
        if not pushed and snap.t > PUSH_AFTER_S:
            app.runner.submit(Push((PUSH_NS, 0.0, 0.0), True, f"{PUSH_NS} N s forward"))
            pushed = True
        _assert_in_free_view(app, page, f"t = {snap.t:.2f} s")
        looks += 1
        if snap.finished or snap.fell or snap.fault:
            break
        time.sleep(PAGE_POLL_S)
    page.screenshot(path=str(OUTPUT / "camera-after-turn.png"))
    stages.done(f"fast turning walk, {looks} looks at the robot's projection")
    assert snap.outcome == "walked", snap.fall_reason or snap.fault
    assert abs(np.degrees(_heading(snap.q)) - TURN_DEG) < 5.0
    wait_event(lambda: "Last push:" in page.inner_text("body"), "the push's verdict",
               PAGE_POLL_S)
    assert re.search(r"caught (in [0-9.]+ s|at once)", page.inner_text("body"))
    # Follow off: the camera stays where the walk ended; Reset brings the robot back to
    # the start, and the view with it.
    with app.controls.values.lock:
        app.controls.values.camera_follow = False
    page.get_by_role("button", name="Reset").click()
    wait_event(lambda: app.runner.state().snapshot.t == 0.0, "the reset", PAGE_POLL_S)
    wait_event(lambda: _free_view(app, page), "the page's camera framing the robot",
               PAGE_POLL_S)
    page.screenshot(path=str(OUTPUT / "camera-after-reset.png"))
    stages.done("Reset framed the robot")
    with app.controls.values.lock:
        app.controls.values.camera_follow = True
    app.runner.submit(LoadPreset("classroom"))
    app.runner.submit(Reset())


PUSH_AFTER_S = 0.8  # sim time: the push is armed once the walk is under way


def _free_view(app, page) -> bool:
    try:
        _assert_in_free_view(app, page, "")
    except AssertionError:
        return False
    return True


def _heading(q) -> float:
    from view.camera import heading_rad

    return heading_rad(np.asarray(q, float))
