from walking.footsteps import generate_footsteps
from walking.fsm import Phase, build_schedule


def test_schedule_structure():
    steps = generate_footsteps(0.3, 0.1, 0.06)
    sched = build_schedule(steps, 0.2, 0.3)
    phases = [s.phase for s in sched]
    assert phases[0] is Phase.STAND and phases[-1] is Phase.STAND
    assert phases[-2] is Phase.DSP and sched[-2].support_side is None
    body = sched[1:-2]
    assert len(body) == 2 * len(steps)
    for dsp, ssp, step in zip(body[::2], body[1::2], steps, strict=True):
        assert dsp.phase is Phase.DSP and dsp.duration_s == 0.2
        assert ssp.phase.swing_side == step.side and ssp.duration_s == 0.3
        # the DSP shifts the CoM over the foot that will carry the robot
        assert dsp.support_side == ssp.support_side != step.side
        assert ssp.phase.support_sides == (dsp.support_side,)


def test_contact_sets_select_the_three_controllers():
    assert Phase.DSP.support_sides == ("left", "right")
    assert Phase.STAND.support_sides == ("left", "right")
    assert Phase.SSP_LEFT.support_sides == ("right",)
    assert Phase.SSP_RIGHT.support_sides == ("left",)
    assert Phase.FALLEN.support_sides == ()


def test_no_steps_means_standing():
    sched = build_schedule([], 0.2, 0.3)
    assert [s.phase for s in sched] == [Phase.STAND, Phase.STAND]
