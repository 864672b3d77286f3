"""Cubic Hermite splines, time-scaled to any duration.

On the unit interval, H(s) = h00(s) p0 + h10(s) m0 + h01(s) p1 + h11(s) m1 with
h00 = 2s^3 - 3s^2 + 1, h10 = s^3 - 2s^2 + s, h01 = -2s^3 + 3s^2, h11 = s^3 - s^2.
Over a duration T, s = t / T and the tangents are velocities times T, so
p(t) = H(t/T), p'(t) = H'(s) / T, p''(t) = H''(s) / T^2.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from walking import kernels


@dataclass(frozen=True)
class CubicHermite:
    """A vector cubic Hermite segment from p0 (velocity v0) to p1 (velocity v1) in duration_s.

    Evaluation outside [0, duration_s] holds the end points with zero velocity and
    acceleration.
    """

    p0: np.ndarray
    v0: np.ndarray
    p1: np.ndarray
    v1: np.ndarray
    duration_s: float
    _control: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.duration_s > 0:
            raise ValueError(f"duration_s = {self.duration_s!r} must be > 0")
        T = self.duration_s
        # Rows p0, m0 = v0 T, p1, m1 = v1 T: the Hermite form's control values.
        object.__setattr__(self, "_control", np.vstack([self.p0, self.v0 * T, self.p1,
                                                        self.v1 * T]))

    @property
    def control(self) -> np.ndarray:
        """(4, d): rows p0, v0 T, p1, v1 T (what walking.kernels evaluates)."""
        return self._control

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) at time t in [0, duration_s]:
        p = H(s), p' = H'(s) / T, p'' = H''(s) / T^2 with s = t / T (walking.kernels)."""
        pos, vel, acc = kernels.hermite_evaluate(self._control, self.duration_s, t)
        return pos, vel, acc

    def positions(self, ts: np.ndarray) -> np.ndarray:
        """Positions at many times at once (for drawing), (len(ts), 3); held outside."""
        return kernels.hermite_samples(self._control, self.duration_s,
                                       np.asarray(ts, dtype=float))[:, 0]
