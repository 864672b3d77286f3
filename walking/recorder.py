"""Per-tick log of a walk in preallocated columns (no per-tick Python objects), and the
walk's counters and per-tick timings (WalkStats)."""

from __future__ import annotations

import numpy as np

from walking.fsm import Phase
from walking.jit import compiled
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
    # the capture point (walking.balance), measured and planned (x, y)
    "dcm": 2, "dcm_des": 2,
}
BASE_WIDTH = 7  # the floating base's part of Pinocchio's q: position, quaternion (x y z w)
_SLICES = {}
_start = 0
for _name, _width in COLUMNS.items():
    _SLICES[_name] = slice(_start, _start + _width)
    _start += _width
ROW_WIDTH = _start
CONTACTS = _SLICES["contacts"]
_DCM_START = _SLICES["dcm"].start  # dcm and dcm_des follow each other
_NAN2 = np.full(2, np.nan)
_NAN2.flags.writeable = False
INITIAL_ROWS = 4096


class Recorder:
    """Rows appended by `append`, read back by `arrays` (views trimmed to the rows).

    Besides the COLUMNS, every row keeps the floating base's pose and the actuated
    joints' positions and velocities (from DART's state) and the torques applied.
    """

    def __init__(self, n_joints: int, capacity: int = INITIAL_ROWS) -> None:
        """`capacity`: rows preallocated (the buffers double when full)."""
        self._rows = np.zeros((capacity, ROW_WIDTH))
        self._joints = np.zeros((capacity, BASE_WIDTH + 3 * n_joints))
        self.na = n_joints
        self.n = 0

    def __len__(self) -> int:
        return self.n

    @property
    def capacity(self) -> int:
        """Rows the buffers hold before they grow."""
        return len(self._rows)

    def append(self, t: float, phase: Phase, com_des: np.ndarray, com: np.ndarray,
               foot_des: dict[str, np.ndarray], foot: dict[str, np.ndarray],
               force_z: dict[str, float], qp_solve_us: float, qp_status: str,
               qp_iterations: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
               frame_placements: np.ndarray, rotations_desired: np.ndarray,
               contacts: np.ndarray | None = None, dcm: np.ndarray = _NAN2,
               dcm_des: np.ndarray = _NAN2) -> None:
        """One tick: q, v the whole Pinocchio state, tau the actuated torques applied;
        frame_placements (>= 2, 4, 4) and rotations_desired (>= 2, 3, 3) of the left and
        right foot (their headings are logged); contacts the contact reading
        (CONTACT_READING_FIELDS; zeros if not given); the measured and planned DCM (x, y).
        """
        self.append_row(t, PHASE_CODE[phase], com_des, com, foot_des["left"], foot["left"],
                        foot_des["right"], foot["right"], force_z["left"], force_z["right"],
                        qp_solve_us, STATUS_CODE.get(qp_status, STATUS_CODE["NOT_RUN"]),
                        qp_iterations, q, v, tau, frame_placements, rotations_desired,
                        contacts, dcm, dcm_des)

    def append_row(self, t: float, phase_code: int, com_des: np.ndarray, com: np.ndarray,
                   left_des: np.ndarray, left: np.ndarray, right_des: np.ndarray,
                   right: np.ndarray, force_left_z_n: float, force_right_z_n: float,
                   qp_solve_us: float, qp_status_code: int, qp_iterations: int,
                   q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                   frame_placements: np.ndarray, rotations_desired: np.ndarray,
                   contacts: np.ndarray | None = None, dcm: np.ndarray = _NAN2,
                   dcm_des: np.ndarray = _NAN2) -> None:
        """`append` with the phase and status as codes (PHASE_CODE, STATUS_CODE) and the
        feet as arrays: the walker's per-tick form."""
        if self.n == len(self._rows):
            self._grow(1)
        row = self._rows[self.n]
        fill_log_row(row, t, phase_code, com_des, com, left_des, left,
                             right_des, right, force_left_z_n, force_right_z_n, qp_solve_us,
                             qp_status_code, qp_iterations, frame_placements,
                             rotations_desired, self._joints[self.n], q, v, tau)
        if contacts is not None:
            row[CONTACTS] = contacts
        row[_DCM_START] = dcm[0]
        row[_DCM_START + 1] = dcm[1]
        row[_DCM_START + 2] = dcm_des[0]
        row[_DCM_START + 3] = dcm_des[1]
        self.n += 1

    def _grow(self, rows: int) -> None:
        """New buffers, at least twice as long and with room for `rows` more rows."""
        size = max(2 * len(self._rows), self.n + rows)
        for name in ("_rows", "_joints"):
            old = getattr(self, name)
            new = np.zeros((size, old.shape[1]))
            new[:self.n] = old[:self.n]
            setattr(self, name, new)

    def raw(self, start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        """Rows start..stop as stored (a copy): what `extend` takes, to rebuild the log in
        another process a piece at a time (cli.helpers)."""
        return self._rows[start:stop].copy(), self._joints[start:stop].copy()

    def extend(self, rows: np.ndarray, joints: np.ndarray) -> None:
        """Append rows in the stored form (`raw` of another Recorder of as many joints)."""
        if rows.shape[1:] != (ROW_WIDTH,) or joints.shape != (len(rows),
                                                               self._joints.shape[1]):
            raise ValueError(f"log rows of shape {rows.shape} and {joints.shape} do not "
                             f"fit a log of {self.na} joints")
        if self.n + len(rows) > len(self._rows):
            self._grow(len(rows))
        self._rows[self.n:self.n + len(rows)] = rows
        self._joints[self.n:self.n + len(rows)] = joints
        self.n += len(rows)

    def frozen(self) -> Recorder:
        """A Recorder that shows the rows held now and never changes, without a copy:
        views of the buffers up to the last row. A Recorder only appends (it writes rows
        from its last on, and grows or is trimmed into new buffers), so rows already
        written stay as they are, and the walk can go on while another thread reads
        them."""
        out = Recorder(self.na, capacity=0)
        out._rows, out._joints = self._rows[:self.n], self._joints[:self.n]
        out.n = self.n
        return out

    def tail(self, ticks: int, capacity: int | None = None) -> Recorder:
        """A new Recorder with the last `ticks` rows of this one, room for `capacity`
        rows (at least the rows kept): how a bounded log drops its oldest rows."""
        kept = min(self.n, ticks)
        out = Recorder(self.na, capacity=max(kept, capacity or 0, 1))
        out._rows[:kept] = self._rows[self.n - kept:self.n]
        out._joints[:kept] = self._joints[self.n - kept:self.n]
        out.n = kept
        return out

    def truncate(self, n: int) -> None:
        """Keep the first `n` rows only (a restored checkpoint drops the rows after it),
        in new buffers: frozen() views of the old rows stay as they were (a branch while
        an export reads them corrupts nothing)."""
        kept = max(0, min(self.n, n))
        rows, joints = self._rows, self._joints
        self._rows = np.zeros_like(rows)
        self._joints = np.zeros_like(joints)
        self._rows[:kept] = rows[:kept]
        self._joints[:kept] = joints[:kept]
        self.n = kept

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

    @property
    def appended(self) -> int:
        """Samples appended in all (a ring keeps the last `capacity` of them)."""
        return self._n

    def rewind(self, appended: int) -> None:
        """Back to when `appended` samples had been appended (a restored checkpoint). A
        ring has lost the kept samples that later ones overwrote: they read NaN."""
        n_now, n = self._n, max(0, min(self._n, appended))
        cap = self._capacity
        if cap is not None:
            for i in range(max(0, n - cap), min(n, n_now - cap)):
                self._data[i % cap] = np.nan
        self._n = n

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


STAGES = ("state_and_kinematics", "contacts_fsm_tasks", "qp_build_and_solve",
          "torques_and_log", "sim_step")


class WalkStats:
    """Counters and per-tick timings of a walk. With `history_ticks` set, the per-tick
    series keep only the last that many ticks (long runs stay bounded in memory)."""

    def __init__(self, n_joints: int, history_ticks: int | None = None) -> None:
        self.qp_solve_us = Series(history_ticks)  # proxsuite's update and solve
        self.qp_update_us = Series(history_ticks)  # of which update
        self.qp_iterations = Series(history_ticks)
        # Per-stage wall time of each tick [us] ("sim_step" is world.step() alone) and the
        # whole tick, one row per tick.
        self.times_us = SeriesTable((*STAGES, "tick"), history_ticks)
        self.stage_us = {k: self.times_us.series(k) for k in STAGES}
        self.tick_us = self.times_us.series("tick")
        self.qp_failures = 0
        self.qp_cold_restarts = 0
        # Swings that ended with DART reporting touchdown (the swing foot's vertical force
        # above TOUCHDOWN_FORCE_N), and swings that timed out in the air.
        self.steps_completed = 0
        self.missed_touchdowns = 0
        # Peak |tau| of the QP's solutions, before any clipping [N m].
        self.peak_tau_nm = np.zeros(n_joints)
        # DCM step adjustment (walking.balance): steps that landed moved, its QP's
        # failures, the wall time of each tick that solved it (QP and swing re-plan) [us],
        # and all of its wall time, every tick included [s].
        self.adjusted_steps = 0
        self.step_adjustment_failures = 0
        self.step_adjustment_us = Series(history_ticks)
        self.step_adjustment_s = 0.0

    def checkpoint_state(self) -> dict:
        """The counters and how long each series was (walking.checkpoint): a restore
        rewinds the series (_Ring.rewind)."""
        return {"qp_failures": self.qp_failures, "qp_cold_restarts": self.qp_cold_restarts,
                "steps_completed": self.steps_completed,
                "missed_touchdowns": self.missed_touchdowns,
                "peak_tau_nm": self.peak_tau_nm.copy(),
                "appended": {name: getattr(self, name).appended for name in _STATS_SERIES}}

    def restore_state(self, state: dict) -> None:
        self.qp_failures = state["qp_failures"]
        self.qp_cold_restarts = state["qp_cold_restarts"]
        self.steps_completed = state["steps_completed"]
        self.missed_touchdowns = state["missed_touchdowns"]
        self.peak_tau_nm[:] = state["peak_tau_nm"]
        for name, n in state["appended"].items():
            getattr(self, name).rewind(n)


# WalkStats' per-tick series, rewound by a restore.
_STATS_SERIES = ("qp_solve_us", "qp_update_us", "qp_iterations", "times_us")


# ---------------------------------------------------------------------------- compiled
@compiled
def fill_log_row(row: np.ndarray, t_s: float, phase_code: float, com_des: np.ndarray,
                 com: np.ndarray, left_des: np.ndarray, left: np.ndarray,
                 right_des: np.ndarray, right: np.ndarray, force_left_z_n: float,
                 force_right_z_n: float, qp_solve_us: float, qp_status_code: float,
                 qp_iterations: float, frame_placements: np.ndarray,
                 rotations_desired: np.ndarray, joint_row: np.ndarray, q: np.ndarray,
                 v: np.ndarray, tau_nm: np.ndarray) -> None:
    """One row of walking.recorder's layout (t, phase, com_des, com, left_des, left,
    right_des, right, f_left_z, f_right_z, qp_solve_us, qp_status, qp_iterations, then the
    feet's headings: left desired, left, right desired, right, atan2(R_10, R_00) of the
    desired rotation and of the foot's in `frame_placements`), and the joints' row (the
    floating base's q[:7], then positions q[7:], velocities v[6:], torques; na each)."""
    row[0] = t_s
    row[1] = phase_code
    for i in range(3):
        row[2 + i] = com_des[i]
        row[5 + i] = com[i]
        row[8 + i] = left_des[i]
        row[11 + i] = left[i]
        row[14 + i] = right_des[i]
        row[17 + i] = right[i]
    row[20] = force_left_z_n
    row[21] = force_right_z_n
    row[22] = qp_solve_us
    row[23] = qp_status_code
    row[24] = qp_iterations
    for foot in range(2):
        R_des = rotations_desired[foot]
        R = frame_placements[foot]
        row[25 + 2 * foot] = np.arctan2(R_des[1, 0], R_des[0, 0])
        row[26 + 2 * foot] = np.arctan2(R[1, 0], R[0, 0])
    na = tau_nm.shape[0]
    for i in range(7):
        joint_row[i] = q[i]
    for i in range(na):
        joint_row[7 + i] = q[7 + i]
        joint_row[7 + na + i] = v[6 + i]
        joint_row[7 + 2 * na + i] = tau_nm[i]
