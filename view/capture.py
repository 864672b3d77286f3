"""Drawing the capture point (DCM) and the capture regions of a Snapshot (walking.balance):
a layer of the scene (view.scene.SceneRenderer creates and draws it).

- the measured DCM: a pink disc on the ground with a trail of its last positions; the
  plan's DCM: a smaller dark-pink disc;
- the 1-step capture region: a pink outline with a light fill, in single support (the
  0-step region is the support polygon, drawn green by the scene).
"""

from __future__ import annotations

import numpy as np
import viser

from walking.snapshot import Snapshot

DCM_RGB = (255, 60, 170)  # the measured capture point (pink): none of the scene's others
DCM_PLAN_RGB = (150, 20, 100)  # the plan's (dark pink)
REGION_RGB = DCM_RGB
DCM_RADIUS_M = 0.02
DCM_PLAN_RADIUS_M = 0.012
DISC_FLATTENING = (1.0, 1.0, 0.15)
DCM_LIFT_M = 0.012  # above the support polygon and the CoP's trail
REGION_LIFT_M = 0.004  # under the support polygon's outline
REGION_LINE_M = 0.004
REGION_FILL_OPACITY = 0.18
MAX_REGION_VERTICES = 40  # a clipped hull of 6 x 4 x 4 points has far fewer
DCM_TRAIL_POINTS = 90  # about 3 s at the renderer's 30 frames per second
TRAIL_LINE_M = 0.004


def _segments(points: np.ndarray, closed: bool) -> np.ndarray:
    ends = np.roll(points, -1, axis=0) if closed else points[1:]
    starts = points if closed else points[:-1]
    return np.stack([starts, ends], axis=1)


class CaptureLayer:
    """The DCM markers, their trail and the 1-step capture region (module docstring)."""

    def __init__(self, scene: viser.SceneApi) -> None:
        empty = np.zeros((1, 2, 3))
        self._dcm = scene.add_icosphere("/capture/dcm", DCM_RADIUS_M, DCM_RGB,
                                        scale=DISC_FLATTENING, cast_shadow=False,
                                        visible=False)
        self._dcm_plan = scene.add_icosphere("/capture/dcm_plan", DCM_PLAN_RADIUS_M,
                                             DCM_PLAN_RGB, scale=DISC_FLATTENING,
                                             cast_shadow=False, visible=False)
        self._trail = scene.add_line_segments("/capture/dcm_trail", empty, DCM_RGB,
                                              thickness=TRAIL_LINE_M, visible=False)
        self._outline = scene.add_line_segments("/capture/one_step", empty, REGION_RGB,
                                                thickness=REGION_LINE_M, visible=False)
        faces = np.array([[0, i, i + 1] for i in range(1, MAX_REGION_VERTICES - 1)],
                         dtype=np.uint32)
        self._fill = scene.add_mesh_simple(
            "/capture/one_step_fill", np.zeros((MAX_REGION_VERTICES, 3), np.float32), faces,
            color=REGION_RGB, opacity=REGION_FILL_OPACITY, side="double", cast_shadow=False,
            receive_shadow=False, visible=False)
        self._history: list[np.ndarray] = []
        self._last_t = -1.0
        self.region_drawn = np.zeros((0, 2))  # what the 1-step region shows (tests)

    def draw(self, snap: Snapshot) -> None:
        if snap.t < self._last_t:  # a reset: the trail starts anew
            self._history.clear()
        self._last_t = snap.t
        dcm = np.asarray(snap.dcm, float)
        if snap.t == 0.0 or not np.isfinite(dcm).all():
            self._dcm.visible = self._dcm_plan.visible = self._trail.visible = False
        else:
            point = np.array([dcm[0], dcm[1], DCM_LIFT_M])
            self._dcm.position = point
            self._dcm.visible = True
            plan = np.asarray(snap.dcm_des, float)
            if np.isfinite(plan).all():
                self._dcm_plan.position = (plan[0], plan[1], DCM_LIFT_M)
                self._dcm_plan.visible = True
            self._history.append(point)
            del self._history[:-DCM_TRAIL_POINTS]
            if len(self._history) >= 2:
                self._trail.points = _segments(np.array(self._history), closed=False)
                self._trail.visible = True
        region = np.asarray(snap.capture_one_step, float).reshape(-1, 2)
        self.region_drawn = region
        if len(region) < 3:
            self._outline.visible = self._fill.visible = False
            return
        region = region[:MAX_REGION_VERTICES]
        points = np.column_stack([region, np.full(len(region), REGION_LIFT_M)])
        self._outline.points = _segments(points, closed=True)
        padded = np.vstack([points, np.repeat(points[-1:], MAX_REGION_VERTICES - len(points),
                                              axis=0)])
        self._fill.vertices = padded.astype(np.float32)
        self._outline.visible = self._fill.visible = True
