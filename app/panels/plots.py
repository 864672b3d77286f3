"""Live plots: rolling windows of the walk's last seconds, as uPlot charts, and a
precomputed stability map (app.panels.stability_map) in a folder above them.

Each chart is a list of series read from the snapshot (desired and actual from the same
published state), kept for PLOT_WINDOW_S of sim time and sent to the browsers at most
PLOT_RATE_HZ times a second.
"""

from __future__ import annotations

import collections
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import viser

from app.panels.stability_map import StabilityMapPanel
from app.protocol import RunnerState, Timeline
from walking.snapshot import Snapshot

PLOT_WINDOW_S = 5.0  # sim seconds shown
# Chart updates per wall second (under the 30 Hz bound). Every update sends each chart's
# whole window to every browser: at 10 Hz and 400 samples the sim's as-fast real-time
# factor dropped 11.5% with one browser and 30 browsers got 16.5 scene frames per second
# instead of 28 (benchmarks/app_bench.py).
PLOT_RATE_HZ = 5.0
# Samples sent per chart: the window at the renderer's 30 frames per second.
PLOT_MAX_SAMPLES = 150
# Samples kept per chart: the rewind window (app.rewind.REWIND_WINDOW_S, 50 s) at 30 per
# second, so a moment rewound to shows its chart window, and a branch's abandoned future
# its faded line.
PLOT_HISTORY_S = 55.0
PLOT_HISTORY_SAMPLES = 1800
ABANDONED_ALPHA = "66"  # the abandoned future's lines: the live colour at 40% opacity
CHART_HEIGHT_PX = 150
DESIRED_DASH = (6, 4)  # desired (planned) series are dashed
# colours (CSS)
BLUE, RED, BLACK, PURPLE, TEAL, ORANGE, GREEN, GREY = (
    "#2a6ee6", "#e13c2d", "#191919", "#823cc8", "#00aaa0", "#eb5a00", "#1ea046", "#999999")
PINK, PINK_DARK = "#ff3caa", "#961464"  # the capture point's (view.capture)


@dataclass(frozen=True)
class Line:
    """One series: its label, colour, whether it is a plan (dashed) and its value."""

    label: str
    color: str
    value: Callable[[Snapshot], float]
    dashed: bool = False


def _foot(side: str, axis: int, desired: bool) -> Callable[[Snapshot], float]:
    """A foot centre's coordinate, desired or DART's."""
    return lambda s: float((s.foot_des if desired else s.feet)[side][axis])


def _support_bound(axis: int, upper: bool) -> Callable[[Snapshot], float]:
    """The support polygon's extent along an axis (the feet in contact)."""
    def value(s: Snapshot) -> float:
        corners = [s.foot_corners[f][:, axis] for f in s.feet_in_contact]
        if not corners:
            return float("nan")
        c = np.concatenate(corners)
        return float(c.max() if upper else c.min())
    return value


def _cop(axis: int) -> Callable[[Snapshot], float]:
    return lambda s: float(s.cop[axis]) if s.cop is not None else float("nan")


def _planned_force(side: str) -> Callable[[Snapshot], float]:
    return lambda s: s.qp.planned_force_z_n.get(side, 0.0)


CHARTS: tuple[tuple[str, tuple[Line, ...]], ...] = (
    ("CoM lateral y [m]: desired (dashed) vs actual", (
        Line("y desired", PURPLE, lambda s: float(s.com_des[1]), True),
        Line("y actual", BLACK, lambda s: float(s.com[1])))),
    # x and z apart: on one axis, x's metres of travel flatten z's millimetres.
    ("CoM forward x [m]: desired (dashed) vs actual", (
        Line("x desired", PURPLE, lambda s: float(s.com_des[0]), True),
        Line("x actual", BLACK, lambda s: float(s.com[0])))),
    ("CoM height z [m]: desired (dashed) vs actual", (
        Line("z desired", ORANGE, lambda s: float(s.com_des[2]), True),
        Line("z actual", GREY, lambda s: float(s.com[2])))),
    ("Feet height z [m]: the swings, desired (dashed) vs actual", (
        Line("left desired", BLUE, _foot("left", 2, True), True),
        Line("left actual", BLUE, _foot("left", 2, False)),
        Line("right desired", RED, _foot("right", 2, True), True),
        Line("right actual", RED, _foot("right", 2, False)))),
    ("Feet forward x [m]: desired (dashed) vs actual", (
        Line("left desired", BLUE, _foot("left", 0, True), True),
        Line("left actual", BLUE, _foot("left", 0, False)),
        Line("right desired", RED, _foot("right", 0, True), True),
        Line("right actual", RED, _foot("right", 0, False)))),
    ("Vertical force per foot [N]: QP planned (dashed) vs DART measured", (
        Line("left planned", BLUE, _planned_force("left"), True),
        Line("left measured", BLUE, lambda s: s.force_z_n["left"]),
        Line("right planned", RED, _planned_force("right"), True),
        Line("right measured", RED, lambda s: s.force_z_n["right"]))),
    ("ZMP and centre of pressure y [m] against the support polygon", (
        Line("support min", GREEN, _support_bound(1, False)),
        Line("support max", GREEN, _support_bound(1, True)),
        Line("plan's ZMP", ORANGE, lambda s: float(s.zmp_plan[1]), True),
        Line("measured CoP", TEAL, _cop(1)))),
    ("ZMP and centre of pressure x [m] against the support polygon", (
        Line("support min", GREEN, _support_bound(0, False)),
        Line("support max", GREEN, _support_bound(0, True)),
        Line("plan's ZMP", ORANGE, lambda s: float(s.zmp_plan[0]), True),
        Line("measured CoP", TEAL, _cop(0)))),
    ("Capture point (DCM) y [m]: planned (dashed) vs measured, against the support", (
        Line("support min", GREEN, _support_bound(1, False)),
        Line("support max", GREEN, _support_bound(1, True)),
        Line("DCM planned", PINK_DARK, lambda s: float(s.dcm_des[1]), True),
        Line("DCM measured", PINK, lambda s: float(s.dcm[1])))),
    ("Capture point (DCM) x [m]: planned (dashed) vs measured, against the support", (
        Line("support min", GREEN, _support_bound(0, False)),
        Line("support max", GREEN, _support_bound(0, True)),
        Line("DCM planned", PINK_DARK, lambda s: float(s.dcm_des[0]), True),
        Line("DCM measured", PINK, lambda s: float(s.dcm[0])))),
    ("QP solve time [us] and iterations (x 10)", (
        Line("solve time", BLACK, lambda s: s.qp.solve_time_us),
        Line("iterations x 10", ORANGE, lambda s: 10.0 * s.qp.iterations))),
)


def _held(values: np.ndarray) -> np.ndarray:
    """Each column with its missing samples (NaN: no contact, no centre of pressure) holding
    the last known value (the first known one before it; 0 if none): uPlot draws NaN as a
    line to nowhere, not as a gap."""
    out = values.copy()
    for j in range(out.shape[1]):
        column = out[:, j]
        known = np.flatnonzero(np.isfinite(column))
        if len(known) == 0:
            column[:] = 0.0
            continue
        index = np.maximum.accumulate(np.where(np.isfinite(column), np.arange(len(column)), 0))
        index[: known[0]] = known[0]
        out[:, j] = column[index]
    return out


class RollingChart:
    """One uPlot chart fed with snapshots: the PLOT_WINDOW_S of sim time up to the walk's
    last sample, or up to the moment rewound to (`end_s`). After a branch, the samples of
    the future it abandoned are drawn as faded lines beside the live ones (the solid
    lines' colours, ABANDONED_ALPHA), sampled at the live samples' times."""

    def __init__(self, gui: viser.GuiApi, title: str, lines: tuple[Line, ...]) -> None:
        self.title = title
        self.lines = lines
        self._t: collections.deque[float] = collections.deque(maxlen=PLOT_HISTORY_SAMPLES)
        self._values: collections.deque[tuple[float, ...]] = collections.deque(
            maxlen=PLOT_HISTORY_SAMPLES)
        self.end_s: float | None = None  # the window's end: None, the last sample
        # The abandoned future's samples: times (n,) and values (n, lines).
        self.abandoned: tuple[np.ndarray, np.ndarray] | None = None
        self._faded = [i for i, line in enumerate(lines) if not line.dashed]
        self._faded_shown = False
        self._series = ({"label": "t [s]"},) + tuple(
            {"label": line.label, "stroke": line.color, "width": 1.5,
             **({"dash": list(DESIRED_DASH)} if line.dashed else {})} for line in lines)
        self.handle = gui.add_uplot(
            self._data(), self._series, title=title, height=CHART_HEIGHT_PX,
            scales={"x": {"time": False}}, legend={"show": True})
        self.updates = 0  # how often data was sent (tests)

    def append(self, snap: Snapshot) -> None:
        if self._t and snap.t < self._t[-1]:  # a reset: start over
            self.clear()
        if self._t and snap.t == self._t[-1]:
            return
        self._t.append(snap.t)
        self._values.append(tuple(line.value(snap) for line in self.lines))
        while self._t and self._t[0] < snap.t - PLOT_HISTORY_S:
            self._t.popleft()
            self._values.popleft()

    def clear(self) -> None:
        self._t.clear()
        self._values.clear()
        self.abandoned = None

    def split(self, at_s: float) -> None:
        """A branch from sim time `at_s`: the samples after it become the abandoned
        future's."""
        t = np.array(self._t)
        later = t > at_s
        values = np.array(self._values, dtype=float).reshape(len(t), len(self.lines))
        self.abandoned = (t[later], values[later]) if later.any() else None
        kept = int((~later).sum())
        while len(self._t) > kept:
            self._t.pop()
            self._values.pop()

    def _window(self) -> tuple[np.ndarray, np.ndarray]:
        t = np.array(self._t)
        values = np.array(self._values, dtype=float).reshape(len(t), len(self.lines))
        if not len(t):
            return t, values
        end = t[-1] if self.end_s is None else self.end_s
        inside = (t >= end - PLOT_WINDOW_S) & (t <= end + 1e-9)
        rows = np.flatnonzero(inside)
        if len(rows) > PLOT_MAX_SAMPLES:
            rows = rows[np.linspace(0, len(rows) - 1, PLOT_MAX_SAMPLES).astype(int)]
        return t[rows], values[rows]

    def _data(self) -> tuple[np.ndarray, ...]:
        t, values = self._window()
        if not len(t):
            columns = [np.zeros(1) for _ in range(len(self.lines) + 1)]
            if self.abandoned is not None:
                columns += [np.zeros(1) for _ in self._faded]
            return tuple(columns)
        values = _held(values)
        columns = [t, *(values[:, i] for i in range(len(self.lines)))]
        if self.abandoned is not None:
            # Before the branch the abandoned future's line is the live one, drawn under
            # it; after its last sample it holds that value (a fall stays fallen).
            at, av = self.abandoned
            av = _held(av)
            during = t >= at[0]
            for i in self._faded:
                columns.append(np.where(during, np.interp(t, at, av[:, i]), values[:, i]))
        return tuple(columns)

    def _faded_series(self) -> tuple[dict, ...]:
        return tuple({"label": f"{self.lines[i].label} (first future)",
                      "stroke": self.lines[i].color + ABANDONED_ALPHA, "width": 1.0}
                     for i in self._faded)

    def flush(self) -> None:
        """Send the window. uPlot takes more data columns than series but not fewer, so
        the faded series come after their data and go before it."""
        show = self.abandoned is not None
        if show and not self._faded_shown:
            self.handle.data = self._data()
            self.handle.series = self._series + self._faded_series()
        elif not show and self._faded_shown:
            self.handle.series = self._series
            self.handle.data = self._data()
        else:
            self.handle.data = self._data()
        self._faded_shown = show
        self.updates += 1


class PlotsPanel:
    """The Plots tab: every chart of CHARTS, fed by each new snapshot, redrawn at most
    PLOT_RATE_HZ times a second."""

    def __init__(self, gui: viser.GuiApi, maps_dir: Path | None = None) -> None:
        with gui.add_folder("Stability map (a precomputed sweep)", expand_by_default=False):
            self.stability_map = StabilityMapPanel(gui, maps_dir)
        gui.add_markdown("*The last 5 s of the walk; dashed: what was planned or asked "
                         "for, solid: what DART did. See Explain for what to watch.*")
        self.charts = [RollingChart(gui, title, lines) for title, lines in CHARTS]
        self._last_snapshot: Snapshot | None = None
        self._last_flush_s = -np.inf
        self._unsent = False  # samples appended since the last flush
        self._branch = 0  # the branch whose samples are appended (app.rewind)
        self._abandoned_kept = False
        self.rate_hz = PLOT_RATE_HZ  # charts sent at most this often (the light display less)

    def update(self, state: RunnerState) -> None:
        self.stability_map.update(state.params)
        snap = state.snapshot
        timeline = state.timeline
        if timeline is not None:
            self._follow_timeline(timeline)
        if snap is not self._last_snapshot:
            self._last_snapshot = snap
            for chart in self.charts:
                chart.append(snap)
            self._unsent = True
        now = time.perf_counter()
        if self._unsent and now - self._last_flush_s >= 1.0 / self.rate_hz:
            self._last_flush_s = now
            self._unsent = False
            for chart in self.charts:
                chart.flush()

    def _follow_timeline(self, timeline: Timeline) -> None:
        """A new branch splits each chart's samples at its start; a Reset or "Forget
        branch" drops the abandoned ones; a moment rewound to ends the windows there."""
        if timeline.branch > self._branch and timeline.branched_at_s is not None:
            for chart in self.charts:
                chart.split(timeline.branched_at_s)
            self._unsent = True
        elif timeline.branch < self._branch or (self._abandoned_kept
                                               and not timeline.abandoned):
            for chart in self.charts:
                chart.abandoned = None
            self._unsent = True
        self._branch = timeline.branch
        self._abandoned_kept = timeline.abandoned
        for chart in self.charts:
            if chart.end_s != timeline.viewing_s:
                chart.end_s = timeline.viewing_s
                self._unsent = True
