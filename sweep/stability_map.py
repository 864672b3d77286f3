"""The stability map's picture: a heat map of the sweep (matplotlib, Agg, no pyplot
state), as sweep.png and as the image the app's Plots tab shows. matplotlib is imported
when a map is drawn, not with the module."""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sweep.table import OUTCOMES, SweepTable

if TYPE_CHECKING:
    import numpy as np
    from matplotlib.figure import Figure

# --- the map's figure ---
MAP_FIGURE_SIZE_IN = (7.0, 5.5)
MAP_DPI = 120
LOG_SCALE_RATIO = 10.0  # CoM errors spanning more than this factor get a log colour scale
LOG_TICKS = (1.0, 2.0, 5.0)  # the log colour bar's ticks in each decade
ANNOTATE_MAX_CELLS = 150  # each cell is labelled while there are at most this many
ANNOTATE_MAX_PER_AXIS = 12
ANNOTATION_HEIGHT = 0.25  # a cell's label sits this far up its cell (fraction)
TICKS_MAX_PER_AXIS = 12  # a tick at every grid value while there are at most this many
SINGLE_CELL_HALF_WIDTH = 0.05  # a one-value axis: its cell spans +-5% of the value
WALKED_CMAP = "viridis"  # no red in it: the fallen cells' red cannot be mistaken for it
MM_PER_M = 1000.0
# Non-walked outcomes: (face colour, hatch, text in the cell).
OUTCOME_STYLE = {
    "fell": ("#f2a7a7", "xx", "fell"),
    "fault": ("#f5cf8e", "//", "fault"),
    "stopped": ("#d9d9d9", "..", "stop"),
    "error": ("#ffffff", "\\\\", "error"),
}
MARK_STYLE: dict[str, Any] = dict(marker="*", markersize=15, color="white", markeredgecolor="black",
                  markeredgewidth=1.2, linestyle="none")


def _edges(values: Sequence[float]) -> list[float]:
    """Cell edges around grid values: midway between neighbours, half a gap outside."""
    if len(values) == 1:
        half = abs(values[0]) * SINGLE_CELL_HALF_WIDTH or SINGLE_CELL_HALF_WIDTH
        return [values[0] - half, values[0] + half]
    mids = [(a + b) / 2 for a, b in zip(values[:-1], values[1:], strict=True)]
    return [2 * values[0] - mids[0], *mids, 2 * values[-1] - mids[-1]]


def _ticks(ax_axis: Any, values: Sequence[float]) -> None:
    if len(values) <= TICKS_MAX_PER_AXIS:
        ax_axis.set_ticks(list(values))
        ax_axis.set_ticklabels([f"{v:g}" for v in values])


def render_map(table: SweepTable, mark: Mapping[str, float] | None = None,
               mark_label: str = "", title: str = "",
               size_in: tuple[float, float] = MAP_FIGURE_SIZE_IN) -> Figure:
    """The stability map as a matplotlib Figure (Agg, no pyplot state).

    Two axes: a heat map, a cell per point; walked cells coloured by the CoM RMS error
    [mm], the other outcomes in OUTCOME_STYLE (hatched, named in the cell). One axis: the
    CoM RMS error of the walked points over the value, above a strip of the outcomes.
    `mark` (values of the swept names) is drawn as a star labelled `mark_label`.
    """
    import numpy as np
    from matplotlib import colors, ticker
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    fig = Figure(figsize=size_in, layout="constrained")
    FigureCanvasAgg(fig)
    xs = table.axes[0].values
    ys = table.axes[1].values if len(table.axes) == 2 else (0.0,)
    nx, ny = len(xs), len(ys)
    com_mm = np.array([r.com_rms_error_m * MM_PER_M if r.walked else np.nan
                       for r in table.results]).reshape(nx, ny)
    outcomes = np.array([r.outcome for r in table.results]).reshape(nx, ny)
    walked = com_mm[np.isfinite(com_mm)]
    norm: colors.Normalize | None = None
    if len(walked):
        lo, hi = float(walked.min()), float(walked.max())
        if lo > 0 and hi / lo > LOG_SCALE_RATIO:
            norm = colors.LogNorm(lo, hi)
        else:
            norm = colors.Normalize(lo, hi if hi > lo else lo + 1e-9)
    if len(table.axes) == 1:
        line_ax, ax = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
        ok = np.isfinite(com_mm[:, 0])
        line_ax.plot(np.array(xs)[ok], com_mm[ok, 0], "o-", color="#2a6ee6")
        line_ax.set_ylabel("CoM RMS error [mm]\n(walked points)")
        line_ax.grid(True, alpha=0.3)
        line_ax.set_ylim(bottom=0)
    else:
        ax = fig.subplots()
    xe, ye = _edges(xs), _edges(ys)
    mesh = None
    if norm is not None:
        mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(com_mm.T), cmap=WALKED_CMAP,
                             norm=norm, edgecolors="white", linewidth=0.5)
    present = []
    for i, j in itertools.product(range(nx), range(ny)):
        outcome = str(outcomes[i, j])
        if outcome == "walked":
            continue
        face, hatch, _text = OUTCOME_STYLE[outcome]
        if outcome not in present:
            present.append(outcome)
        ax.add_patch(Rectangle((xe[i], ye[j]), xe[i + 1] - xe[i], ye[j + 1] - ye[j],
                               facecolor=face, hatch=hatch, edgecolor="#7f7f7f",
                               linewidth=0.5))
    if nx * ny <= ANNOTATE_MAX_CELLS and max(nx, ny) <= ANNOTATE_MAX_PER_AXIS:
        for i, j in itertools.product(range(nx), range(ny)):
            outcome = str(outcomes[i, j])
            if outcome == "walked":
                shade = norm(com_mm[i, j]) if norm is not None else 0.0
                text, color = f"{com_mm[i, j]:.3g}", "black" if shade > 0.6 else "white"
            else:
                text, color = OUTCOME_STYLE[outcome][2], "black"
            # in the cell's lower part: a mark at the cell's centre leaves it readable
            y_text = ye[j] + ANNOTATION_HEIGHT * (ye[j + 1] - ye[j])
            ax.text(xs[i], y_text, text, ha="center", va="center", fontsize=8, color=color,
                    bbox=None if outcome == "walked" else
                    dict(boxstyle="round,pad=0.15", facecolor="white", edgecolor="none",
                         alpha=0.8))
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])
    ax.set_xlabel(table.axes[0].label)
    _ticks(ax.xaxis, xs)
    if len(table.axes) == 2:
        ax.set_ylabel(table.axes[1].label)
        _ticks(ax.yaxis, ys)
    else:
        ax.set_yticks([])
        ax.set_ylabel("outcome")
    handles: list[Any] = [Patch(facecolor=OUTCOME_STYLE[o][0], hatch=OUTCOME_STYLE[o][1],
                                edgecolor="#7f7f7f", label=o) for o in present]
    if mark is not None and all(n in mark for n in table.names):
        mx = mark[table.names[0]]
        my = mark[table.names[1]] if len(table.axes) == 2 else 0.0
        inside = xe[0] <= mx <= xe[-1] and ye[0] <= my <= ye[-1]
        label = mark_label + ("" if inside else " (off the map)")
        if inside:
            ax.plot([mx], [my], **MARK_STYLE)
            if len(table.axes) == 1:
                line_ax.axvline(mx, color="black", linestyle="--", linewidth=1)
        handles.append(Line2D([], [], label=label, **MARK_STYLE))
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncols=len(handles),
                   fontsize=8, frameon=False)
    if mesh is not None:
        bar = fig.colorbar(mesh, ax=ax if len(table.axes) == 2 else [line_ax, ax],
                           label="CoM RMS error [mm] (walked points)", shrink=0.9)
        if isinstance(norm, colors.LogNorm):  # 1, 2, 5, 10, 20 ..., not 2 x 10^0
            bar.ax.yaxis.set_major_locator(ticker.LogLocator(subs=LOG_TICKS))
            bar.ax.yaxis.set_minor_locator(ticker.NullLocator())
            bar.ax.yaxis.set_major_formatter(ticker.StrMethodFormatter("{x:g}"))
    counts = table.counts()
    summary = ", ".join(f"{counts[o]} {o}" for o in OUTCOMES if counts[o])
    fig.suptitle(f"{title + ': ' if title else ''}{len(table.results)} points, {summary}",
                 fontsize=10)
    return fig


def save_map(table: SweepTable, path: Path, mark: Mapping[str, float] | None = None,
             mark_label: str = "", title: str = "") -> None:
    render_map(table, mark, mark_label, title).savefig(path, dpi=MAP_DPI)


def map_image(table: SweepTable, mark: Mapping[str, float] | None = None,
              mark_label: str = "", title: str = "",
              size_in: tuple[float, float] = MAP_FIGURE_SIZE_IN,
              dpi: float = MAP_DPI) -> np.ndarray:
    """The map as an RGB image, (height, width, 3) uint8 (the app shows it)."""
    import numpy as np

    fig = render_map(table, mark, mark_label, title, size_in)
    fig.set_dpi(dpi)
    canvas = fig.canvas
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()  # type: ignore[attr-defined]
