"""Checkpoints (walking.checkpoint): restoring one and walking on repeats the original
future, in every logged column, in place and from a pickle in a fresh process."""

from __future__ import annotations

import os
import pickle
import pickletools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from walking.checkpoint import Checkpoint, CheckpointError, CheckpointRing, log_differences
from walking.presets import PRESETS
from walking.recorder import Recorder, Series
from walking.walker import Walker

ROOT = Path(__file__).resolve().parents[1]
TOLERANCE = 1e-9  # the bar, in every logged column (wall times left out)
FUTURE_TICKS = 2000  # compared after each restore (2 s: a touchdown and a turn or two)
BEYOND_TICKS = 500  # the abandoned future walks on this much further before the restore
TURN = PRESETS["classroom"].replace(turn_deg=45.0, distance=0.3)


def walk_until(w: Walker, t_s: float) -> None:
    while w.time_s < t_s - 1e-9:
        w.tick()


def walk_on(w: Walker, ticks: int) -> dict[str, np.ndarray]:
    """Tick `ticks` times; the log rows they added (copies)."""
    n0 = len(w.log)
    for _ in range(ticks):
        w.tick()
    return {k: v[n0:].copy() for k, v in w.log.arrays().items()}


def mid_turning_swing_s(w: Walker) -> float:
    """The middle of the first single support whose swing foot turns."""
    t = 0.0
    for spec in w.schedule:
        if spec.phase.swing_side and spec.footstep.yaw_rad != 0.0:
            return t + spec.duration_s / 2
        t += spec.duration_s
    raise AssertionError("no turning step")


def assert_same_future(a: dict, b: dict, exact: bool = False) -> None:
    d = log_differences(a, b)
    worst = max(d, key=d.get)
    assert d[worst] <= TOLERANCE, f"{worst} differs by {d[worst]:.3g}: {d}"
    if exact:
        assert d[worst] == 0.0, f"{worst} differs by {d[worst]:.3g}: {d}"


@pytest.fixture(scope="module")
def turning():
    """A classroom walk with a turn, checkpointed in the middle of a turning swing; the
    future after it, walked FUTURE_TICKS and then BEYOND_TICKS further."""
    w = Walker(TURN)
    walk_until(w, mid_turning_swing_s(w))
    ck = w.checkpoint()
    state = {"rows": len(w.log), "steps": w.stats.steps_completed,
             "turning": w.references.turning}
    future = walk_on(w, FUTURE_TICKS)
    walk_on(w, BEYOND_TICKS)
    return w, ck, future, state


# ------------------------------------------------------------------ plain data
def test_a_checkpoint_is_plain_data_that_pickles(turning):
    """No dartpy or proxsuite object inside: a pickle names neither module (a pickled
    proxsuite Results names its build's module, and loading it in a process running
    another build aborts that process)."""
    _, ck, _, _ = turning
    data = ck.dumps()
    modules = {arg.split()[0] if isinstance(arg, str) else "" for op, arg, _ in
               pickletools.genops(data) if op.name in ("GLOBAL", "STACK_GLOBAL")}
    strings = [arg for op, arg, _ in pickletools.genops(data)
               if op.name in ("SHORT_BINUNICODE", "BINUNICODE") and isinstance(arg, str)]
    assert not any(s.startswith(("dartpy", "proxsuite")) for s in strings + list(modules))
    again = Checkpoint.loads(data)
    assert again.time_s == ck.time_s and again.ticks == ck.ticks
    assert np.array_equal(again.parts["sim"].positions, ck.parts["sim"].positions)
    with pytest.raises(CheckpointError, match="not a checkpoint"):
        Checkpoint.loads(pickle.dumps({"a": 1}))


# ------------------------------------------------------------------ (a) a turn
@pytest.mark.slow
def test_restore_in_place_repeats_a_turning_walk(turning):
    """Mid-swing, the swing foot turning: restored in the walker that walked 2.5 s on,
    the 2 s after the checkpoint come out bit for bit (any proxsuite build: the restore
    reuses the same solver objects), twice."""
    w, ck, future, state = turning
    assert state["turning"]  # the checkpoint is inside a turn
    for _ in range(2):
        w.restore(ck)
        assert len(w.log) == state["rows"]  # the rows after the checkpoint are gone
        assert w.stats.steps_completed == state["steps"]
        assert_same_future(future, walk_on(w, FUTURE_TICKS), exact=True)


@pytest.mark.slow
def test_a_changed_parameter_after_restore_changes_the_future(turning):
    """(d) The same checkpoint, then a live gain (at the next tick) or a gait field (from
    the next step): the future moves away from the original one."""
    w, ck, future, _ = turning
    w.restore(ck)
    w.set_params(w.params.replace(kp_com=w.params.kp_com * 1.2))
    changed = walk_on(w, FUTURE_TICKS)
    assert np.abs(changed["com"] - future["com"]).max() > 1e-5
    assert np.abs(changed["tau"][0] - future["tau"][0]).max() > 1e-3  # at once
    w.restore(ck)
    w.set_params(w.params.replace(step_length=0.04))
    changed = walk_on(w, FUTURE_TICKS)
    assert np.abs(changed["left_des"] - future["left_des"]).max() > 5e-3
    w.restore(ck)  # and back: the original future again
    assert_same_future({k: v[:200] for k, v in future.items()}, walk_on(w, 200), exact=True)


# After the contacts merge the log's "contacts" columns (|f_t| / f_n, friction at contacts
# without normal force) turn the AVX build's 1e-10 N differences between new solver objects
# into 1e-8 to 1e-6 (measured: 1.2e-6 after a restore into a reset walker, 4.2e-8 in a fresh
# process; every other column within 2.6e-10). Restores into the same objects stay exact
# (the tests above). On proxsuite's portable build (WALKING_PROXSUITE_BUILD=portable) both
# restores are bit for bit (test_on_the_portable_build_restores_into_new_solvers_are_exact).
# Not strict: whether the 1e-10 differences appear depends on where the new solvers sit
# in memory, so these sometimes pass (a clean-clone run passed both, another failed both).
AVX_CONTACTS_GAP = pytest.mark.xfail(strict=False, reason="contacts columns amplify the AVX "
                                     "build's 1e-10 N differences (see the comment)")

@pytest.mark.slow
@AVX_CONTACTS_GAP
def test_restore_into_a_reset_walker_logs_from_the_checkpoint(turning):
    w, ck, future, _ = turning
    w.reset()
    w.restore(ck)
    assert len(w.log) == 0 and w.ticks == ck.ticks and w.walk_id == ck.walk_id
    assert_same_future(future, walk_on(w, FUTURE_TICKS))
    w.restore(ck)  # the same walk again: its log is cut back to the checkpoint
    assert len(w.log) == 0 and w.ticks == ck.ticks
    walk_on(w, 150)
    middle = w.checkpoint()
    walk_on(w, 150)
    # The app keeps its log bounded by dropping the oldest rows (a new Recorder holding
    # the last ones): here the last 200, ticks ck.ticks + 100 to + 300.
    w.log = w.log.tail(200)
    w.restore(middle)  # inside the trimmed log: cut back to it
    assert len(w.log) == 50
    w.restore(ck)  # before its first row: a new log
    assert len(w.log) == 0


# ------------------------------------------------------------------ (b) a push
@pytest.mark.slow
def test_restore_with_a_push_in_flight_on_fast():
    """`fast` (the ZMP-preview planner) pushed forward by 2 N s over 50 ms, checkpointed
    25 ms into the push: the rest of the push, the planner and the contacts come back."""
    w = Walker(PRESETS["fast"])
    walk_until(w, 1.2)
    w.push(np.array([2.0, 0.0, 0.0]))
    walk_until(w, 1.225)
    ck = w.checkpoint()
    physics = ck.parts["sim"]
    assert physics.push_steps_left == 25 and physics.push_force_n is not None
    assert ck.loop["params"].com_planner == "zmp-preview"
    future = walk_on(w, FUTURE_TICKS // 2)  # to past the next touchdown
    walk_on(w, BEYOND_TICKS)
    w.restore(ck)
    assert_same_future(future, walk_on(w, FUTURE_TICKS // 2), exact=True)


# ------------------------------------------------------------------ (c) another process
CHILD = """
import sys
import numpy as np
from walking.checkpoint import Checkpoint
from walking.walker import Walker
ck = Checkpoint.load(sys.argv[1])
w = Walker(ck.loop["params"])
w.restore(ck)
for _ in range(int(sys.argv[3])):
    w.tick()
np.savez(sys.argv[2], **w.log.arrays())
"""

def run_python(code: str, *args: object, build: str | None = None) -> None:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop("WALKING_PROXSUITE_BUILD", None)
    if build is not None:
        env["WALKING_PROXSUITE_BUILD"] = build
    done = subprocess.run([sys.executable, "-c", code, *map(str, args)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-2000:]


def load_log(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


@pytest.mark.slow
@AVX_CONTACTS_GAP
def test_a_pickled_checkpoint_continues_in_a_fresh_process(turning, tmp_path):
    """The checkpoint of this process, restored by a new Walker in another: within the
    tolerance with proxsuite's default (AVX) build, whose results depend on where the
    new process's solvers sit in memory (about 1e-10 N measured)."""
    _, ck, future, _ = turning
    ck.save(tmp_path / "ck.pkl")
    run_python(CHILD, tmp_path / "ck.pkl", tmp_path / "out.npz", FUTURE_TICKS)
    assert_same_future(future, load_log(tmp_path / "out.npz"))



# On the portable build the same two restores into new solver objects are exact: the gap
# above is the AVX kernels' (their results depend on where a solver's buffers sit), not
# something the checkpoint leaves out. The build is chosen at import, so both run in
# fresh processes of their own: one walks the turning walk, checkpoints it, walks on,
# resets and restores; a second restores that checkpoint from its pickle.
PORTABLE_PARENT = """
import sys
import numpy as np
sys.path.insert(0, sys.argv[4])
from tests.test_checkpoint import (BEYOND_TICKS, FUTURE_TICKS, TURN, mid_turning_swing_s,
                                   walk_on, walk_until)
from walking.walker import Walker
from walking._proxsuite import build
assert build() == "portable", build()
w = Walker(TURN)
walk_until(w, mid_turning_swing_s(w))
ck = w.checkpoint()
ck.save(sys.argv[1])
future = walk_on(w, FUTURE_TICKS)
walk_on(w, BEYOND_TICKS)
w.reset()
w.restore(ck)
again = walk_on(w, FUTURE_TICKS)
np.savez(sys.argv[2], **future)
np.savez(sys.argv[3], **again)
"""


@pytest.mark.slow
def test_on_the_portable_build_restores_into_new_solvers_are_exact(tmp_path):
    """(c) on proxsuite's portable build: restored into a reset walker, and from the pickle
    by a new Walker in another process, the future comes out bit for bit in every logged
    column."""
    ck, future, again = tmp_path / "ck.pkl", tmp_path / "future.npz", tmp_path / "again.npz"
    run_python(PORTABLE_PARENT, ck, future, again, ROOT, build="portable")
    original = load_log(future)
    assert_same_future(original, load_log(again), exact=True)
    run_python(CHILD, ck, tmp_path / "child.npz", FUTURE_TICKS, build="portable")
    assert_same_future(original, load_log(tmp_path / "child.npz"), exact=True)

# ------------------------------------------------------------------ refusals, pieces
@pytest.mark.slow
def test_a_checkpoint_of_another_qp_form_is_refused(turning):
    _, ck, _, _ = turning
    with pytest.raises(CheckpointError, match="checkpoint of model"):
        Walker(TURN, eliminate_torques=False).restore(ck)


def test_kept_checkpoints_are_bounded_in_number_and_memory(turning):
    """The app's rewind keeps one every 0.1 s over its window: no more than the window
    holds, and their memory (shared arrays counted once) stops growing with them."""
    w, ck, _, _ = turning
    w.restore(ck)
    ring = CheckpointRing(window_s=0.5, every_s=0.1)
    sizes = []
    for _ in range(1000):
        if ring.due(w.time_s):
            ring.add(w.checkpoint())
            sizes.append(ring.nbytes)
        w.tick()
    assert len(ring) == ring.capacity == 6 and len(sizes) == 10
    assert ring.window_s[1] - ring.window_s[0] == pytest.approx(0.5)
    assert max(sizes[6:]) < 1.5 * sizes[5]  # full: it stops growing
    assert 0 < ring.nbytes < 6 * ck.pickled_bytes  # shared parts counted once
    assert ring.at_or_before(ring.window_s[0] - 0.01) is None
    ring.drop_after(ring.window_s[0] + 0.15)
    assert len(ring) == 2
    ring.clear()
    assert ring.nbytes == 0 and len(ring) == 0


def test_recorder_truncate_and_series_rewind():
    log = Recorder(2)
    for i in range(5):
        log.append_row(float(i), 0, *[np.zeros(3)] * 6, 0.0, 0.0, 0.0, 0, 0,
                       np.zeros(9), np.zeros(8), np.zeros(2), np.tile(np.eye(4), (2, 1, 1)),
                       np.tile(np.eye(3), (2, 1, 1)))
    frozen = log.frozen()  # an export reading the log while a branch cuts it
    log.truncate(3)
    assert len(log) == 3 and np.array_equal(log.arrays()["t"], [0.0, 1.0, 2.0])
    log.append_row(9.0, 0, *[np.zeros(3)] * 6, 0.0, 0.0, 0.0, 0, 0, np.zeros(9),
                   np.zeros(8), np.zeros(2), np.tile(np.eye(4), (2, 1, 1)),
                   np.tile(np.eye(3), (2, 1, 1)))
    assert np.array_equal(frozen.arrays()["t"], [0.0, 1.0, 2.0, 3.0, 4.0])
    ring = Series(4)
    for i in range(10):
        ring.append(float(i))
    ring.rewind(7)  # kept then: 3 4 5 6, of which 7, 8 and 9 overwrote 3, 4 and 5
    assert ring.appended == 7
    assert np.array_equal(ring.values(), [np.nan, np.nan, np.nan, 6.0], equal_nan=True)
    whole = Series()
    for i in range(10):
        whole.append(float(i))
    whole.rewind(4)
    assert np.array_equal(whole.values(), [0.0, 1.0, 2.0, 3.0])


@pytest.mark.slow
def test_results_taken_without_json_are_the_solvers_results():
    """A solver's Results are taken as arrays written into its last proxsuite JSON while
    its mu and rho have not changed (walking.qp_solvers.results_state): rebuilt, they equal
    proxsuite's own JSON of them in every field the next solve reads, at every
    checkpoint of a walk with a push."""
    import json

    from walking import qp_solvers as qp_module

    w = Walker(PRESETS["fast"])
    compared = 0
    read = ("mu_eq", "mu_eq_inv", "mu_in", "mu_in_inv", "rho", "nu")
    for k in range(1, 3001):
        if k == 1200:
            w.push(np.array([2.0, 0.0, 0.0]))
        w.tick()
        if k % 50:
            continue
        for qp in w.controllers.values():
            for solver in qp._solvers.values():
                if not solver.initialized:
                    continue
                state = qp_module.results_state(solver)
                rebuilt = json.loads(qp_module.results_from_state(state).__getstate__())
                true = json.loads(solver.qp.results.__getstate__())
                a, b = rebuilt["value0"], true["value0"]
                for name in ("x", "y", "z", "se", "si"):
                    assert a[f"results.{name}"] == b[f"results.{name}"], name
                for name in read:
                    assert a["results.info"][f"info.{name}"] == \
                        b["results.info"][f"info.{name}"], name
                compared += 1
    assert compared > 100
