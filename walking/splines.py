"""Cubic Hermite splines, time-scaled to any duration.

On the unit interval, H(s) = h00(s) p0 + h10(s) m0 + h01(s) p1 + h11(s) m1 with
h00 = 2s^3 - 3s^2 + 1, h10 = s^3 - 2s^2 + s, h01 = -2s^3 + 3s^2, h11 = s^3 - s^2.
Over a duration T, s = t / T and the tangents are velocities times T, so
p(t) = H(t/T), p'(t) = H'(s) / T, p''(t) = H''(s) / T^2.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def hermite_basis_matrix(s: float) -> np.ndarray:
    """Rows h, dh/ds, d2h/ds2 of the basis (h00, h10, h01, h11) at s, 3 x 4."""
    s2, s3 = s * s, s * s * s
    return np.array([
        [2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2],
        [6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s],
        [12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2],
    ])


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
    _scale: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.duration_s > 0:
            raise ValueError(f"duration_s = {self.duration_s!r} must be > 0")
        T = self.duration_s
        # Rows p0, m0 = v0 T, p1, m1 = v1 T: the Hermite form's control values.
        object.__setattr__(self, "_control", np.vstack([self.p0, self.v0 * T, self.p1,
                                                        self.v1 * T]))
        object.__setattr__(self, "_scale", np.array([[1.0], [1.0 / T], [1.0 / (T * T)]]))

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) at time t in [0, duration_s]:
        p = H(s), p' = H'(s) / T, p'' = H''(s) / T^2 with s = t / T."""
        T = self.duration_s
        if t < 0.0:
            return self.p0.copy(), np.zeros_like(self.p0), np.zeros_like(self.p0)
        if t > T:
            return self.p1.copy(), np.zeros_like(self.p1), np.zeros_like(self.p1)
        pos, vel, acc = (hermite_basis_matrix(t / T) @ self._control) * self._scale
        return pos, vel, acc

    def positions(self, ts: np.ndarray) -> np.ndarray:
        """Positions at many times at once (for drawing), (len(ts), 3); held outside."""
        s = np.clip(np.asarray(ts, dtype=float) / self.duration_s, 0.0, 1.0)[:, None]
        s2, s3 = s * s, s * s * s
        basis = np.hstack([2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2])
        return basis @ self._control
