"""The compiler's settings for the control loop's per-tick kernels, in one place.

At 1 kHz the loop's cost was not arithmetic but the number of numpy calls: each costs a
microsecond or more once the physics step has run in between (cold caches), and
assembling the QP alone took about 25 of them. So the per-tick pieces of math (the task
rows, the frames' Jacobians and drifts, the QP's data, the log row...) are each written
once, as plain array code beside the concept they compute, and compiled with numba:
`@compiled` on the function. Each is the one definition of its math (the tests check
them against finite differences, round trips and the QP's full form, not against a
copy).

Compiled on first use, once per machine (a few seconds), and cached next to the source
file (numba's `cache=True`).
"""

from __future__ import annotations

from numba import njit

# nopython mode, cached on disk: the settings of every kernel of the project.
compiled = njit(cache=True)
