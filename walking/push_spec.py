"""A push given on the command line: `--push AT_S:IMPULSE_NS:DIRECTION_DEG`.

Light on purpose (no simulator import): the CLI parses pushes before it loads the rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from walking.errors import ParameterError
from walking.params import PUSH_DURATION_S

PUSH_TIME_MAX_S = 600.0  # the CLI's --max-time bound [s]
PUSH_IMPULSE_MAX_NS = 100.0  # 3.5 m/s for the 28 kg robot [N s]
PUSH_SPEC_FORMAT = "AT_S:IMPULSE_NS:DIRECTION_DEG"


@dataclass(frozen=True)
class PushSpec:
    """A push at sim time `at_s` [s]: `impulse_ns` [N s] on the pelvis, spread over
    PUSH_DURATION_S, horizontal, toward `direction_deg` in the world frame (0 = +x,
    90 = +y)."""

    at_s: float
    impulse_ns: float
    direction_deg: float

    @property
    def impulse_world_ns(self) -> np.ndarray:
        a = math.radians(self.direction_deg)
        return self.impulse_ns * np.array([math.cos(a), math.sin(a), 0.0])

    @classmethod
    def parse(cls, text: str) -> PushSpec:
        """From "AT_S:IMPULSE_NS:DIRECTION_DEG" (e.g. "0.925:10:90"); ParameterError names
        the bad part and what is allowed."""
        parts = str(text).split(":")
        if len(parts) != 3:
            raise ParameterError(f"push {text!r}: expected {PUSH_SPEC_FORMAT}, e.g. 0.9:10:90")
        try:
            at_s, impulse, direction = (float(x) for x in parts)
        except ValueError:
            raise ParameterError(f"push {text!r}: {PUSH_SPEC_FORMAT} must be three numbers"
                                 ) from None
        if not (math.isfinite(at_s) and 0.0 <= at_s <= PUSH_TIME_MAX_S):
            raise ParameterError(f"push {text!r}: AT_S = {parts[0]} is outside "
                                 f"[0, {PUSH_TIME_MAX_S:g}] s")
        if not (math.isfinite(impulse) and 0.0 <= impulse <= PUSH_IMPULSE_MAX_NS):
            raise ParameterError(f"push {text!r}: IMPULSE_NS = {parts[1]} is outside "
                                 f"[0, {PUSH_IMPULSE_MAX_NS:g}] N s")
        if not (math.isfinite(direction) and -360.0 <= direction <= 360.0):
            raise ParameterError(f"push {text!r}: DIRECTION_DEG = {parts[2]} is outside "
                                 "[-360, 360] deg")
        return cls(at_s, impulse, direction)

    def __str__(self) -> str:
        return (f"{self.impulse_ns:g} N s toward {self.direction_deg:g} deg at "
                f"t = {self.at_s:g} s (over {PUSH_DURATION_S:g} s)")
