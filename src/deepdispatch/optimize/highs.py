"""Solve a linopy model with HiGHS and read back status, objective, bound and gap."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import highspy
import linopy

__all__ = ["SolveInfo", "solve_highs", "solver_version", "check_solver_options"]


@cache
def solver_version() -> str:
    """``HiGHS <major.minor.patch>`` of the linked highspy."""
    h = highspy.Highs()
    return f"HiGHS {h.version()}"


@dataclass(frozen=True)
class SolveInfo:
    """Solver outcome. objective/bound in the model's units (dollars), seconds wall time."""

    termination: str  # linopy termination condition: optimal, time_limit, infeasible, ...
    has_solution: bool
    objective: float
    bound: float
    gap: float
    seconds: float


def check_solver_options(time_limit_s: float, mip_rel_gap: float, threads: int, seed: int) -> None:
    """Raise ValueError for a nonsensical solver option."""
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
) -> SolveInfo:
    """Solve the (maximisation) model ``m`` in place with HiGHS' direct API.

    ``log_file``: where HiGHS writes its log (nothing is printed to the console);
    ``highs_options``: further HiGHS options (e.g. ``mip_max_improving_sols``).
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
    status, condition = m.solve(solver_name="highs", io_api="direct", progress=False, **opts)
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
