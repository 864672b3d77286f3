"""What a class reads and sees without a browser: the Plan tab's table as Markdown renders
it, a push's verdict, the follow camera's framing, the page's labels."""

from __future__ import annotations

import math

import numpy as np
import pytest
from markdown_it import MarkdownIt

from app.panels.plan import feasibility_text
from app.param_widgets import control_label
from app.push_verdict import CAUGHT_HOLD_S, VERDICT_WINDOW_S, PushWatch
from app.render_loop import notice_line, plural
from view import camera
from walking.outcome import beyond
from walking.params import param_field
from walking.presets import PRESETS


def table_rows(markdown: str) -> list[list[str]]:
    """The body rows of the first table in `markdown`, as GitHub-flavoured Markdown (the
    page's renderer) splits them: each a list of cell texts."""
    tokens = MarkdownIt("commonmark").enable("table").parse(markdown)
    rows, row, in_body = [], None, False
    for token in tokens:
        if token.type == "tbody_open":
            in_body = True
        elif in_body and token.type == "tr_open":
            row = []
        elif in_body and token.type == "inline" and row is not None:
            row.append("".join(child.content for child in token.children or []))
        elif in_body and token.type == "tr_close":
            rows.append(row)
            row = None
    return rows


@pytest.fixture(scope="module")
def seed_lesson():
    """The Plan tab's lesson of `seed`: its plan fails every row of the check."""
    from app.plan_lesson import compute_plan_lesson

    return compute_plan_lesson(PRESETS["seed"])


def test_plan_table_shows_every_failing_rows_numbers(seed_lesson):
    class State:  # what feasibility_text reads of a RunnerState
        plan, plan_current = seed_lesson, True

    rows = table_rows(feasibility_text(State()))  # type: ignore[arg-type]
    assert len(rows) == len(seed_lesson.checks) == 4
    for (name, ok, numbers), row in zip(seed_lesson.checks, rows, strict=True):
        assert not ok, name  # seed fails each one
        # Three cells each, the numbers in the third as computed (the friction row's
        # "|F_xy| / F_z" among them, whose pipes ended the cell before).
        assert row == ["✗", name, numbers], row
        assert any(c.isdigit() for c in row[2]), row
    assert "|F_xy| / F_z up to" in rows[1][2]
    assert "x its limit" in rows[2][2]


def test_push_verdicts():
    watch = PushWatch(1.0, "push of 5.0 N s forward", error_at_push_m=0.002)
    assert watch.observe(1.1, 0.05) is None  # off its plan
    assert watch.observe(2.2, 0.005) is None  # back within the band: the hold starts
    verdict = watch.observe(2.2 + CAUGHT_HOLD_S, 0.004)
    assert verdict == ("push of 5.0 N s forward: caught in 1.2 s (the CoM back within "
                       "10 mm of its plan)")
    fall = PushWatch(1.0, "push", 0.0).observe(1.94, 0.2, fell=True,
                                                 fall_reason="pelvis tilt 0.7004 rad > 0.7 rad")
    assert fall == "push: fell at t = 1.94 s (0.94 s after the push): pelvis tilt 0.7004 " \
        "rad > 0.7 rad"
    calm = PushWatch(0.0, "push", 0.0)
    assert calm.observe(0.1, 0.001) is None
    assert "caught at once" in calm.observe(0.1 + CAUGHT_HOLD_S, 0.001)
    stuck = PushWatch(0.0, "push", 0.0)
    assert "still standing 5.0 s" in stuck.observe(VERDICT_WINDOW_S, 0.03)


def test_frame_puts_the_robot_in_the_free_part_of_the_view():
    """The look-at point a camera gets puts the followed point in the middle of the part
    of the canvas the panel leaves free, from any heading and distance."""
    width, height, fov = 1400, 900, math.radians(75.0)
    free_middle_px = (width - camera.PANEL_WIDTH_PX) / 2
    for heading in (0.0, math.pi / 2, -2.5):
        for scale in (0.5, 1.0, 3.0):
            target = np.array([2.0, -1.0, camera.FOLLOW_HEIGHT_M])
            offset = scale * camera.frame_offset(heading)
            look_at = camera.look_at_for(target, offset, fov, width / height, width)
            x, y = camera.projected_px(target, look_at + offset, look_at, fov, width, height)
            assert x == pytest.approx(free_middle_px, abs=1e-6)
            assert y == pytest.approx(height / 2, abs=1e-6)
    # iCub's base faces backward: a base yawed by pi + 0.6 rad heads 0.6 rad left of +x.
    q = np.zeros(7)
    half = (math.pi + 0.6) / 2
    q[3:7] = (0.0, 0.0, math.sin(half), math.cos(half))  # x y z w
    assert camera.heading_rad(q) == pytest.approx(0.6)


def test_labels_a_class_reads():
    assert control_label(param_field("t_dsp")) == "T_DSP [s]"
    assert plural(1, "swing") == "1 swing" and plural(2, "swing") == "2 swings"
    assert beyond(0.7004, 0.7) == "0.7004" and beyond(0.73, 0.7) == "0.73"
    from app.notices import Notice
    assert notice_line(Notice(1, "error", "x")) == "**error:** x"  # no emoji: no box glyph
