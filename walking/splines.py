"""Cubic Hermite splines, time-scaled to any duration.

On the unit interval, H(s) = h00(s) p0 + h10(s) m0 + h01(s) p1 + h11(s) m1 with
h00 = 2s^3 - 3s^2 + 1, h10 = s^3 - 2s^2 + s, h01 = -2s^3 + 3s^2, h11 = s^3 - s^2.
Over a duration T, s = t / T and the tangents are velocities times T, so
p(t) = H(t/T), p'(t) = H'(s) / T, p''(t) = H''(s) / T^2.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from walking.jit import compiled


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
        """(4, d): rows p0, v0 T, p1, v1 T (what the kernels below evaluate)."""
        return self._control

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) at time t in [0, duration_s]:
        p = H(s), p' = H'(s) / T, p'' = H''(s) / T^2 with s = t / T (hermite_evaluate); held
        at rest outside [0, duration_s]."""
        pos, vel, acc = hermite_evaluate(self._control, self.duration_s, t)
        return pos, vel, acc

    def positions(self, ts: np.ndarray) -> np.ndarray:
        """Positions at many times at once (for drawing), (len(ts), 3); held outside."""
        return hermite_samples(self._control, self.duration_s,
                                       np.asarray(ts, dtype=float))[:, 0]


# ---------------------------------------------------------------------------- compiled
@compiled
def _hermite_at(control: np.ndarray, duration_s: float, t: float, out: np.ndarray) -> None:
    """Rows position, velocity, acceleration of a cubic Hermite segment at time t into
    `out` (3, d); held (zero velocity and acceleration) outside [0, duration_s].

    control: rows p0, m0 = v0 T, p1, m1 = v1 T. On s = t / T the basis is
    h00 = 2s^3 - 3s^2 + 1, h10 = s^3 - 2s^2 + s, h01 = -2s^3 + 3s^2, h11 = s^3 - s^2;
    p = H(s), p' = H'(s) / T, p'' = H''(s) / T^2.
    """
    T = duration_s
    d = control.shape[1]
    if t < 0.0 or t > T:
        end = 0 if t < 0.0 else 2
        for j in range(d):
            out[0, j] = control[end, j]
            out[1, j] = 0.0
            out[2, j] = 0.0
        return
    s = t / T
    s2, s3 = s * s, s * s * s
    basis = ((2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2),
             (6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s),
             (12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2))
    scale = (1.0, 1.0 / T, 1.0 / (T * T))
    for row in range(3):
        b = basis[row]
        for j in range(d):
            out[row, j] = (b[0] * control[0, j] + b[1] * control[1, j] + b[2] * control[2, j]
                           + b[3] * control[3, j]) * scale[row]


@compiled
def hermite_samples(control: np.ndarray, duration_s: float, ts: np.ndarray) -> np.ndarray:
    """(len(ts), 3, d): position, velocity, acceleration at many times (_hermite_at)."""
    out = np.empty((ts.shape[0], 3, control.shape[1]))
    for i in range(ts.shape[0]):
        _hermite_at(control, duration_s, ts[i], out[i])
    return out


@compiled
def hermite_evaluate(control: np.ndarray, duration_s: float, t: float) -> np.ndarray:
    """(3, d): position, velocity and acceleration at t (see _hermite_at)."""
    out = np.empty((3, control.shape[1]))
    _hermite_at(control, duration_s, t, out)
    return out
