"""Solve a linopy model with HiGHS and read back status, objective, bound and gap."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import highspy
import linopy
import numpy as np

__all__ = ["SolveInfo", "solve_highs", "solver_version", "check_solver_options"]


@cache
def solver_version() -> str:
    """The version of the linked highspy.

    Returns
    -------
    str
        ``HiGHS <major.minor.patch>``.
    """
    h = highspy.Highs()
    return f"HiGHS {h.version()}"


@dataclass(frozen=True)
class SolveInfo:
    """Solver outcome. objective/bound in the model's units (dollars), seconds wall time.

    Attributes
    ----------
    termination : str
        linopy's termination condition: ``optimal``, ``time_limit``, ``infeasible``, ...
    has_solution : bool
        Whether HiGHS holds a feasible solution.
    objective : float
        The solution's objective (dollars), NaN without one.
    bound : float
        HiGHS' MIP dual bound (dollars).
    gap : float
        Relative gap |bound - objective| / max(|objective|, 1e-9); inf without a solution
        or a finite bound.
    seconds : float
        Wall time of the solve.
    """

    termination: str  # linopy termination condition: optimal, time_limit, infeasible, ...
    has_solution: bool
    objective: float
    bound: float
    gap: float
    seconds: float


def check_solver_options(time_limit_s: float, mip_rel_gap: float, threads: int, seed: int) -> None:
    """Raise ValueError for a nonsensical solver option.

    Parameters
    ----------
    time_limit_s : float
        Solver wall-clock limit (seconds), > 0.
    mip_rel_gap : float
        Relative gap at which HiGHS stops, in [0, 1].
    threads : int
        HiGHS threads, >= 1.
    seed : int
        HiGHS random seed, >= 0.

    Raises
    ------
    ValueError
        When an option is out of its range.
    """
    if not (time_limit_s > 0):
        raise ValueError(f"time_limit_s must be > 0 seconds, got {time_limit_s}")
    if not (0.0 <= mip_rel_gap <= 1.0):
        raise ValueError(f"mip_rel_gap must be in [0, 1], got {mip_rel_gap}")
    if int(threads) < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")
    if int(seed) < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")


def solve_highs(
    m: linopy.Model,
    *,
    time_limit_s: float,
    mip_rel_gap: float,
    threads: int,
    seed: int,
    log_file: str | Path | None = None,
    highs_options: dict | None = None,
    start: dict[str, np.ndarray] | None = None,
) -> SolveInfo:
    """Solve the (maximisation) model ``m`` in place with HiGHS' direct API.

    Parameters
    ----------
    m : linopy.Model
        The model; its solution is assigned to it.
    time_limit_s : float
        Solver wall-clock limit (seconds).
    mip_rel_gap : float
        Relative gap at which HiGHS stops (0: proven optimum).
    threads : int
        HiGHS threads.
    seed : int
        HiGHS random seed.
    log_file : str or Path, optional
        Where HiGHS writes its log (folder created; nothing is printed); None: no log.
    highs_options : dict, optional
        Further HiGHS options (e.g. ``mip_max_improving_sols``), overriding the above.
    start : dict[str, numpy.ndarray], optional
        A MIP start, ``{variable name: values}`` (flat, in the variable's label order) for
        every variable of ``m``. linopy's ``Model.solve`` cannot pass one, so the model is
        then built through linopy's solver API (the same direct HiGHS build) and the start
        handed to ``Highs.setSolution``; HiGHS keeps it as first incumbent if feasible.

    Returns
    -------
    SolveInfo
        Termination, objective, bound, gap and wall time.

    Raises
    ------
    ValueError
        For a nonsensical solver option, or a start that lacks a variable or a column.
    RuntimeError
        When HiGHS rejects the MIP start.
    """
    check_solver_options(time_limit_s, mip_rel_gap, threads, seed)
    opts = dict(
        time_limit=float(time_limit_s),
        mip_rel_gap=float(mip_rel_gap),
        mip_abs_gap=1e-6,
        threads=int(threads),
        random_seed=int(seed),
        log_to_console=False,
        output_flag=log_file is not None,
    )
    opts.update(highs_options or {})
    if log_file is not None:
        Path(log_file).parent.mkdir(parents=True, exist_ok=True)
        opts["log_file"] = str(log_file)
    t0 = time.perf_counter()
    if start is None:
        status, condition = m.solve(solver_name="highs", io_api="direct", progress=False, **opts)
    else:
        status, condition = _solve_with_start(m, opts, start)
    seconds = time.perf_counter() - t0
    h = m.solver_model
    info = h.getInfo()
    has_solution = int(info.primal_solution_status) == 2  # kSolutionStatusFeasible
    objective = float(info.objective_function_value) if has_solution else math.nan
    bound = float(info.mip_dual_bound)
    if has_solution and math.isfinite(bound):
        gap = abs(bound - objective) / max(abs(objective), 1e-9)
    else:
        gap = math.inf
    return SolveInfo(
        termination=str(condition), has_solution=has_solution, objective=objective,
        bound=bound, gap=gap, seconds=seconds,
    )


def _start_vector(m: linopy.Model, start: dict[str, np.ndarray]) -> np.ndarray:
    """The start as HiGHS column values (columns in linopy's label order)."""
    n_labels = 1 + max(int(v.labels.values.max(initial=-1)) for _, v in m.variables.items())
    by_label = np.full(n_labels, np.nan)
    for name, var in m.variables.items():
        if name not in start:
            raise ValueError(f"MIP start lacks variable {name!r}")
        labels = var.labels.values.reshape(-1)
        vals = np.asarray(start[name], dtype=float).reshape(-1)
        if vals.shape != labels.shape:
            raise ValueError(f"MIP start for {name!r} has {vals.size} values, expected "
                             f"{labels.size}")
        ok = labels >= 0
        by_label[labels[ok]] = vals[ok]
    cols = by_label[m.matrices.vlabels]
    if np.isnan(cols).any():
        raise ValueError("MIP start does not cover every column")
    return cols


def _solve_with_start(m: linopy.Model, opts: dict, start: dict[str, np.ndarray]) -> tuple[str, str]:
    """``m.solve(solver_name="highs", io_api="direct")`` with a MIP start."""
    m.reset_solution()
    m.constraints.sanitize_zeros()
    m.constraints.sanitize_infinities()
    m.solver = None
    solver = linopy.solvers.Solver.from_name(
        "highs", model=m, io_api="direct", options=opts,
        explicit_coordinate_names=False, set_names=False, log_fn=None,
    )
    m.solver = solver
    h = solver.solver_model
    sol = highspy.HighsSolution()
    sol.col_value = _start_vector(m, start).tolist()
    sol.value_valid = True
    if h.setSolution(sol) == highspy.HighsStatus.kError:
        raise RuntimeError("HiGHS rejected the MIP start")
    result = solver.solve()
    return m.assign_result(result)
