"""Benchmark optimiser (SPEC section 6, OPT): the exact optimum of SPEC section 4.

:func:`solve` builds the aggregated integer-flow model of
:mod:`deepdispatch.optimize.flow` with linopy, solves it with HiGHS, decomposes the
flow into per-aircraft actions and replays them through
:func:`deepdispatch.dynamics.simulate` (checked to the cent).
:mod:`deepdispatch.optimize.per_aircraft` is an independent per-vehicle model, used to
cross-check the flow model on small instances. Two options of the flow model that only
the scale benchmark uses have modules of their own: the energy discretisation
(:mod:`deepdispatch.optimize.discretise`) and the MIP start
(:mod:`deepdispatch.optimize.start`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from deepdispatch.instance import Instance
from deepdispatch.optimize.result import ABS_GAP_TOL, OptimizeError, OptResult

__all__ = ["solve", "OptResult", "OptimizeError", "ABS_GAP_TOL"]


def solve(
    inst: Instance,
    *,
    time_limit_s: float = 600.0,
    mip_rel_gap: float = 0.0,
    threads: int = 1,
    seed: int = 0,
    energy_step_kwh: float | None = None,
    log_file: str | Path | None = None,
    placement: np.ndarray | None = None,
    start: str | np.ndarray | None = None,
) -> OptResult:
    """Solve ``inst`` (exact unless ``energy_step_kwh`` is given, kWh).

    time_limit_s: solver wall-clock limit (seconds); mip_rel_gap: relative gap at which
    HiGHS stops (0: proven optimum; a bound within one cent also counts as proven);
    threads, seed: HiGHS options; log_file: HiGHS log path; placement: (N,) vertiport
    ids to fix the initial placement to (None: the optimiser chooses it); start: a MIP
    start (None: none, the study's cases need none; else see
    :func:`deepdispatch.optimize.flow.solve_flow`). A time-out returns the best plan found
    with ``optimal=False``, its status and gap.
    """
    # linopy and xarray take about 2 s to import: modules that need only OptimizeError or
    # OptResult from this package do not load them
    from deepdispatch.optimize.flow import solve_flow

    return solve_flow(
        inst, time_limit_s=time_limit_s, mip_rel_gap=mip_rel_gap, threads=threads, seed=seed,
        energy_step_kwh=energy_step_kwh, log_file=log_file, placement=placement, start=start,
    )
