"""Per-tick log of a walk in preallocated columns (no per-tick Python objects)."""

from __future__ import annotations

import numpy as np

from walking import kernels
from walking.fsm import Phase
from walking.observe import CONTACT_READING_FIELDS

PHASES = tuple(Phase)
PHASE_CODE = {p: i for i, p in enumerate(PHASES)}
QP_STATUSES = ("SOLVED", "HELD", "MAX_ITER_REACHED", "PRIMAL_INFEASIBLE", "DUAL_INFEASIBLE",
               "SOLVED_CLOSEST_PRIMAL_FEASIBLE", "NOT_RUN", "NON_FINITE")
STATUS_CODE = {s: i for i, s in enumerate(QP_STATUSES)}

# Column layout of one row (world frame, SI).
COLUMNS = {
    "t": 1, "phase": 1, "com_des": 3, "com": 3, "left_des": 3, "left": 3, "right_des": 3,
    "right": 3, "f_left_z": 1, "f_right_z": 1, "qp_solve_us": 1, "qp_status": 1,
    "qp_iterations": 1, "left_yaw_des": 1, "left_yaw": 1, "right_yaw_des": 1,
    "right_yaw": 1,
    # DART's contacts of the step that led to this tick's state, as walking.sim's
    # contact_reading gives them (CONTACT_READING_FIELDS); written beside the kernel's row
    "contacts": len(CONTACT_READING_FIELDS),
}
BASE_WIDTH = 7  # the floating base's part of Pinocchio's q: position, quaternion (x y z w)
_SLICES = {}
_start = 0
for _name, _width in COLUMNS.items():
    _SLICES[_name] = slice(_start, _start + _width)
    _start += _width
ROW_WIDTH = _start
CONTACTS = _SLICES["contacts"]
INITIAL_ROWS = 4096


class Recorder:
    """Rows appended by `append`, read back by `arrays` (views trimmed to the rows).

    Besides the COLUMNS, every row keeps the floating base's pose and the actuated
    joints' positions and velocities (from DART's state) and the torques applied.
    """

    def __init__(self, n_joints: int) -> None:
        self._rows = np.zeros((INITIAL_ROWS, ROW_WIDTH))
        self._joints = np.zeros((INITIAL_ROWS, BASE_WIDTH + 3 * n_joints))
        self.na = n_joints
        self.n = 0

    def __len__(self) -> int:
        return self.n

    def append(self, t: float, phase: Phase, com_des: np.ndarray, com: np.ndarray,
               foot_des: dict[str, np.ndarray], foot: dict[str, np.ndarray],
               force_z: dict[str, float], qp_solve_us: float, qp_status: str,
               qp_iterations: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
               frame_placements: np.ndarray, rotations_desired: np.ndarray,
               contacts: np.ndarray | None = None) -> None:
        """One tick: q, v the whole Pinocchio state, tau the actuated torques applied;
        frame_placements (>= 2, 4, 4) and rotations_desired (>= 2, 3, 3) of the left and
        right foot (their headings are logged); contacts the contact reading
        (CONTACT_READING_FIELDS; zeros if not given)."""
        self.append_row(t, PHASE_CODE[phase], com_des, com, foot_des["left"], foot["left"],
                        foot_des["right"], foot["right"], force_z["left"], force_z["right"],
                        qp_solve_us, STATUS_CODE.get(qp_status, STATUS_CODE["NOT_RUN"]),
                        qp_iterations, q, v, tau, frame_placements, rotations_desired,
                        contacts)

    def append_row(self, t: float, phase_code: int, com_des: np.ndarray, com: np.ndarray,
                   left_des: np.ndarray, left: np.ndarray, right_des: np.ndarray,
                   right: np.ndarray, force_left_z_n: float, force_right_z_n: float,
                   qp_solve_us: float, qp_status_code: int, qp_iterations: int,
                   q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                   frame_placements: np.ndarray, rotations_desired: np.ndarray,
                   contacts: np.ndarray | None = None) -> None:
        """`append` with the phase and status as codes (PHASE_CODE, STATUS_CODE) and the
        feet as arrays: the walker's per-tick form."""
        if self.n == len(self._rows):
            self._rows = np.concatenate([self._rows, np.zeros_like(self._rows)])
            self._joints = np.concatenate([self._joints, np.zeros_like(self._joints)])
        row = self._rows[self.n]
        kernels.fill_log_row(row, t, phase_code, com_des, com, left_des, left,
                             right_des, right, force_left_z_n, force_right_z_n, qp_solve_us,
                             qp_status_code, qp_iterations, frame_placements,
                             rotations_desired, self._joints[self.n], q, v, tau)
        if contacts is not None:
            row[CONTACTS] = contacts
        self.n += 1

    def raw(self, start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        """Rows start..stop as stored (a copy): what `extend` takes, to rebuild the log in
        another process a piece at a time (walking.background)."""
        return self._rows[start:stop].copy(), self._joints[start:stop].copy()

    def extend(self, rows: np.ndarray, joints: np.ndarray) -> None:
        """Append rows in the stored form (`raw` of another Recorder of as many joints)."""
        if rows.shape[1:] != (ROW_WIDTH,) or joints.shape != (len(rows),
                                                               self._joints.shape[1]):
            raise ValueError(f"log rows of shape {rows.shape} and {joints.shape} do not "
                             f"fit a log of {self.na} joints")
        while self.n + len(rows) > len(self._rows):
            self._rows = np.concatenate([self._rows, np.zeros_like(self._rows)])
            self._joints = np.concatenate([self._joints, np.zeros_like(self._joints)])
        self._rows[self.n:self.n + len(rows)] = rows
        self._joints[self.n:self.n + len(rows)] = joints
        self.n += len(rows)

    def arrays(self) -> dict[str, np.ndarray]:
        rows = self._rows[: self.n]
        out = {name: rows[:, sl] if sl.stop - sl.start > 1 else rows[:, sl.start]
               for name, sl in _SLICES.items()}
        out["phase"] = np.array([PHASES[int(c)].value for c in out["phase"]])
        out["qp_status"] = np.array([QP_STATUSES[int(c)] for c in out["qp_status"]])
        joints = self._joints[: self.n]
        na, b = self.na, BASE_WIDTH
        out["q_base"] = joints[:, :b]
        out["q_joints"] = joints[:, b:b + na]
        out["dq_joints"] = joints[:, b + na:b + 2 * na]
        out["tau"] = joints[:, b + 2 * na:]
        return out


class _Ring:
    """Samples (scalars, or rows of a fixed width) appended once per tick: all of them, or
    a ring of the last `capacity` (long runs stay bounded in memory)."""

    def __init__(self, capacity: int | None, width: int | None) -> None:
        self._capacity = capacity
        rows = capacity if capacity is not None else INITIAL_ROWS
        self._data = np.zeros(rows if width is None else (rows, width))
        self._n = 0  # samples appended in all

    def _append(self, sample: float | tuple[float, ...]) -> None:
        if self._capacity is None:
            if self._n == len(self._data):
                self._data = np.concatenate([self._data, np.zeros_like(self._data)])
            self._data[self._n] = sample
        else:
            self._data[self._n % self._capacity] = sample
        self._n += 1

    def __len__(self) -> int:
        return self._n if self._capacity is None else min(self._n, self._capacity)

    def _oldest_first(self, data: np.ndarray) -> np.ndarray:
        """The kept samples of `data` (this ring's array or a column of it), a copy."""
        if self._capacity is None or self._n <= self._capacity:
            return data[: len(self)].copy()
        start = self._n % self._capacity
        return np.concatenate([data[start:], data[:start]])


class Series(_Ring):
    """One float per tick."""

    def __init__(self, capacity: int | None = None) -> None:
        super().__init__(capacity, None)

    def append(self, value: float) -> None:
        self._append(value)

    def values(self) -> np.ndarray:
        """The kept samples, oldest first (a copy)."""
        return self._oldest_first(self._data)


class SeriesTable(_Ring):
    """Several float series that grow together, one row per tick: one write per tick
    instead of one per series."""

    def __init__(self, names: tuple[str, ...], capacity: int | None = None) -> None:
        super().__init__(capacity, len(names))
        self.names = names
        self._column = {name: i for i, name in enumerate(names)}

    def append(self, row: tuple[float, ...]) -> None:
        self._append(row)

    def values(self, name: str) -> np.ndarray:
        """The kept samples of one series, oldest first (a copy)."""
        return self._oldest_first(self._data[:, self._column[name]])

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
