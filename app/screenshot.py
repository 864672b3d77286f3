"""`python -m app.screenshot OUT.png`: the README pictures, reproducibly.

Starts the app in this process, walks until the middle of a chosen swing, pauses, and
photographs the page with Debian's chromium (headless, software WebGL) through
Playwright (a test dependency), once per tab asked for. Examples:
``python -m app.screenshot assets/app-screenshot.png`` (the Walk tab) and
``python -m app.screenshot "assets/tab-{tab}.png" --tabs Walk,Gait,Plots`` (one file per
tab).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time

from app.protocol import Pause, Push, SetParam, Walk
from app.server import TeachingApp
from view.browser import CHROMIUM_FLAGS, PAGE_TIMEOUT_MS, VIEWPORT
from walking.push_spec import PushSpec

PAGE_SETTLE_S = 2.0  # after the page shows its panel, before the walk starts
DRAW_SETTLE_S = 2.5  # after the pause, so the browser shows the paused frame
POLL_S = 0.002
DEFAULT_PORT = 8766
# A runaway guard for the sim process's start (a busy machine needs more than the app's own).
START_TIMEOUT_S = 600.0
PICTURE_TIMEOUT_MS = 600_000  # and for the page's steps (software WebGL on a busy machine)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.screenshot", description=__doc__)
    parser.add_argument("out", help="PNG file to write")
    parser.add_argument("--phase", default="ssp_right", help="phase to stop in")
    parser.add_argument("--after-steps", type=int, default=2,
                        help="footsteps completed before that phase")
    parser.add_argument("--fraction", type=float, default=0.5,
                        help="how far into the single support to stop (0 to 1)")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT)
    parser.add_argument("--tabs", default="Walk",
                        help="comma-separated tabs to photograph, one file each (OUT then "
                             "holds {tab}, the tab's name in lower case)")
    parser.add_argument("--preset", default="classroom", help="parameter set to walk")
    parser.add_argument("--step-adjustment", default=None, choices=("off", "dcm"),
                        help="set before the walk (default: the preset's)")
    parser.add_argument("--push", type=PushSpec.parse, default=None,
                        metavar="AT_S:IMPULSE_NS:DIRECTION_DEG",
                        help="push the robot at that sim time (as python -m walking)")
    parser.add_argument("--pause-at", type=float, default=None,
                        help="pause at this sim time [s] instead of in --phase")
    args = parser.parse_args(argv)
    chromium = shutil.which("chromium")
    if chromium is None:
        print("error: chromium is not installed", file=sys.stderr)
        return 1
    from playwright.sync_api import sync_playwright

    tabs = [t.strip() for t in args.tabs.split(",") if t.strip()]
    if len(tabs) > 1 and "{tab}" not in args.out:
        print("error: with several --tabs, OUT must contain {tab}", file=sys.stderr)
        return 2
    app = TeachingApp(port=args.port, preset=args.preset)
    app.start(START_TIMEOUT_S)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_FLAGS)
            page = browser.new_page(viewport=VIEWPORT)
            page.set_default_timeout(max(PAGE_TIMEOUT_MS, PICTURE_TIMEOUT_MS))
            page.goto(app.url)
            page.wait_for_selector("canvas")
            page.get_by_role("button", name="Walk", exact=True).wait_for()
            time.sleep(PAGE_SETTLE_S)
            if args.step_adjustment is not None:
                app.runner.submit(SetParam("step_adjustment", args.step_adjustment))
            app.runner.submit(Walk())
            t_ssp_s = app.runner.state().params.t_ssp
            phase_start_s = None
            push = args.push
            while True:
                snap = app.runner.state().snapshot
                if push is not None and snap.t >= push.at_s:
                    app.runner.submit(Push(tuple(push.impulse_world_ns.tolist())))
                    push = None
                if args.pause_at is not None:
                    if snap.t >= args.pause_at:
                        break
                    time.sleep(POLL_S)
                    continue
                if snap.fell or snap.finished:
                    print(f"error: the walk ended before {args.phase}", file=sys.stderr)
                    return 1
                if snap.phase == args.phase and snap.next_footstep_index >= args.after_steps:
                    phase_start_s = phase_start_s if phase_start_s is not None else snap.t
                    if snap.t - phase_start_s >= args.fraction * t_ssp_s:
                        break
                time.sleep(POLL_S)
            app.runner.submit(Pause())
            time.sleep(DRAW_SETTLE_S)
            for close in page.locator(".mantine-Notification-closeButton").all():
                close.dispatch_event("click")  # the "software WebGL" notice
            time.sleep(DRAW_SETTLE_S)
            for tab in tabs:
                if tab != "Walk":  # the page opens on the Walk tab
                    page.get_by_role("tab", name=tab).click()
                    time.sleep(DRAW_SETTLE_S)
                out = args.out.replace("{tab}", tab.lower())
                page.screenshot(path=out)
                print(f"wrote {out}")
            browser.close()
    finally:
        app.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
