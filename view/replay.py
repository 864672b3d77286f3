"""replay.html: one file that plays a walk in a browser, with no Python and no network.

A replay is drawn from the walker's per-tick log (walking.recorder: DART's state each
tick), subsampled to FRAME_RATE_HZ of sim time, by the app's own scene code
(`view.scene.SceneRenderer` and `view.meshes.RobotMeshes`) into a viser server that
nobody connects to, whose scene serializer records every frame. viser's
`StateSerializer.as_html` then puts the recording (zstd-compressed, base64) into viser's
client build, itself one HTML file with its scripts and styles inline: a page with
play/pause, a timeline to scrub and a speed choice.

What the log holds, and so what a replay shows:
- the robot, posed from DART's logged configuration (the floating base and the joint
  angles, as in joints.csv);
- the footprints (the walk's footsteps; done, next, planned from the logged phases);
- the support polygon: the soles of the feet whose vertical force DART reports above
  FOOT_CONTACT_MIN_FORCE_N;
- the CoM, its ground projection and the desired CoM; the planned CoM and swing-foot
  paths of each phase (its logged references) and the ZMP they ask for;
- the vertical contact force on each foot (DART's total per foot, as logged: one arrow
  standing beside each foot, FOOT_FORCE_OFFSET_M outside its centre);
- links whose joint is at its torque or position limit;
- the capture point (DCM), measured and planned, with its trail.
The log has no per-point contact forces, so the friction pyramids and the centre of
pressure the live page draws are not in a replay, nor the 1-step capture region; nor the
zmp-preview planner's prediction (its ZMP reference and "ghost" CoM), which the log does
not hold either.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
import viser
from viser.infra import StateSerializer

from view.meshes import RobotMeshes
from view.scene import (
    FORCE_HEAD_LENGTH_M,
    FORCE_HEAD_RADIUS_M,
    FORCE_RGB,
    FORCE_SCALE_M_PER_N,
    FORCE_SHAFT_M,
    SceneRenderer,
)
from walking import model as M
from walking.footsteps import Footstep
from walking.observe import joints_at_position_limit, joints_at_torque_limit, planned_zmp
from walking.params import GRAVITY_M_S2
from walking.snapshot import Snapshot

if TYPE_CHECKING:  # the walker (DART) is never needed to draw a replay
    from walking.walker import Walker

FRAME_RATE_HZ = 30.0  # frames per second of sim time
END_HOLD_S = 2.0  # the last frame stays this long before the replay starts over
# A foot carries the robot (its sole is in the support polygon) above this vertical
# force [N] (DART's, as logged).
FOOT_CONTACT_MIN_FORCE_N = 1.0
PLAN_POINTS = 30  # samples of a phase's planned CoM or swing path drawn
# The camera looks at the middle of the walk (at this height) from its right and a
# little ahead, this far from it: the walk goes left to right across the page.
CAMERA_LOOK_AT_HEIGHT_M = 0.38
CAMERA_OFFSET_M = (0.55, -1.2, 0.45)
# Each foot's vertical force is drawn as an arrow standing this far outside the foot's
# centre (beside the foot, where the leg does not hide it).
FOOT_FORCE_OFFSET_M = 0.06
LABEL_HEIGHT_M = 0.55  # the clock label, this far above the CoM (over the head)
# A replay has no opacity slider: the robot is see-through, so that the CoM and the
# force arrows inside its legs show.
ROBOT_OPACITY = 0.6
PHASE_WORDS = {"stand": "standing", "dsp": "double support", "ssp_left": "left foot swings",
               "ssp_right": "right foot swings", "fallen": "fallen"}


@dataclass(frozen=True)
class ReplaySource:
    """What a replay is drawn from.

    Attributes:
        log: the walker's log, `Recorder.arrays()` (t, phase, com, com_des, left, right,
            left_des, right_des, f_left_z, f_right_z, q_joints, tau, ...).
        footsteps: the walk's footsteps (the last plan; completed ones first).
        final: a snapshot at the end of the log: what the log does not hold (the
            friction coefficient, the parameters, the outcome) comes from it.
        steps_done_before: swings completed before the log's first row (a log that
            starts mid-walk).
    """

    log: Mapping[str, np.ndarray]
    footsteps: tuple[Footstep, ...]
    final: Snapshot
    steps_done_before: int = 0

    @classmethod
    def from_walker(cls, walker: Walker) -> ReplaySource:
        return cls(walker.log.arrays(), tuple(walker.footsteps), walker.snapshot())


def frame_rows(t_s: np.ndarray, rate_hz: float = FRAME_RATE_HZ) -> np.ndarray:
    """Indices of the log rows drawn: the row at (or first after) every 1 / rate_hz of
    sim time from the first row (n_frames,). A log's first rows give the same first
    frames as the whole log (the half tick is the first rows' spacing), so a replay drawn
    while its log grows (ReplayRecorder) has the frames of one drawn at the end."""
    if len(t_s) == 0:
        return np.zeros(0, dtype=int)
    duration = float(t_s[-1] - t_s[0])
    n = int(np.floor(duration * rate_hz + 1e-9)) + 1
    times = t_s[0] + np.arange(n) / rate_hz
    half_tick = 0.5 * float(t_s[1] - t_s[0]) if len(t_s) > 1 else 0.0
    return np.minimum(np.searchsorted(t_s, times - half_tick), len(t_s) - 1)


def _blocks(phase: np.ndarray) -> np.ndarray:
    """The index of each row's phase block (rows of one phase in a row), (n,)."""
    if len(phase) == 0:
        return np.zeros(0, dtype=int)
    return np.concatenate([[0], np.cumsum(phase[1:] != phase[:-1])])


def frame_snapshots(source: ReplaySource, rows: np.ndarray,
                    robot: M.RobotModel | None = None) -> Iterator[Snapshot]:
    """One Snapshot per drawn row: the log's values where it has them, `source.final`'s
    for the rest (see the module's docstring for what a replay shows)."""
    log, final = source.log, source.final
    robot = robot or M.load_robot_model()
    q = np.hstack([log["q_base"][rows], log["q_joints"][rows]])  # Pinocchio's, from DART
    phase = np.asarray(log["phase"])
    block = _blocks(phase)
    starts = np.flatnonzero(np.concatenate([[True], block[1:] != block[:-1]]))
    ends = np.append(starts[1:], len(phase))
    swing_ended = np.zeros(len(phase), dtype=int)
    swing_ended[starts[1:]] = [p.startswith("ssp") for p in phase[starts[:-1]]]
    steps_done = source.steps_done_before + np.cumsum(swing_ended)
    t = log["t"]
    com_des = log["com_des"]
    sole = {s: robot.sole_frame_id[s] for s in M.SIDES}
    data = robot.model.createData()
    corners_local = M.foot_corners_in_sole()
    names = robot.joint_names
    for k, row in enumerate(rows):
        b = block[row]
        lo, hi = starts[b], ends[b]
        pin.framesForwardKinematics(robot.model, data, q[k])
        corners = {}
        for s in M.SIDES:
            placement = data.oMf[sole[s]]
            corners[s] = corners_local @ placement.rotation.T + placement.translation
        force = {"left": float(log["f_left_z"][row]), "right": float(log["f_right_z"][row])}
        plan_rows = np.unique(np.linspace(lo, hi - 1, PLAN_POINTS).astype(int))
        side = phase[row].removeprefix("ssp_") if phase[row].startswith("ssp") else None
        yield dataclasses.replace(
            final, t=float(t[row]), phase=str(phase[row]), q=q[k],
            com=np.array(log["com"][row]), com_des=np.array(com_des[row]),
            footsteps=source.footsteps, next_footstep_index=int(steps_done[row]),
            feet_in_contact=tuple(s for s in M.SIDES if force[s] > FOOT_CONTACT_MIN_FORCE_N),
            foot_corners=corners, contact_points=np.zeros((0, 3)),
            contact_forces=np.zeros((0, 3)), slip_ratio=np.zeros(0), cop=None,
            com_plan=com_des[plan_rows],
            swing_plan=log[f"{side}_des"][plan_rows] if side else np.zeros((0, 3)),
            zmp_plan=planned_zmp(com_des[row], _acceleration(t[lo:hi], com_des[lo:hi],
                                                             row - lo), GRAVITY_M_S2),
            foot_des={s: np.array(log[f"{s}_des"][row]) for s in M.SIDES},
            feet={s: np.array(log[s][row]) for s in M.SIDES}, force_z_n=force,
            joints_at_torque_limit=joints_at_torque_limit(names, log["tau"][row],
                                                          robot.effort_limit_nm),
            joints_at_position_limit=joints_at_position_limit(
                names, log["q_joints"][row], robot.lower_position_rad,
                robot.upper_position_rad),
            com_ghost=np.zeros((0, 3)), zmp_reference=np.zeros((0, 3)),  # not logged
            dcm=np.array(log["dcm"][row]), dcm_des=np.array(log["dcm_des"][row]),
            capture_zero_step=np.zeros((0, 2)), capture_one_step=np.zeros((0, 2)))


def _acceleration(t_s: np.ndarray, positions: np.ndarray, i: int) -> np.ndarray:
    """Second derivative of one phase's logged reference at its row i (central
    differences; zero for a phase of fewer than 3 rows)."""
    n = len(t_s)
    if n < 3:
        return np.zeros(3)
    j = min(max(i, 1), n - 2)
    dt0, dt1 = t_s[j] - t_s[j - 1], t_s[j + 1] - t_s[j]
    return 2.0 * ((positions[j + 1] - positions[j]) / dt1
                  - (positions[j] - positions[j - 1]) / dt0) / (dt0 + dt1)


class _ReplayScene:
    """The app's scene, plus what only a replay draws: a force arrow per foot and a
    clock with the phase."""

    def __init__(self, server: viser.ViserServer, meshes: RobotMeshes) -> None:
        self.renderer = SceneRenderer(server, meshes)
        self.renderer.set_robot_opacity(ROBOT_OPACITY)
        scene = server.scene
        self._forces = {
            s: scene.add_arrows(f"/replay/force_{s}", np.zeros((1, 2, 3)), FORCE_RGB,
                                shaft_radius=FORCE_SHAFT_M, head_radius=FORCE_HEAD_RADIUS_M,
                                head_length=FORCE_HEAD_LENGTH_M, visible=False)
            for s in M.SIDES}
        self._label = scene.add_label("/replay/clock", "", anchor="bottom-center")

    def draw(self, snap: Snapshot, outcome: str = "") -> None:
        self.renderer.draw(snap)
        for s, handle in self._forces.items():
            force = snap.force_z_n[s]
            if force > FOOT_CONTACT_MIN_FORCE_N:
                corners = snap.foot_corners[s]  # sole corners (x-y-, x+y-, x+y+, x-y+)
                outward = corners[3] - corners[0]  # the sole's +y: outward for the left
                outward *= (1.0 if s == "left" else -1.0) / np.linalg.norm(outward)
                base = np.asarray(snap.feet[s], float) + FOOT_FORCE_OFFSET_M * outward
                handle.points = np.array([[base, base + [0.0, 0.0,
                                                         FORCE_SCALE_M_PER_N * force]]])
                handle.visible = True
            else:
                handle.visible = False
        com = np.asarray(snap.com, float)
        self._label.position = (com[0], com[1], com[2] + LABEL_HEIGHT_M)
        text = f"t = {snap.t:.2f} s, {PHASE_WORDS.get(snap.phase, snap.phase)}"
        self._label.text = text + (f"; {outcome}" if outcome else "")


def outcome_text(final: Snapshot) -> str:
    """The walk's outcome, as the replay's last frame says it."""
    return {"walked": "walked: standing at the end",
            "fell": f"fell: {final.fall_reason}",
            "fault": f"fault: {final.fault}",
            "stopped": "stopped"}.get(final.outcome, "")


class ReplayRecorder:
    """A replay drawn while its walk's log grows (the CLI draws it beside the walk, in
    cli.helpers' recorder): `add(log)` draws the frames of every phase that has
    ended (a frame shows its whole phase's plan), `finish(source)` the rest, the last
    frame with the outcome, and returns the page. `replay_html` is one recorder given the
    whole log at once; fed in pieces, a recorder writes the same page, byte for byte
    (tested), if what a frame takes from the start snapshot `start` and not from the log
    (the friction pyramid's mu_tilde) stays as it was.

    The camera looks at the middle of the walk's plan: from the log's first CoM to the
    middle of its last two footsteps (the whole log is not there when drawing starts).
    """

    def __init__(self, footsteps: tuple[Footstep, ...], start: Snapshot,
                 meshes: RobotMeshes | None = None, rate_hz: float = FRAME_RATE_HZ,
                 steps_done_before: int = 0) -> None:
        self._footsteps = footsteps
        self._start = start
        self._rate_hz = rate_hz
        self._steps_done_before = steps_done_before
        self._robot = M.load_robot_model()
        self._drawn = 0  # frames drawn so far
        # A server that only records: loopback, a free port, its banner kept off stdout.
        with contextlib.redirect_stdout(io.StringIO()):
            self._server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        self._scene = _ReplayScene(self._server, meshes or RobotMeshes())
        self._serializer: StateSerializer | None = None

    def _recording(self, first_com: np.ndarray) -> StateSerializer:
        """The recording, begun (with the camera set) at the first frame."""
        if self._serializer is None:
            footsteps, server = self._footsteps, self._server
            end = (np.mean([s.position_world_m for s in footsteps[-2:]], axis=0)
                   if footsteps else first_com)
            middle = np.array([(first_com[0] + end[0]) / 2, (first_com[1] + end[1]) / 2,
                               CAMERA_LOOK_AT_HEIGHT_M])
            server.initial_camera.look_at = tuple(middle)
            server.initial_camera.position = tuple(middle + np.array(CAMERA_OFFSET_M))
            self._serializer = server.get_scene_serializer()
        return self._serializer

    def add(self, log: Mapping[str, np.ndarray]) -> None:
        """Draw the frames whose rows lie in the phases of `log` (the walk's log so far)
        that have ended: every phase but its last."""
        phase = np.asarray(log["phase"])
        if len(phase) == 0:
            return
        block = _blocks(phase)
        ongoing = int(np.searchsorted(block, block[-1]))  # the last phase's first row
        rows = frame_rows(log["t"], self._rate_hz)[self._drawn:]
        rows = rows[rows < ongoing]
        if len(rows) == 0:
            return
        serializer = self._recording(np.asarray(log["com"][0], float))
        source = ReplaySource(log, self._footsteps, self._start, self._steps_done_before)
        for snap in frame_snapshots(source, rows, self._robot):
            self._scene.draw(snap)
            serializer.insert_sleep(1.0 / self._rate_hz)
        self._drawn += len(rows)

    def finish(self, source: ReplaySource) -> str:
        """Draw the frames not drawn yet from the whole log of `source`, the last one with
        the walk's outcome, and return the page (one HTML document). Stops the server."""
        try:
            com = source.log["com"]
            serializer = self._recording(np.asarray(com[0], float) if len(com)
                                         else np.zeros(3))
            rows = frame_rows(source.log["t"], self._rate_hz)[self._drawn:]
            last = len(rows) - 1
            for k, snap in enumerate(frame_snapshots(source, rows, self._robot)):
                self._scene.draw(snap, outcome_text(source.final) if k == last else "")
                serializer.insert_sleep(END_HOLD_S if k == last else 1.0 / self._rate_hz)
            self._drawn += len(rows)
            return serializer.as_html()
        finally:
            self.close()

    def close(self) -> None:
        with contextlib.redirect_stdout(io.StringIO()):
            self._server.stop()


def replay_html(source: ReplaySource, meshes: RobotMeshes | None = None,
                rate_hz: float = FRAME_RATE_HZ) -> str:
    """The replay page of `source`, one HTML document."""
    recorder = ReplayRecorder(source.footsteps, source.final, meshes, rate_hz,
                              source.steps_done_before)
    return recorder.finish(source)
