"""The proxsuite solvers of a WholeBodyQP (walking.qp) and their warm-start state, for
checkpoints (walking.checkpoint): what a solver carries from one solve to the next, how
to read it and how to put it back.

proxsuite's dense solver keeps x, y, z, the proximal parameters mu_eq, mu_in, rho and the
inverses of mu (updated by multiplication, so not 1/mu: only its JSON, Results'
__getstate__, reads them), and the Ruiz scaling computed once at `init` from that
problem's data (not readable at all). So a solver keeps the data of its init
(`genesis`), and a restore calls `init` again with it, then puts the Results back.
"""

from __future__ import annotations

import itertools
import json
import uuid
from collections.abc import Callable

import numpy as np
import proxsuite

from walking.checkpoint import CheckpointError, ResultsState, SolverState

NewSolver = Callable[[int, int], "proxsuite.proxqp.dense.QP"]


# Names a solver's state in checkpoints: (this process, a serial number). A solver keeps
# its token while only its own solves change it; a restore that re-initializes it gives
# it a new one.
_PROCESS = uuid.uuid4().hex
_SERIAL = itertools.count()


def new_token() -> tuple[str, int]:
    return (_PROCESS, next(_SERIAL))


def proximal(results: proxsuite.proxqp.Results) -> tuple[float, float, float]:
    info = results.info
    return (info.mu_eq, info.mu_in, info.rho)


def results_state(solver: Solver) -> ResultsState:
    """The solver's Results now (checkpoint.ResultsState): proxsuite's JSON when mu or rho
    changed since the solver's last JSON (or there is none), else that JSON and the
    vectors. Same mu means same inverses: proxsuite moves mu and its inverse together
    by fixed factors from two starting pairs (its defaults, its cold reset), whose
    chains never share a value, and clamps both at the same bounds."""
    results = solver.qp.results
    now = proximal(results)
    if solver.json is None or solver.json[1] != now:
        solver.json = (results.__getstate__(), now)
        return ResultsState(solver.json[0])
    return ResultsState(solver.json[0], results.x.copy(), results.y.copy(),
                        results.z.copy(), results.se.copy(), results.si.copy())


def results_from_state(state: ResultsState) -> proxsuite.proxqp.Results:
    """proxsuite Results from a ResultsState, in this process's build of proxsuite (a
    pickled Results would name its build's module, proxsuite_pywrap_avx512 or another,
    and loading it in a process running another build aborts that process: nanobind
    refuses the second registration)."""
    text = state.base
    if state.x is not None:
        data = json.loads(text)
        fields = data["value0"]
        for name in ("x", "y", "z", "se", "si"):
            values = getattr(state, name)
            field = fields[f"results.{name}"]
            if field["rows"] != len(values):
                raise CheckpointError(f"results.{name}: {len(values)} values for "
                                      f"{field['rows']} rows")
            for i, value in enumerate(values.tolist()):
                field[f"value{i}"] = value  # repr: read back exactly by proxsuite
        text = json.dumps(data)
    results_type = proxsuite.proxqp.Results
    results = results_type.__new__(results_type)
    results.__setstate__(text)
    return results


def genesis(args: tuple[np.ndarray, ...], kwargs: dict[str, np.ndarray]
             ) -> tuple[tuple[np.ndarray, ...], dict[str, np.ndarray]]:
    """Copies of a solver's init data (its Ruiz scaling is computed from them)."""
    return tuple(np.array(a) for a in args), {k: np.array(v) for k, v in kwargs.items()}


class Solver:
    """A proxsuite solver shared by the subproblems of one size."""

    def __init__(self, qp: proxsuite.proxqp.dense.QP, n_in: int) -> None:
        self.qp = qp
        self.n_in = n_in
        self.initialized = False
        # For checkpoints: the data of its init, its solves since, which state it holds,
        # its Results as last taken (solves then, state) and its last proxsuite JSON
        # (with the mu_eq, mu_in, rho it had then).
        self.genesis: tuple[tuple[np.ndarray, ...], dict[str, np.ndarray]] | None = None
        self.solves = 0
        self.token = new_token()
        self.captured: tuple[int, ResultsState] | None = None
        self.json: tuple[str, tuple[float, float, float]] | None = None


def solver_states(solvers: dict[int, Solver]) -> tuple[SolverState, ...]:
    """Each solver's state, by size. A solver's Results are taken again only when it
    solved since the last time (the loop solves one or two of them per tick;
    `results_state`); the init data are shared, never copied again."""
    out = []
    for n, solver in solvers.items():
        results = None
        if solver.initialized:
            if solver.captured is None or solver.captured[0] != solver.solves:
                solver.captured = (solver.solves, results_state(solver))
            results = solver.captured[1]
        out.append(SolverState(n, solver.n_in, solver.initialized, solver.genesis,
                               results, solver.token, solver.solves))
    return tuple(out)


def restore_solvers(current: dict[int, Solver], spare: dict[int, list[Solver]],
                    saved_states: tuple[SolverState, ...], new_solver: NewSolver,
                    fresh: Callable[[Solver], None]) -> dict[int, Solver]:
    """The solvers of `saved_states`, by size, made from the `current` ones.

    A solver untouched since the checkpoint (same token, same solves) is kept as it is;
    any other is re-initialized with its init data (so proxsuite recomputes the same Ruiz
    scaling) and given the saved Results. The same proxsuite object is reused where there
    is one: its buffers stay where they were, which is what makes the AVX builds repeat
    themselves (walking.checkpoint). Solvers the checkpoint has no size for are made
    `fresh` and kept in `spare` for the next subproblem of their size."""
    solvers: dict[int, Solver] = {}
    saved_sizes = {saved.n for saved in saved_states}
    for n, unused in current.items():
        if n not in saved_sizes:
            fresh(unused)
            spare.setdefault(n, []).append(unused)
    for saved in saved_states:
        solver = current.get(saved.n)
        if solver is not None and (solver.token, solver.solves) == (saved.token,
                                                                    saved.solves):
            solvers[saved.n] = solver
            continue
        if solver is None:
            kept = spare.get(saved.n)
            solver = kept.pop() if kept else Solver(new_solver(saved.n, saved.n_in),
                                                    saved.n_in)
        elif not saved.initialized:
            fresh(solver)
        if saved.initialized:
            if saved.genesis is None or saved.results is None:
                raise CheckpointError(f"solver of {saved.n} unknowns: no init data")
            args, kwargs = saved.genesis
            solver.qp.init(*args, **kwargs)
            solver.qp.results = results_from_state(saved.results)
            solver.initialized = True
            solver.genesis = saved.genesis
            solver.captured = (saved.solves, saved.results)
            solver.json = (saved.results.base, proximal(solver.qp.results))
        solver.solves = saved.solves
        solver.token = new_token()
        solvers[saved.n] = solver
    return solvers


def make_fresh(solver: Solver, fresh_results: dict[int, str], new_solver: NewSolver
               ) -> None:
    """Give a used solver a new solver's Results and mark it uninitialized: its next
    init then works as a new solver's (the init cleans proxsuite's workspace and
    recomputes the scaling; only the Results would survive it). `fresh_results` caches
    a new solver's Results JSON by size."""
    n = solver.qp.model.dim
    if n not in fresh_results:
        fresh_results[n] = new_solver(n, solver.n_in).results.__getstate__()
    solver.qp.results = results_from_state(ResultsState(fresh_results[n]))
    solver.initialized = False
    solver.genesis = solver.captured = solver.json = None
    solver.solves = 0
    solver.token = new_token()
