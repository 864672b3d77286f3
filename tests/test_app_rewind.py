"""Rewind and branch in the app (app.rewind, app.panels.rewind), over the sim process's
commands: a moment shown from the log, a branch with a changed parameter keeping the
abandoned future, and bad input answered by notices."""

from __future__ import annotations

import numpy as np
import pytest

from app.protocol import (
    Branch,
    ForgetBranch,
    Pause,
    Push,
    Reset,
    SetParam,
    ShowMoment,
    Walk,
)
from app.rewind import CHECKPOINT_EVERY_S
from tests.app_helpers import APP_TEST_TIMEOUT_S, wait_event, wait_processed, wait_sim

pytestmark = pytest.mark.timeout(APP_TEST_TIMEOUT_S)  # a runaway guard only
WALKED_S = 0.65  # sim time walked before rewinding
MOMENT_S = 0.35  # the moment rewound to; the branch starts at the checkpoint before it


def has_notice(app, text: str) -> bool:
    return any(text in n.text for n in app.notices.latest(50))


def test_rewind_branch_and_bad_input(app):
    run = app.runner
    wait_processed(app, run.submit(Reset()), "the reset")
    run.submit(Walk())
    wait_sim(app, lambda s: s.snapshot.t > WALKED_S, "some walking")

    # The moment: the walk pauses and the robot is drawn as it was (from the log).
    state = wait_processed(app, run.submit(ShowMoment(MOMENT_S)), "the rewind")
    assert not state.running and state.moment is not None
    assert state.moment.t == pytest.approx(MOMENT_S, abs=1e-3)
    assert state.timeline.viewing_s == state.moment.t
    assert not np.allclose(state.moment.q, state.snapshot.q)
    assert state.timeline.checkpoints >= WALKED_S / CHECKPOINT_EVERY_S
    assert state.timeline.checkpoint_bytes > 0
    abandoned_end_s = state.snapshot.t

    # Bad input: past the window, clamped with a notice; a branch while a push is applied.
    state = wait_processed(app, run.submit(ShowMoment(-5.0)), "a rewind too far")
    assert has_notice(app, "outside the rewind window") and state.moment.t == 0.0
    run.submit(Push((2.0, 0.0, 0.0)))
    state = wait_processed(app, run.submit(Branch(MOMENT_S)), "a branch during a push")
    assert has_notice(app, "a push is being applied") and state.timeline.branch == 0
    wait_processed(app, run.submit(Walk()), "the push applied")
    wait_sim(app, lambda s: s.snapshot.t > abandoned_end_s + 0.1, "the push to end")
    wait_processed(app, run.submit(Pause()), "a pause")
    abandoned_end_s = run.state().snapshot.t

    # A branch with a changed parameter: it restarts from the checkpoint before the moment.
    run.submit(SetParam("kp_com", 1.5 * state.params.kp_com))
    state = wait_processed(app, run.submit(Branch(MOMENT_S)), "the branch")
    assert state.timeline.branch == 1 and state.timeline.abandoned
    assert state.timeline.branched_at_s == pytest.approx(0.3, abs=1e-9)
    # The state the test reads is the latest the sim process published when it looked:
    # the new branch may have walked some ms by then (18 ms once, in CI's suite on three
    # workers). After the checkpoint, well before where the abandoned future ended.
    assert 0.3 - 1e-9 <= state.snapshot.t < abandoned_end_s - 0.1 and state.running
    wait_event(lambda: run.abandoned is not None, "the abandoned future")
    ab = run.abandoned
    assert ab.from_s == pytest.approx(0.3) and ab.t_s[-1] >= abandoned_end_s - 0.002
    assert ab.com.shape == (len(ab.t_s), 3)
    wait_sim(app, lambda s: s.snapshot.t > 0.6, "the branch to walk on")
    wait_processed(app, run.submit(ForgetBranch()), "forget")
    wait_event(lambda: run.abandoned is None, "the abandoned future forgotten")
    state = wait_processed(app, run.submit(Reset()), "the reset")
    assert state.timeline.branch == 0 and not state.timeline.abandoned
    errors = [n.text for n in app.notices.latest(50) if n.level == "error"]
    assert not errors, errors  # the renderer and the sim process went on without a fault
