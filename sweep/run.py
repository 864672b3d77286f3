"""Running a stability map's walks: each point as `python -m walking` runs it, in local
worker processes or on a dask.distributed cluster, with a progress line.

A point's figures equal the direct run's to rounding, not bitwise: two direct runs of
the same walk differ in their last digits too (measured: up to 5e-13 relative on the
swing-foot errors of a short classroom walk, over four runs).
"""

from __future__ import annotations

import math
import multiprocessing
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from typing import IO, Any

from sweep.grid import Point
from sweep.table import OUTCOMES, PointResult, error_result, result_from_metrics
from walking.errors import WalkingError

DASK_CONNECT_TIMEOUT_S = 10.0


def run_point(point: Point) -> PointResult:
    """Run one point as `python -m walking` runs a walk: the feasibility check (unless
    switched off), a Walker of the point's parameters, its run, compute_metrics. Never
    raises: an exception becomes an `error` row naming it."""
    start = time.perf_counter()
    try:
        # Imported here (the module itself does not load the simulator), and before the
        # clock starts: a worker's first import is not its point's cost.
        from walking import report
        from walking.feasibility import check_feasibility
        from walking.walker import Walker

        start = time.perf_counter()
        feasibility = check_feasibility(point.params) if point.feasibility else None
        walker = Walker(point.params)
        walk_start = time.perf_counter()
        walker.run(point.max_time_s)
        metrics = report.compute_metrics(walker.record(), time.perf_counter() - walk_start,
                                         feasibility)
        return result_from_metrics(point.values, metrics, time.perf_counter() - start)
    except Exception as err:  # noqa: BLE001 -- recorded in the row, the sweep goes on
        return error_result(point.values, f"{type(err).__name__}: {err}",
                            time.perf_counter() - start)


ResultCallback = Callable[[PointResult], None]


def run_local(points: Sequence[Point], workers: int,
              on_result: ResultCallback | None = None) -> list[PointResult]:
    """Run the points in `workers` spawned processes; results in grid order."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    results: dict[int, PointResult] = {}
    context = multiprocessing.get_context("spawn")  # a clean interpreter per worker
    pool = ProcessPoolExecutor(max_workers=max(1, min(workers, len(points))),
                               mp_context=context)
    try:
        futures = {pool.submit(run_point, p): p for p in points}
        for future in as_completed(futures):
            point = futures[future]
            try:
                result = future.result()
            except Exception as err:  # noqa: BLE001 -- e.g. a worker process that died
                result = error_result(point.values, f"{type(err).__name__}: {err}", 0.0)
            results[point.index] = result
            if on_result is not None:
                on_result(result)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()
    return [results[p.index] for p in points]


class DaskUnavailable(WalkingError):
    """--dask-scheduler without dask.distributed installed, or no scheduler there."""


def connect_dask(address: str) -> Any:
    """A distributed.Client of the scheduler at `address`. Raises DaskUnavailable."""
    try:
        from distributed import Client
    except ImportError:
        raise DaskUnavailable("--dask-scheduler needs dask.distributed, which is not "
                              "installed (pip install -e '.[dask]')") from None
    try:
        return Client(address, timeout=DASK_CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as err:
        raise DaskUnavailable(f"--dask-scheduler {address}: no scheduler reached "
                              f"({type(err).__name__}: {err})") from None


def run_dask(points: Sequence[Point], client: Any,
             on_result: ResultCallback | None = None) -> list[PointResult]:
    """Run the points on a dask.distributed cluster (`client.map`, as they complete);
    the workers must be able to import this package. Results in grid order."""
    from distributed import as_completed

    # pure=False: every point is a walk to run, never a result to share
    futures = client.map(run_point, list(points), pure=False)
    index = {future.key: p for future, p in zip(futures, points, strict=True)}
    results: dict[int, PointResult] = {}
    try:
        for future in as_completed(futures, loop=client.loop):  # not a default client's
            point = index[future.key]
            try:
                result = future.result()
            except Exception as err:  # noqa: BLE001 -- e.g. a worker that died (KilledWorker)
                result = error_result(point.values, f"{type(err).__name__}: {err}", 0.0)
            results[point.index] = result
            if on_result is not None:
                on_result(result)
    except BaseException:
        client.cancel(futures)
        raise
    return [results[p.index] for p in points]


class Progress:
    """A text progress bar on a stream (stderr): points done, by outcome, time left.

    On a terminal the line is redrawn in place; otherwise a line is written at most
    every `line_period_s` and at the end.
    """

    BAR_CHARS = 30

    def __init__(self, total: int, stream: IO[str] | None = None,
                 line_period_s: float = 5.0) -> None:
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.done = 0
        self.outcomes: Counter[str] = Counter()
        self._start = time.perf_counter()
        self._last_line = -math.inf
        self._period = line_period_s
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def line(self) -> str:
        elapsed = time.perf_counter() - self._start
        filled = round(self.BAR_CHARS * self.done / self.total) if self.total else 0
        bar = "#" * filled + "." * (self.BAR_CHARS - filled)
        counts = ", ".join(f"{k} {self.outcomes[k]}" for k in OUTCOMES if self.outcomes[k])
        left = (f", about {_clock(elapsed / self.done * (self.total - self.done))} left"
                if 0 < self.done < self.total else "")
        return (f"sweep [{bar}] {self.done}/{self.total} points"
                f"{f' ({counts})' if counts else ''}, {_clock(elapsed)}{left}")

    def __call__(self, result: PointResult) -> None:
        self.done += 1
        self.outcomes[result.outcome] += 1
        now = time.perf_counter()
        if self._tty:
            self.stream.write("\r" + self.line() + ("\n" if self.done == self.total else ""))
        elif self.done == self.total or now - self._last_line >= self._period:
            self.stream.write(self.line() + "\n")
            self._last_line = now
        self.stream.flush()


def _clock(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    return f"{m}:{s:02d}"
