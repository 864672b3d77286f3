"""Checkpoints of a walk: everything its future depends on, as plain picklable data.

`Walker.checkpoint()` returns a `Checkpoint`; `Walker.restore(checkpoint)` puts the walker
back exactly there (and drops the log rows after it). Restoring and walking on with
nothing changed reproduces the original future bit for bit (tests/test_checkpoint.py),
in the same walker and, from a pickled checkpoint, in a new Walker in another process.
RESEARCH.md says which piece of state each field is, and what diverged without it.

Each stateful part of the walk offers its own state (`Checkpointable`:
`checkpoint_state()` and `restore_state(state)`), and `Walker.checkpoint_parts()` names
them; a part added later joins by being named there. The parts:

- "sim" (walking.sim.DartSim, a `PhysicsState`): DART's generalized positions, velocities
  and accelerations, the world's time, the contacts of the last step (the next tick reads
  the feet's forces from them before stepping) and the push in flight.
- "qp:<sides>" (walking.qp.WholeBodyQP, a `QPWarmStart`, one per contact set): for each
  proxsuite solver its `Results` (x, y, z and the proximal parameters mu_eq, mu_in, rho
  with their inverses, which proxsuite adapts and keeps from solve to solve) and the data
  it was initialized with (its Ruiz scaling is computed from that data at init and kept:
  it cannot be read or set from Python, so a restore re-initializes the solver with the
  same data); the loaded-point masks, the hold counters, the last solution and which
  subproblems exist.
- "plan" (walking.gait_plan.GaitPlan): the path, the goal, the footsteps, the schedule,
  the phase, where the feet have landed.
- "references" (walking.references.TickReferences): the phase's trajectories (their
  per-tick samples are made again from them), the reference rows, the desired rotations.
- "com_planner", "swing_planner": the planners' own state (a deep copy by default).
- "falls", "verdict" (walking.outcome), "stats" (walking.recorder.WalkStats).
- the walker's own fields (`Checkpoint.loop`): the parameters and the pending ones, the
  time in phase, the phase's plan, the QP of the phase, the last solution (the torques
  held when the QP fails), the posture reference, the kinematics' state.

Arrays that are never written after they are made (plans, splines, the solvers' init
data, the solvers' results' JSON) are shared between checkpoints, not copied: a checkpoint
costs its small arrays plus the results of the solvers that solved since the last one.

Exactness needs a deterministic proxsuite: the AVX2 and AVX-512 builds that proxsuite's
loader picks on such CPUs give results that depend on where the solver's buffers sit in
memory (the same QP solved by two new solvers differs by up to 7e-10 in x). A restore
into the same walker reuses the same proxsuite objects and is exact with any build; into
new ones (a new Walker, another process) only with the portable build
(WALKING_PROXSUITE_BUILD=portable, walking._proxsuite); with an AVX build it is about
1e-10 N off after 2 s (RESEARCH.md).
"""

from __future__ import annotations

import pickle
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from walking.errors import WalkingError

CHECKPOINT_VERSION = 1


class CheckpointError(WalkingError):
    """A checkpoint that cannot be restored into this walker (other model, other QP form,
    other version, other parts)."""


def take_parts(parts: dict[str, Checkpointable]) -> dict[str, Any]:
    """Each part's state, by name."""
    return {name: part.checkpoint_state() for name, part in parts.items()}


def restore_parts(parts: dict[str, Checkpointable], states: dict[str, Any]) -> None:
    """Each part back to its state; the parts must be the ones the states came from."""
    if set(parts) != set(states):
        missing, extra = sorted(set(parts) - set(states)), sorted(set(states) - set(parts))
        raise CheckpointError(f"checkpoint of other parts: this walker has {missing} "
                              f"that it lacks, it has {extra} that this walker lacks")
    for name, part in parts.items():
        part.restore_state(states[name])


@dataclass(frozen=True)
class PhysicsState:
    """DART's state (walking.sim.DartSim)."""

    positions: np.ndarray  # (35,) DART generalized positions (FreeJoint: log3(R), p)
    velocities: np.ndarray  # (35,)
    accelerations: np.ndarray  # (35,) (not read by the next step; kept for getters)
    time_s: float
    # The last step's contacts: what the next tick measures before it steps.
    contact_points: np.ndarray  # (k, 3) world
    contact_forces: np.ndarray  # (k, 3) on collision object 1, world
    contact_normals: np.ndarray  # (k, 3)
    push_force_n: np.ndarray | None  # the push in flight, at the pelvis origin
    push_steps_left: int
    sim_key: tuple[float, float, str]  # walking.sim.sim_key: the world built


@dataclass(frozen=True)
class ResultsState:
    """A proxsuite solver's Results (walking.qp: `results_state`, `results_from_state`).

    `base` is proxsuite's own JSON of them (`Results.__getstate__`), the only way to read
    the inverses of mu_eq and mu_in that the solver keeps beside them (computed by
    repeated multiplication, not as 1/mu, so they cannot be rebuilt from mu). Making it
    costs about 100 us, so it is made again only when mu or rho changed since the last
    one; otherwise x, y, z, se, si are taken as arrays and written into `base` when
    restored (its mu, rho and inverses are then still the solver's)."""

    base: str
    x: np.ndarray | None = None  # None: `base` is the Results as they are
    y: np.ndarray | None = None
    z: np.ndarray | None = None
    se: np.ndarray | None = None
    si: np.ndarray | None = None


@dataclass(frozen=True)
class SolverState:
    """One proxsuite solver of a WholeBodyQP (walking.qp_solvers.Solver)."""

    n: int  # unknowns
    n_in: int  # inequality rows
    initialized: bool
    # The (args, kwargs) of its init: its Ruiz scaling is a function of them.
    genesis: tuple[tuple[np.ndarray, ...], dict[str, np.ndarray]] | None
    results: ResultsState | None
    token: tuple[str, int]  # which solver state this is (walking.qp_solvers.solver_states)
    solves: int  # solves since its init


@dataclass(frozen=True)
class QPWarmStart:
    """What a WholeBodyQP carries from one solve to the next."""

    contact_sides: tuple[str, ...]
    n: int
    n_in: int
    solvers: tuple[SolverState, ...]
    whole_initialized: bool  # the whole QP's solver (drop_unloaded_points off)
    loaded: np.ndarray  # (points,) bool: predicted loaded at the next solve
    held_in: np.ndarray  # (points,) solves each point stays in
    x: np.ndarray  # the last solution, whole-QP sized
    subproblem_keys: tuple[bytes, ...]  # the patterns kept, in insertion order
    last_key: bytes | None  # the pattern solved last
    last_kept: bool  # that subproblem is the kept one (not one dropped by a clear)
    joint_limits_on: bool


class Checkpointable(Protocol):
    """A stateful part of a walk (module docstring)."""

    def checkpoint_state(self) -> Any:
        """Its state now, as plain data the walk will not change (copies, or objects
        that are only ever replaced)."""
        ...

    def restore_state(self, state: Any) -> None:
        """Back to `state` (which may be restored again later: copy what the walk
        writes into)."""
        ...


@dataclass(frozen=True)
class Checkpoint:
    """Everything a walk's future depends on (module docstring)."""

    version: int
    model: tuple[Any, ...]  # what the walker must be: robot, QP form
    solver_build: str  # the proxsuite build that computed the past (walking._proxsuite)
    walk_id: str  # the walk (from its reset) this is a moment of
    ticks: int  # the walk's ticks before this moment (its log rows, when it logs)
    time_s: float
    loop: dict[str, Any]  # the walker's own fields (Walker.checkpoint)
    parts: dict[str, Any]  # each part's checkpoint_state(), by its name

    @property
    def pickled_bytes(self) -> int:
        """Its pickled size [bytes] (what a file of it takes; in memory a run of
        checkpoints shares what did not change: CheckpointRing.nbytes)."""
        return len(self.dumps())

    def dumps(self) -> bytes:
        return pickle.dumps(self, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def loads(data: bytes) -> Checkpoint:
        ck = pickle.loads(data)
        if not isinstance(ck, Checkpoint):
            raise CheckpointError(f"not a checkpoint: {type(ck).__name__}")
        if ck.version != CHECKPOINT_VERSION:
            raise CheckpointError(f"checkpoint version {ck.version}, this code reads "
                                  f"{CHECKPOINT_VERSION}")
        return ck

    def save(self, path: str | Path) -> None:
        Path(path).write_bytes(self.dumps())

    @staticmethod
    def load(path: str | Path) -> Checkpoint:
        return Checkpoint.loads(Path(path).read_bytes())


# The log's columns that are wall-clock measurements, not state: they differ between any
# two runs and are left out of comparisons.
WALL_TIME_COLUMNS = ("qp_solve_us",)


def log_differences(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, float]:
    """Largest |a - b| per logged column (Recorder.arrays) of two logs of as many rows;
    string columns (phase, QP status) count 0 where equal and inf where not. Wall-clock
    columns (WALL_TIME_COLUMNS) are left out."""
    out: dict[str, float] = {}
    for name, col in a.items():
        if name in WALL_TIME_COLUMNS:
            continue
        other = b[name]
        if col.shape != other.shape:
            out[name] = float("inf")
        elif col.dtype.kind in "US":
            out[name] = 0.0 if np.array_equal(col, other) else float("inf")
        elif col.size == 0:
            out[name] = 0.0
        else:
            d = np.abs(col - other)
            both_nan = np.isnan(col) & np.isnan(other)
            out[name] = float(np.where(both_nan, 0.0, d).max())
    return out


class CheckpointRing:
    """The checkpoints of a walk, one every `every_s` of sim time over the last
    `window_s` (the app's rewind): at most `capacity` are kept, the oldest dropped first,
    so their memory is bounded (`nbytes`: what they hold, each shared array once)."""

    def __init__(self, window_s: float, every_s: float) -> None:
        if not (every_s > 0 and window_s >= every_s):
            raise CheckpointError(f"checkpoints every {every_s!r} s over {window_s!r} s: "
                                  "need 0 < every <= window")
        self.every_s = every_s
        self.capacity = int(window_s / every_s + 1e-9) + 1
        self._items: deque[Checkpoint] = deque()
        self._held: dict[int, list] = {}  # id -> [references, bytes, object]
        self.nbytes = 0

    def __len__(self) -> int:
        return len(self._items)

    def due(self, time_s: float) -> bool:
        """A checkpoint is due at sim time `time_s` (none yet, or `every_s` since the
        last)."""
        return not self._items or time_s >= self._items[-1].time_s + self.every_s - 1e-9

    def add(self, checkpoint: Checkpoint) -> None:
        self._items.append(checkpoint)
        self._count(checkpoint, +1)
        while len(self._items) > self.capacity:
            self._count(self._items.popleft(), -1)

    def clear(self) -> None:
        self._items.clear()
        self._held.clear()
        self.nbytes = 0

    @property
    def times_s(self) -> list[float]:
        return [ck.time_s for ck in self._items]

    @property
    def window_s(self) -> tuple[float, float] | None:
        """The sim times of the oldest and the newest kept checkpoint."""
        return (self._items[0].time_s, self._items[-1].time_s) if self._items else None

    def at_or_before(self, time_s: float) -> Checkpoint | None:
        """The newest checkpoint at or before `time_s` (None: older than the kept ones)."""
        found = None
        for ck in self._items:
            if ck.time_s > time_s + 1e-9:
                break
            found = ck
        return found

    def drop_after(self, time_s: float) -> None:
        """Forget the checkpoints after `time_s` (a branch from there abandons them)."""
        while self._items and self._items[-1].time_s > time_s + 1e-9:
            self._count(self._items.pop(), -1)

    def _count(self, root: object, sign: int) -> None:
        """Reference counts of everything the checkpoints hold (a DAG: a shared object
        is counted once, its children when its first holder arrives and its last
        leaves); `nbytes` is the sum of the sizes of the held arrays and strings."""
        stack = [root]
        held = self._held
        while stack:
            obj = stack.pop()
            if obj is None or isinstance(obj, (bool, int, float, complex)):
                continue
            entry = held.get(id(obj))
            if sign > 0:
                if entry is not None:
                    entry[0] += 1
                    continue
                size = _leaf_bytes(obj)
                held[id(obj)] = [1, size, obj]
                self.nbytes += size
            else:
                if entry is None:
                    continue
                entry[0] -= 1
                if entry[0] > 0:
                    continue
                del held[id(obj)]
                self.nbytes -= entry[1]
            stack.extend(_children(obj))


def _leaf_bytes(obj: object) -> int:
    if isinstance(obj, np.ndarray):
        return obj.nbytes
    if isinstance(obj, (str, bytes)):
        return len(obj)
    return 0


def _children(obj: object) -> list:
    if isinstance(obj, (np.ndarray, str, bytes, type)):
        return []
    if isinstance(obj, dict):
        return [*obj.keys(), *obj.values()]
    if isinstance(obj, (tuple, list, set, frozenset)):
        return list(obj)
    if hasattr(obj, "__dict__"):
        return list(vars(obj).values())
    return [getattr(obj, name, None) for name in getattr(type(obj), "__slots__", ())]


def checked_checkpoint(checkpoint: Any, model_key: tuple[Any, ...]) -> Checkpoint:
    """`checkpoint`, if it is one of this version taken of a walker of `model_key` (the
    robot and the QP's form); else CheckpointError."""
    ck = checkpoint
    if not isinstance(ck, Checkpoint) or ck.version != CHECKPOINT_VERSION:
        raise CheckpointError(f"not a version-{CHECKPOINT_VERSION} checkpoint: {ck!r:.80}")
    if ck.model != model_key:
        raise CheckpointError(f"checkpoint of model {ck.model}, this walker is {model_key}")
    return ck
