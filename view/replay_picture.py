"""`python -m view.replay_picture PAGE.html OUT.png --at T`: a picture of a replay page
paused at T seconds of its walk (the README's assets/replay.png), taken by Debian's
chromium (headless, software WebGL) through Playwright (a test dependency)."""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

from view.browser import CHROMIUM_FLAGS, PAGE_TIMEOUT_MS, VIEWPORT

SCREENSHOT_SETTLE_S = 3.0  # after the page shows its timeline, and after the time is set


def screenshot(page: Path, out_png: Path, at_s: float) -> None:
    """A picture of replay page `page` paused at `at_s` of its walk."""
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium")
    if chromium is None:
        raise RuntimeError("chromium is not installed")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_FLAGS)
        tab = browser.new_page(viewport=VIEWPORT)
        tab.set_default_timeout(PAGE_TIMEOUT_MS)
        tab.goto(page.resolve().as_uri())
        time_box = tab.locator("input").first  # the playback bar's time, in seconds
        time_box.wait_for()
        time.sleep(SCREENSHOT_SETTLE_S)
        for close in tab.locator(".mantine-Notification-closeButton").all():
            close.dispatch_event("click")  # the "software WebGL" notice
        time_box.fill(f"{at_s:g}")  # the player jumps there and pauses
        time.sleep(SCREENSHOT_SETTLE_S)
        tab.screenshot(path=str(out_png))
        browser.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m view.replay_picture",
        description="photograph a replay page (the README's assets/replay.png)")
    parser.add_argument("page", type=Path, help="a replay.html")
    parser.add_argument("out", type=Path, help="PNG file to write")
    parser.add_argument("--at", type=float, default=0.0, help="time of the walk [s]")
    args = parser.parse_args(argv)
    screenshot(args.page, args.out, args.at)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
