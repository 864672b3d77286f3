"""Per-tick log of a walk in preallocated columns (no per-tick Python objects)."""

from __future__ import annotations

import numpy as np

from walking import kernels
from walking.fsm import Phase

PHASES = tuple(Phase)
PHASE_CODE = {p: i for i, p in enumerate(PHASES)}
QP_STATUSES = ("SOLVED", "HELD", "MAX_ITER_REACHED", "PRIMAL_INFEASIBLE", "DUAL_INFEASIBLE",
               "SOLVED_CLOSEST_PRIMAL_FEASIBLE", "NOT_RUN", "NON_FINITE")
STATUS_CODE = {s: i for i, s in enumerate(QP_STATUSES)}

# Column layout of one row (world frame, SI).
COLUMNS = {
    "t": 1, "phase": 1, "com_des": 3, "com": 3, "left_des": 3, "left": 3, "right_des": 3,
    "right": 3, "f_left_z": 1, "f_right_z": 1, "qp_solve_us": 1, "qp_status": 1,
    "qp_iterations": 1,
}
_SLICES = {}
_start = 0
for _name, _width in COLUMNS.items():
    _SLICES[_name] = slice(_start, _start + _width)
    _start += _width
ROW_WIDTH = _start
INITIAL_ROWS = 4096


class Recorder:
    """Rows appended by `append`, read back by `arrays` (views trimmed to the rows)."""

    def __init__(self, n_joints: int) -> None:
        self._rows = np.zeros((INITIAL_ROWS, ROW_WIDTH))
        self._tau = np.zeros((INITIAL_ROWS, n_joints))
        self.n = 0

    def __len__(self) -> int:
        return self.n

    def append(self, t: float, phase: Phase, com_des: np.ndarray, com: np.ndarray,
               foot_des: dict[str, np.ndarray], foot: dict[str, np.ndarray],
               force_z: dict[str, float], qp_solve_us: float, qp_status: str,
               qp_iterations: int, tau: np.ndarray) -> None:
        if self.n == len(self._rows):
            self._rows = np.concatenate([self._rows, np.zeros_like(self._rows)])
            self._tau = np.concatenate([self._tau, np.zeros_like(self._tau)])
        kernels.fill_log_row(self._rows[self.n], t, PHASE_CODE[phase], com_des, com,
                             foot_des["left"], foot["left"], foot_des["right"], foot["right"],
                             force_z["left"], force_z["right"], qp_solve_us,
                             STATUS_CODE.get(qp_status, STATUS_CODE["NOT_RUN"]), qp_iterations)
        self._tau[self.n] = tau
        self.n += 1

    def arrays(self) -> dict[str, np.ndarray]:
        rows = self._rows[: self.n]
        out = {name: rows[:, sl] if sl.stop - sl.start > 1 else rows[:, sl.start]
               for name, sl in _SLICES.items()}
        out["phase"] = np.array([PHASES[int(c)].value for c in out["phase"]])
        out["qp_status"] = np.array([QP_STATUSES[int(c)] for c in out["qp_status"]])
        out["tau"] = self._tau[: self.n]
        return out



class Series:
    """Float samples appended once per tick: all of them, or a ring of the last `capacity`
    (for long runs, where an unbounded history would grow without limit)."""

    def __init__(self, capacity: int | None = None) -> None:
        self._capacity = capacity
        self._data = np.zeros(capacity if capacity is not None else INITIAL_ROWS)
        self._n = 0  # samples appended in all

    def append(self, value: float) -> None:
        if self._capacity is None:
            if self._n == len(self._data):
                self._data = np.concatenate([self._data, np.zeros_like(self._data)])
            self._data[self._n] = value
        else:
            self._data[self._n % self._capacity] = value
        self._n += 1

    def __len__(self) -> int:
        return self._n if self._capacity is None else min(self._n, self._capacity)

    def values(self) -> np.ndarray:
        """The kept samples, oldest first (a copy)."""
        if self._capacity is None or self._n <= self._capacity:
            return self._data[: len(self)].copy()
        start = self._n % self._capacity
        return np.concatenate([self._data[start:], self._data[:start]])


class SeriesTable:
    """Several float series that grow together, one row per tick: one write per tick
    instead of one per series. All rows, or a ring of the last `capacity`."""

    def __init__(self, names: tuple[str, ...], capacity: int | None = None) -> None:
        self.names = names
        self._column = {name: i for i, name in enumerate(names)}
        self._capacity = capacity
        self._data = np.zeros((capacity if capacity is not None else INITIAL_ROWS, len(names)))
        self._n = 0  # rows appended in all

    def append(self, row: tuple[float, ...]) -> None:
        if self._capacity is None:
            if self._n == len(self._data):
                self._data = np.concatenate([self._data, np.zeros_like(self._data)])
            self._data[self._n] = row
        else:
            self._data[self._n % self._capacity] = row
        self._n += 1

    def __len__(self) -> int:
        return self._n if self._capacity is None else min(self._n, self._capacity)

    def values(self, name: str) -> np.ndarray:
        """The kept samples of one series, oldest first (a copy)."""
        col = self._data[:, self._column[name]]
        if self._capacity is None or self._n <= self._capacity:
            return col[: len(self)].copy()
        start = self._n % self._capacity
        return np.concatenate([col[start:], col[:start]])

    def series(self, name: str) -> ColumnView:
        return ColumnView(self, name)


class ColumnView:
    """One series of a SeriesTable, read like a Series (len, values)."""

    def __init__(self, table: SeriesTable, name: str) -> None:
        self._table = table
        self._name = name

    def __len__(self) -> int:
        return len(self._table)

    def values(self) -> np.ndarray:
        return self._table.values(self._name)
