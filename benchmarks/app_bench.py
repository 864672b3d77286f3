"""Benchmarks of the teaching app, run by hand (not a test):

    /work/venv/bin/python benchmarks/app_bench.py [--quick]

The app runs as `python -m app` in a child process (as a user starts it); the clients
are raw websocket clients in this process (`app.wire_client`), so their decoding does not
share the app's GIL. Prints the figures and writes benchmarks/app_results.json.

Definitions:
- startup: from spawning `python -m app` to the first HTTP 200 on its page, and to the
  "ready" line (walker built, first scene drawn); warm machine (the first run is a
  discarded warm-up of the OS caches).
- RSS: VmRSS of the app process and its children (the sim process, multiprocessing's
  resource tracker), from /proc.
- scene frame rate: server frames per second, as received by one client, that carry
  robot link poses (SetPositionMessage / SetOrientationMessage).
- slider-to-screen latency: at the initial state (paused, t = 0), wall time from sending
  the GuiUpdateMessage that changes step_length to the arrival of the first server frame
  that re-creates the footprints (/footsteps/fill) from the new plan. Browser rendering
  time is not included.
- sim pace: sim seconds per wall second, from the "Sim time" of the status text the
  app streams (every 0.1 s), over a window.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import re
import socket
import subprocess
import sys
import threading
import time
import urllib.request

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from app.param_widgets import control_label  # noqa: E402
from app.protocol import Speed  # noqa: E402
from app.wire_client import RawClient  # noqa: E402
from walking.params import param_field  # noqa: E402

RESULTS = REPO / "benchmarks" / "app_results.json"
STARTUP_RUNS = 5
STARTUP_TIMEOUT_S = 120.0
HTTP_POLL_S = 0.01
WALK_DISTANCE_M = 3.0  # classroom: about 78 s of walking, longer than any window here
RSS_WALK_S = 60.0
FRAME_RATE_WINDOW_S = 10.0
LATENCY_SAMPLES = 30
LATENCY_TIMEOUT_S = 5.0
STEP_LENGTHS_M = (0.04, 0.05)  # alternated for the latency samples
PACE_WINDOW_S = 15.0
FAST_WINDOW_S = 10.0
MANY_CLIENTS = 30
SETTLE_S = 1.0
POSE_MESSAGES = ("SetPositionMessage", "SetOrientationMessage")
SIM_TIME = re.compile(r"\*\*Sim time:\*\* ([0-9.]+) s")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _own_rss_mb(pid: int) -> float:
    for line in pathlib.Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def _children(pid: int) -> list[int]:
    out = []
    for task in pathlib.Path(f"/proc/{pid}/task").iterdir():
        children = (task / "children").read_text().split()
        out.extend(int(c) for c in children)
    return out


def rss_mb(pid: int) -> float:
    """RSS of the app [MB]: its process and every child (the sim process and
    multiprocessing's resource tracker), counted once each."""
    pids, seen = [pid], set()
    total = 0.0
    while pids:
        p = pids.pop()
        if p in seen:
            continue
        seen.add(p)
        try:
            total += _own_rss_mb(p)
            pids.extend(_children(p))
        except (FileNotFoundError, ProcessLookupError):
            continue
    return total


def machine() -> dict:
    cpu = "unknown"
    for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version()}


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def summary(values: list[float]) -> dict:
    a = np.asarray(values, float)
    return {"n": len(a), "median": float(np.median(a)), "p95": float(np.percentile(a, 95)),
            "p99": float(np.percentile(a, 99)), "min": float(a.min()), "max": float(a.max())}


class AppProcess:
    """`python -m app` on a free port, until stopped."""

    def __init__(self) -> None:
        self.port = free_port()
        self.spawned_s = time.perf_counter()
        self.process = subprocess.Popen(
            [sys.executable, "-m", "app", "--port", str(self.port)], cwd=REPO,
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        self.first_200_s = self._wait_http()
        self.ready_s = self._wait_ready()

    def _wait_http(self) -> float:
        end = time.perf_counter() + STARTUP_TIMEOUT_S
        while time.perf_counter() < end:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/",
                                            timeout=1.0) as response:
                    if response.status == 200:
                        return time.perf_counter() - self.spawned_s
            except OSError:
                pass
            if self.process.poll() is not None:
                raise RuntimeError("the app exited")
            time.sleep(HTTP_POLL_S)
        raise TimeoutError("no HTTP 200")

    def _wait_ready(self) -> float:
        for line in self.process.stdout:
            if "ready" in line:
                return time.perf_counter() - self.spawned_s
        raise RuntimeError("the app exited before it was ready")

    def stop(self) -> None:
        self.process.terminate()
        self.process.wait(30)


class Reader(threading.Thread):
    """A client that keeps reading and notes pose frames and the streamed sim time."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.client = RawClient(port)
        self.stop_event = threading.Event()
        self.pose_frames: list[float] = []
        self.sim_times: list[tuple[float, float]] = []  # (arrival wall s, sim s)
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            while not self.stop_event.is_set():
                for frame in self.client.frames(0.2):
                    if any(m["type"] in POSE_MESSAGES for m in frame.messages):
                        self.pose_frames.append(frame.arrival_s)
                    for m in frame.messages:
                        t = sim_time_in(m)
                        if t is not None:
                            self.sim_times.append((frame.arrival_s, t))
        except BaseException as err:  # noqa: BLE001 -- reported in the output
            self.error = err

    def finish(self) -> None:
        self.stop_event.set()
        self.join(10.0)
        self.client.close()


def sim_time_in(message: dict) -> float | None:
    if message.get("type") != "GuiUpdateMessage":
        return None
    for value in message.get("updates", {}).values():
        if isinstance(value, str) and (match := SIM_TIME.search(value)):
            return float(match.group(1))
    return None


def pace(samples: list[tuple[float, float]], start_s: float, end_s: float) -> float:
    window = [(w, s) for w, s in samples if start_s <= w <= end_s]
    if len(window) < 2:
        return float("nan")
    (w0, s0), (w1, s1) = window[0], window[-1]
    return (s1 - s0) / (w1 - w0)


def label(name: str) -> str:
    return control_label(param_field(name))


def prepare_walk(client: RawClient, speed: Speed) -> None:
    client.set_value(label("distance"), WALK_DISTANCE_M)
    client.set_value("speed", speed.value)
    time.sleep(0.3)
    client.click("Walk")


def bench_startup(runs: int) -> dict:
    first_200, ready, rss = [], [], []
    for i in range(runs + 1):
        proc = AppProcess()
        rss.append(rss_mb(proc.process.pid))
        proc.stop()
        if i == 0:
            continue  # warm-up
        first_200.append(proc.first_200_s)
        ready.append(proc.ready_s)
    return {"first_http_200_s": summary(first_200), "ready_line_s": summary(ready),
            "rss_after_startup_mb": summary(rss[1:])}


def bench_latency(port: int) -> dict:
    client = RawClient(port)
    client.set_value("speed", Speed.REAL_TIME.value)
    client.click("Reset")
    client.frames(SETTLE_S)
    latencies, timeouts = [], 0
    for i in range(LATENCY_SAMPLES):
        value = STEP_LENGTHS_M[i % 2]
        client.frames(0.05)  # inbox empty
        sent = time.perf_counter()
        client.set_value(label("step_length"), value)
        end = sent + LATENCY_TIMEOUT_S
        got = None
        while got is None and time.perf_counter() < end:
            for frame in client.frames(0.02):
                if any(m.get("name") == "/footsteps/fill" and "Batched" in m["type"]
                       for m in frame.messages):
                    got = frame.arrival_s
                    break
        if got is None:
            timeouts += 1
        else:
            latencies.append((got - sent) * 1e3)
        client.frames(0.15)
    client.close()
    return {"slider_to_footprints_ms": summary(latencies), "timeouts": timeouts}


def bench_walk_one_client(port: int, pid: int, walk_s: float) -> dict:
    reader = Reader(port)
    reader.start()
    prepare_walk(reader.client, Speed.REAL_TIME)
    time.sleep(SETTLE_S)
    start = time.perf_counter()
    time.sleep(walk_s)
    end = time.perf_counter()
    reader.finish()
    frames = [t for t in reader.pose_frames if start <= t <= end]
    gaps_ms = np.diff(frames) * 1e3
    window = min(FRAME_RATE_WINDOW_S, walk_s)
    return {
        "walk_s": walk_s,
        "rss_after_walk_mb": rss_mb(pid),
        "pose_frames_per_s": len(frames) / (end - start),
        "pose_frame_gap_ms": summary(list(gaps_ms)) if len(gaps_ms) else None,
        "pose_frames_per_s_first_window": len([t for t in frames if t <= start + window])
        / window,
        "sim_per_wall_1x": pace(reader.sim_times, start, end),
        "client_error": repr(reader.error) if reader.error else None,
    }


def bench_fast(port: int) -> dict:
    """As fast as possible: with one client reading, then with none."""
    reader = Reader(port)
    reader.start()
    reader.client.click("Reset")
    time.sleep(0.5)
    prepare_walk(reader.client, Speed.AS_FAST_AS_POSSIBLE)
    time.sleep(SETTLE_S)
    start = time.perf_counter()
    time.sleep(FAST_WINDOW_S)
    one = pace(reader.sim_times, start, time.perf_counter())
    last_wall, last_sim = reader.sim_times[-1]
    reader.finish()
    time.sleep(FAST_WINDOW_S)  # nobody connected
    probe = Reader(port)
    probe.start()
    time.sleep(0.5)
    probe.finish()
    wall, sim = probe.sim_times[0]
    none = (sim - last_sim) / (wall - last_wall)
    return {"rtf_fast_one_client": one, "rtf_fast_no_client": none,
            "drop_with_one_client": 1.0 - one / none,
            "note": "0-client window includes one disconnect and one reconnect"}


def bench_many(port: int) -> dict:
    controller = RawClient(port)
    controller.click("Reset")
    time.sleep(0.5)
    readers = [Reader(port) for _ in range(MANY_CLIENTS)]
    for r in readers:
        r.start()
    prepare_walk(controller, Speed.REAL_TIME)
    time.sleep(SETTLE_S)
    start = time.perf_counter()
    time.sleep(PACE_WINDOW_S)
    end = time.perf_counter()
    for r in readers:
        r.finish()
    controller.close()
    fps = [len([t for t in r.pose_frames if start <= t <= end]) / (end - start)
           for r in readers]
    return {"clients": MANY_CLIENTS, "sim_per_wall_1x": pace(readers[0].sim_times, start, end),
            "pose_frames_per_s_per_client": summary(fps),
            "client_errors": sum(r.error is not None for r in readers)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="short windows (a smoke run)")
    args = parser.parse_args()
    startup_runs = 2 if args.quick else STARTUP_RUNS
    walk_s = 10.0 if args.quick else RSS_WALK_S
    results: dict = {"machine": machine(), "load_before": load(),
                     "date": time.strftime("%Y-%m-%d %H:%M:%S")}
    print(f"machine: {results['machine']}; load average before: {results['load_before']}")
    results["startup"] = bench_startup(startup_runs)
    print(f"startup ({startup_runs} warm runs): first HTTP 200 median "
          f"{results['startup']['first_http_200_s']['median']:.2f} s, ready line median "
          f"{results['startup']['ready_line_s']['median']:.2f} s, RSS after startup median "
          f"{results['startup']['rss_after_startup_mb']['median']:.0f} MB", flush=True)
    proc = AppProcess()
    try:
        results["rss_idle_ready_mb"] = rss_mb(proc.process.pid)
        results["latency"] = bench_latency(proc.port)
        lat = results["latency"]["slider_to_footprints_ms"]
        print(f"slider -> footprints on the wire: median {lat['median']:.1f} ms, p95 "
              f"{lat['p95']:.1f}, p99 {lat['p99']:.1f} (n = {lat['n']}, timeouts "
              f"{results['latency']['timeouts']}); load {load()}", flush=True)
        results["walk_one_client"] = bench_walk_one_client(proc.port, proc.process.pid, walk_s)
        w = results["walk_one_client"]
        print(f"{walk_s:.0f} s walk at 1x, one client: sim/wall {w['sim_per_wall_1x']:.3f}, "
              f"pose frames {w['pose_frames_per_s']:.1f}/s (gap median "
              f"{w['pose_frame_gap_ms']['median']:.1f} ms, p95 {w['pose_frame_gap_ms']['p95']:.1f},"
              f" p99 {w['pose_frame_gap_ms']['p99']:.1f}), RSS {w['rss_after_walk_mb']:.0f} MB "
              f"(ready: {results['rss_idle_ready_mb']:.0f} MB); load {load()}", flush=True)
        results["fast"] = bench_fast(proc.port)
        f = results["fast"]
        print(f"as fast as possible: RTF {f['rtf_fast_no_client']:.3f} with no client, "
              f"{f['rtf_fast_one_client']:.3f} with one (drop "
              f"{100 * f['drop_with_one_client']:.1f} %; target <= 10 %); load {load()}",
              flush=True)
        results["many"] = bench_many(proc.port)
        m = results["many"]
        print(f"{MANY_CLIENTS} clients at 1x: sim/wall {m['sim_per_wall_1x']:.3f}, pose frames "
              f"per client median {m['pose_frames_per_s_per_client']['median']:.1f}/s (min "
              f"{m['pose_frames_per_s_per_client']['min']:.1f}), client errors "
              f"{m['client_errors']}; load {load()}", flush=True)
    finally:
        proc.stop()
    results["load_after"] = load()
    RESULTS.write_text(json.dumps(results, indent=2))
    print(f"written {RESULTS.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
