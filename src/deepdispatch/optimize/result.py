"""The result of one optimiser run (:class:`OptResult`) and the optimiser's errors."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from deepdispatch.dynamics import Trajectory

__all__ = ["OptResult", "OptimizeError", "ABS_GAP_TOL"]

ABS_GAP_TOL = 0.01  # dollars: a solution whose bound is within one cent is proven optimal


class OptimizeError(ValueError):
    """Bad input for the optimiser, or a solution that does not replay exactly."""


@dataclass
class OptResult:
    """One solve. Money in dollars, times in wall-clock seconds.

    Attributes
    ----------
    objective : float
        The model's objective value (profit, $) of the best solution, NaN if none.
    bound : float
        The solver's proven upper bound on the model's profit ($).
    gap : float
        Relative gap (bound - objective) / |objective| (0 when proven optimal).
    status : str
        ``optimal`` (proven, exact energy), ``optimal_discretised`` (proven optimum of the
        discretised model, see :mod:`deepdispatch.optimize.flow`), or the solver's
        termination (``time_limit``, ``infeasible``, ...).
    optimal : bool
        True only for a proven optimum of the exact problem of SPEC section 4.
    placement : numpy.ndarray or None
        (N,) initial vertiport ids (non-decreasing: aircraft are numbered in increasing
        vertiport order).
    actions : numpy.ndarray or None
        (T, N) paper action codes.
    trajectory : Trajectory or None
        :func:`deepdispatch.dynamics.simulate` replay of the plan (None if no plan).
    build_seconds : float
        Wall time of building the model.
    solve_seconds : float
        Wall time of the solver run.
    solver_version : str
        ``HiGHS <version>``.
    formulation : str
        ``flow`` or ``per_aircraft``.
    threads : int
        HiGHS threads.
    seed : int
        HiGHS random seed.
    energy_step_kwh : float or None
        The energy discretisation step (kWh); None for the exact model.
    stats : dict[str, Any]
        Model size and MIP-start details (the flow model's nodes, arcs, energy states,
        variables, start, ...).
    replay_profit : float or None
        The replayed profit ($), equal to ``objective`` within a cent for an exact model
        (checked), at least ``objective`` for the conservative discretisation.
    """

    objective: float
    bound: float
    gap: float
    status: str
    optimal: bool
    placement: np.ndarray | None
    actions: np.ndarray | None
    trajectory: Trajectory | None
    build_seconds: float
    solve_seconds: float
    solver_version: str
    formulation: str = "flow"
    threads: int = 1
    seed: int = 0
    energy_step_kwh: float | None = None
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def replay_profit(self) -> float | None:
        """The replayed profit ($) of the plan, None without a plan."""
        return None if self.trajectory is None else self.trajectory.total_profit

    def summary(self) -> str:
        """One human-readable line: profit, status, bound, gap and times.

        Returns
        -------
        str
            The line.
        """
        prof = "n/a" if self.replay_profit is None else f"${self.replay_profit:,.2f}"
        disc = "" if self.energy_step_kwh is None else f", energy step {self.energy_step_kwh} kWh"
        return (
            f"profit {prof} (objective {self.objective:,.4f}, bound {self.bound:,.4f}, "
            f"gap {self.gap:.3g}); status {self.status}; build {self.build_seconds:.2f} s, "
            f"solve {self.solve_seconds:.2f} s; {self.solver_version}, threads {self.threads}, "
            f"seed {self.seed}; formulation {self.formulation}{disc}"
        )
