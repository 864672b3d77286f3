"""The stability map in the Plots tab: a precomputed sweep (`python -m walking.sweep`)
drawn with the point of the sliders marked.

A teacher makes a map before the class (`python -m walking.sweep ... --out
runs/step-vs-tssp`) and picks it here from a dropdown of the sweep.csv files found under
the maps folder (`runs/` beside where the app was started). The browser only ever
chooses among the paths the server listed: a value that is not one of them, a file
that vanished or is not a sweep is refused with a notice under the dropdown, and the
previous choice is written back. The map is re-drawn off the renderer thread whenever
the sliders of its swept parameters move.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import viser

from sweep.stability_map import map_image
from sweep.table import SweepFileError, SweepTable, read_sweep_csv
from walking.params import WalkParams

DEFAULT_MAPS_DIR = Path("runs")  # where `python -m walking ... --out runs/...` writes
SWEEP_FILE = "sweep.csv"
MAX_MAPS_LISTED = 50  # newest first
MAX_SCAN_DEPTH = 4  # folders below the maps folder
MAX_SCAN_ENTRIES = 20_000  # files and folders looked at per scan
NO_MAP = "(no map)"
MARK_LABEL = "the sliders"
BLANK_IMAGE_PX = 8
PANEL_FIGURE_SIZE_IN = (5.0, 4.2)
PANEL_DPI = 90
WARNING, ERROR = "⚠", "**error:**"  # no emoji: without an emoji font it is a box
SHOWN_VALUE_CHARS = 60  # a refused value is quoted up to this many characters


def find_sweeps(root: Path) -> list[Path]:
    """sweep.csv files under `root` (at most MAX_SCAN_DEPTH folders down, symlinks
    not followed), newest first, at most MAX_MAPS_LISTED; [] if `root` is not a folder."""
    found: list[tuple[float, Path]] = []
    seen = 0
    stack = [(root, 0)]
    while stack and seen < MAX_SCAN_ENTRIES:
        folder, depth = stack.pop()
        try:
            entries = list(folder.iterdir())
        except OSError:
            continue
        for entry in entries:
            seen += 1
            try:
                if entry.is_symlink():
                    continue
                if entry.is_dir() and depth < MAX_SCAN_DEPTH:
                    stack.append((entry, depth + 1))
                elif entry.name == SWEEP_FILE and entry.is_file():
                    found.append((entry.stat().st_mtime, entry))
            except OSError:
                continue
    found.sort(key=lambda item: (-item[0], str(item[1])))
    return [path for _mtime, path in found[:MAX_MAPS_LISTED]]


class StabilityMapPanel:
    """A dropdown of the maps found, a button to look again, a notice line and the map."""

    def __init__(self, gui: viser.GuiApi, maps_dir: Path | None = None) -> None:
        self.maps_dir = Path(maps_dir) if maps_dir is not None else DEFAULT_MAPS_DIR
        self._lock = threading.Lock()
        self._choices: dict[str, Path] = {}  # dropdown label -> file (the server's list)
        self._selected = NO_MAP
        self._table: SweepTable | None = None
        self._generation = 0  # counts loads: a new table is a new map
        self._drawn: tuple | None = None  # (generation, marked point) the image shows
        self._rendering = False
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="map")
        self.renders = 0  # maps drawn (tests)
        gui.add_markdown(
            "*Made before the class with `python -m walking.sweep ... --out "
            f"{self.maps_dir}/NAME` (see the README). Each cell is one whole walk: coloured "
            "by its CoM error if it walked, hatched if it fell. The star is the sliders' "
            "point.*")
        self.dropdown = gui.add_dropdown(
            "sweep", [NO_MAP], initial_value=NO_MAP,
            hint=f"the {SWEEP_FILE} files under {self.maps_dir}/, newest first")
        self.rescan = gui.add_button(f"Look again in {self.maps_dir}/",
                                     icon=viser.Icon.REFRESH)
        self.notice = gui.add_markdown("")
        # Display only, like the charts: viser keeps no input state for an image, so the
        # gate drops any update a browser sends to it. PNG: a chart's lines and text.
        self.image = gui.add_image(self._blank(), label="stability map", format="png")
        self.dropdown.on_update(self._safely(self._on_choose))
        self.rescan.on_click(self._safely(self._on_rescan))
        self.scan()

    @staticmethod
    def _blank() -> np.ndarray:
        return np.full((BLANK_IMAGE_PX, BLANK_IMAGE_PX, 3), 255, dtype=np.uint8)

    def _safely(self, callback: Any) -> Any:
        """A GUI callback that never raises (the notice says what went wrong); events
        without a client are the panel's own write-backs and are not requests."""
        def run(event: Any) -> None:
            if getattr(event, "client_id", None) is None:
                return
            try:
                callback(event)
            except Exception as err:  # noqa: BLE001 -- shown, and the app goes on
                self._say(f"{ERROR} stability map: {type(err).__name__}: {err}")
        return run

    def _say(self, text: str) -> None:
        self.notice.content = text

    # ------------------------------------------------------------------ choosing
    def scan(self) -> int:
        """List the maps found; keeps the current choice if it is still there."""
        root = self.maps_dir
        paths = find_sweeps(root)
        choices = {}
        for path in paths:
            try:
                label = str(path.parent.relative_to(root))
            except ValueError:
                continue
            choices[label if label != "." else SWEEP_FILE] = path
        with self._lock:
            self._choices = choices
            selected = self._selected if self._selected in choices else NO_MAP
        self.dropdown.options = [NO_MAP, *choices]
        if self.dropdown.value != selected:
            self.dropdown.value = selected
        if not choices:
            self._say(f"*No {SWEEP_FILE} under {root}/ yet.*")
        return len(choices)

    def _on_rescan(self, _event: Any) -> None:
        found = self.scan()
        if found:
            self._say(f"*{found} map(s) under {self.maps_dir}/.*")

    def _on_choose(self, _event: Any) -> None:
        self.choose(self.dropdown.value)

    def choose(self, value: Any) -> bool:
        """Open the map listed as `value` (a dropdown label), or refuse it with a notice
        and put the previous choice back. True if a map (or no map) is shown."""
        with self._lock:
            path = self._choices.get(value) if isinstance(value, str) else None
            previous = self._selected
        if value == NO_MAP:
            self._show(NO_MAP, None)
            self._say("")
            return True
        if path is None:
            self._refuse(f"{repr(value)[:SHOWN_VALUE_CHARS]} is not one of the maps listed",
                         previous)
            return False
        try:
            if not path.resolve().is_relative_to(self.maps_dir.resolve()):
                raise SweepFileError(f"{path} is outside {self.maps_dir}/")
            table = read_sweep_csv(path)
        except SweepFileError as err:
            self._refuse(str(err), previous)
            return False
        self._show(value, table)
        if self.dropdown.value != value:  # chosen by the server (a write-back, no client)
            self.dropdown.value = value
        counts = table.counts()
        summary = ", ".join(f"{n} {o}" for o, n in counts.items())
        self._say(f"**{value}**: {' x '.join(table.names)}, {len(table.results)} points "
                  f"({summary}).")
        return True

    def _refuse(self, why: str, previous: str) -> None:
        # The previous choice back first (the panel's own write-back, no client), then the
        # notice: whoever sees the refusal sees the dropdown already restored.
        self.dropdown.value = previous
        self._say(f"{WARNING} refused: {why}")

    def _show(self, label: str, table: SweepTable | None) -> None:
        with self._lock:
            self._selected = label
            self._table = table
            self._generation += 1
            self._drawn = None
            if table is None:
                self.image.image = self._blank()

    # ------------------------------------------------------------------ drawing
    def update(self, params: WalkParams) -> None:
        """Called by the renderer with the store's parameters: re-draw the map if the
        sliders' point of its swept parameters moved (one drawing at a time)."""
        with self._lock:
            table = self._table
            if table is None:
                return
            mark = {name: float(getattr(params, name)) for name in table.names
                    if hasattr(params, name)}
            wanted = (self._generation, tuple(sorted(mark.items())))
            if wanted == self._drawn or self._rendering:
                return
            self._rendering = True
        self._executor.submit(self._draw, table, mark, wanted)

    def _draw(self, table: SweepTable, mark: dict[str, float], key: tuple) -> None:
        image: np.ndarray | None = None
        try:
            image = map_image(table, mark, MARK_LABEL, size_in=PANEL_FIGURE_SIZE_IN,
                              dpi=PANEL_DPI)
        except Exception as err:  # noqa: BLE001 -- shown, and the app goes on
            self._say(f"{ERROR} the map could not be drawn: {type(err).__name__}: {err}")
        with self._lock:  # one consistent state: drawn, counted, free for the next one
            if key[0] == self._generation:  # else a map chosen meanwhile: drawn next
                if image is not None:
                    self.image.image = image
                    self.renders += 1
                self._drawn = key  # a failing drawing is not tried again and again
            self._rendering = False
