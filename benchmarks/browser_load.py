"""What one software-rendered browser costs the app: the sim's real-time factor at 1x
with one page open, and how long a tab switch takes, on this machine as it is now.

    python benchmarks/browser_load.py [--light] [--seconds 30] [--switches 4]

Starts the app (classroom, a long walk) in this process, opens the page in Debian's
chromium (headless, software WebGL, the flags of view.browser) through Playwright,
presses Walk, then:
- samples the sim's measured real-time factor (its own window, app.pacing) every
  second for --seconds of wall time, and the scene frames the renderer sent;
- switches tabs --switches times (Walk -> Plots -> Walk ...): the time from the click
  until the Plots tab shows its charts drawn, or the Walk tab its Walk button.
Prints medians, the load average before and after, and the machine. `--light` turns on
the "light display" first (where the app has one). Also prints the page's animation
frames per second (standing, then walking) and the CPU chromium's processes took while
walking (their /proc counters). Run it from the repository root of the version to
measure (it imports `app` from there).
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import socket
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, os.getcwd())  # the version of the app in the current directory

from app.protocol import SetParam, Walk  # noqa: E402
from app.server import TeachingApp  # noqa: E402
from view.browser import CHROMIUM_FLAGS, VIEWPORT  # noqa: E402

WALK_DISTANCE_M = 5.0  # longer than the measurement at classroom's 0.04 m/s
SAMPLE_PERIOD_S = 1.0
CHARTS_DRAWN = 4  # the Plots tab counts as shown once this many charts have pixels
POLL_S = 0.05
PAGE_TIMEOUT_MS = 600_000  # a runaway guard on a loaded machine
CHARTS_JS = """() => Array.from(document.querySelectorAll('.uplot canvas'))
    .filter(c => c.offsetParent !== null && c.width > 0)
    .filter(c => { const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
                   for (let i = 3; i < d.length; i += 4) if (d[i]) return true;
                   return false; }).length"""


# Counts the page's animation frames (one requestAnimationFrame loop of its own).
FRAME_COUNTER_JS = """(() => { window.__frames = 0;
    const count = () => { window.__frames++; requestAnimationFrame(count); };
    requestAnimationFrame(count); })();"""
FRAME_RATE_WINDOW_S = 8.0


def page_frames_per_s(page) -> float:
    first, start = page.evaluate("window.__frames"), time.perf_counter()
    time.sleep(FRAME_RATE_WINDOW_S)
    return (page.evaluate("window.__frames") - first) / (time.perf_counter() - start)


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def chromium_cpu_s() -> float:
    """CPU time [s] (user + system) of every chromium process on this machine now."""
    total, tick_s = 0, 1.0 / os.sysconf("SC_CLK_TCK")
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            if "chromium" not in (proc / "comm").read_text():
                continue
            fields = (proc / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:  # the process ended meanwhile
            continue
        total += int(fields[11]) + int(fields[12])  # utime, stime
    return total * tick_s


def stage(text: str, since: float) -> None:
    print(f"  {text} ({time.perf_counter() - since:.1f} s)", flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--light", action="store_true", help="the light display on")
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--switches", type=int, default=4)
    parser.add_argument("--port", type=int, default=0, help="default: a free one")
    args = parser.parse_args(argv)
    chromium = shutil.which("chromium")
    if chromium is None:
        print("chromium is not installed", file=sys.stderr)
        return 1
    from playwright.sync_api import sync_playwright

    print(f"{platform.node()} {platform.processor() or platform.machine()}, app from "
          f"{Path.cwd()}, light display {'on' if args.light else 'off'}")
    print(f"before: {load()}", flush=True)
    began = time.perf_counter()
    app = TeachingApp(port=args.port or free_port())
    app.start()
    stage("app started", began)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_FLAGS)
            page = browser.new_page(viewport=VIEWPORT)
            page.add_init_script(FRAME_COUNTER_JS)
            page.set_default_timeout(PAGE_TIMEOUT_MS)
            page.goto(app.url)
            page.get_by_role("button", name="Walk", exact=True).wait_for()
            stage("page shown", began)
            if args.light:  # as the checkbox's callback would
                with app.controls.values.lock:
                    app.controls.values.light_display = True
            standing_fps = page_frames_per_s(page)
            app.runner.submit(SetParam("distance", WALK_DISTANCE_M))
            app.runner.submit(Walk())
            factors, frames0, cpu0 = [], app.frames_drawn, chromium_cpu_s()
            start = time.perf_counter()
            while time.perf_counter() - start < args.seconds:
                time.sleep(SAMPLE_PERIOD_S)
                state = app.runner.state()
                if state.running and state.real_time_factor > 0:
                    factors.append(state.real_time_factor)
            sampled_s = time.perf_counter() - start
            walking_fps = page_frames_per_s(page)
            frames_per_s = (app.frames_drawn - frames0) / sampled_s
            chromium_cores = (chromium_cpu_s() - cpu0) / sampled_s
            stage("real-time factor sampled", began)
            print(f"sim real-time factor at 1x: median {statistics.median(factors):.3f} "
                  f"({len(factors)} samples; {load()})", flush=True)
            switches: dict[str, list[float]] = {"Plots": [], "Walk": []}
            for _ in range(args.switches):
                for tab in ("Plots", "Walk"):
                    t0 = time.perf_counter()
                    page.get_by_role("tab", name=tab).click()
                    if tab == "Plots":
                        while page.evaluate(CHARTS_JS) < CHARTS_DRAWN:
                            time.sleep(POLL_S)
                    else:
                        page.get_by_role("button", name="Walk", exact=True).wait_for(
                            state="visible")
                    switches[tab].append(time.perf_counter() - t0)
                    stage(f"switched to {tab} in {switches[tab][-1]:.1f} s", began)
            browser.close()
    finally:
        app.stop()
    print(f"sim real-time factor at 1x: median {statistics.median(factors):.3f}, "
          f"min {min(factors):.2f}, max {max(factors):.2f} ({len(factors)} samples, "
          f"{args.seconds:g} s)")
    print(f"scene frames sent: {frames_per_s:.1f} per s")
    print(f"chromium while walking: {chromium_cores:.2f} cores (CPU s per s)")
    print(f"page frames per s: standing {standing_fps:.1f}, walking {walking_fps:.1f}")
    for tab, times in switches.items():
        print(f"switch to {tab}: median {statistics.median(times):.2f} s, worst "
              f"{max(times):.2f} s ({len(times)} switches)")
    print(f"after: {load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
