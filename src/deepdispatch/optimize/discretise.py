"""Energy discretisation of the flow model (large cases only: the scale benchmark).

The exact graph of :mod:`deepdispatch.optimize.flow` has one node per reachable energy
used since the last full charge, g. Incommensurate route energies can make the number of
g values grow combinatorially (about (#routes)^(flights per charge)). With
``energy_step_kwh = D`` the energy used is counted in whole units of D: each flight's
energy is rounded *up* to a multiple of D (``rounding="up"``, conservative) or *down*
(``"down"``, optimistic), so g takes at most floor(B_max / D) + 1 values per vertiport.
Rounding up only forbids flights and over-states charging costs, so the plan is
feasible for the true dynamics and its replayed profit is >= the model's objective;
rounding down (with prices >= 0) relaxes both, so its optimum is >= the true optimum.
The pair brackets the true optimum; the study's 36 cases are always solved exact
(``energy_step_kwh=None``).

The error bound is a posteriori: the true optimum lies in [replayed profit of the
conservative plan, HiGHS' bound on the optimistic model], and every such interval (any D)
is valid, so the tightest is [max of the lower ends, min of the upper ends]. There is
no useful a priori bound: each modelled flight energy is within D kWh of the true one,
but rounding up can forbid a flight outright. Where exactness stops being affordable
(``benchmarks/bench_scale.py``, T = 48): M = 5 (20 routes) has at most 11 energy states
per (t, vertiport) and ~5,800 arcs for any N, solved exact in about a second; at M = 10
(90 routes) the exact graph passes 300,000 arcs by step 18, at M = 20 (330 routes) by
step 6, so those sizes are discretised.

What lives here is the one discretisation-specific computation, the modelled flight
energies (:func:`route_energy_kwh`). The options themselves (``energy_step_kwh``,
``rounding``) stay on :func:`deepdispatch.optimize.graph.build_graph` and
:func:`deepdispatch.optimize.flow.solve_flow`: the graph records them (the MIP start of
:mod:`deepdispatch.optimize.start` rebuilds the modelled batteries from them) and the
solve's meaning depends on them (status ``optimal_discretised``, the replay check's
direction), so they cannot leave the model without splitting ``solve_flow`` in two.
"""

from __future__ import annotations

import numpy as np

from deepdispatch.instance import Instance
from deepdispatch.optimize.result import OptimizeError

__all__ = ["route_energy_kwh"]


def route_energy_kwh(inst: Instance, energy_step_kwh: float | None, rounding: str) -> np.ndarray:
    """Modelled flight energy per route (kWh), shape (M+1, M+1).

    Parameters
    ----------
    inst : Instance
        The instance whose route energies ``inst.energy_kwh`` are rounded.
    energy_step_kwh : float or None
        None for the true energies ``inst.energy_kwh``, else the step D (kWh, > 0) to
        whose multiples each energy is rounded.
    rounding : str
        "up" or "down": which way each energy is rounded (ignored when
        ``energy_step_kwh`` is None).

    Returns
    -------
    numpy.ndarray
        (M+1, M+1) flight energy per route (kWh) as modelled.

    Raises
    ------
    OptimizeError
        When ``energy_step_kwh`` is not > 0 or ``rounding`` is neither "up" nor "down".
    """
    e = inst.energy_kwh
    if energy_step_kwh is None:
        return e
    d = float(energy_step_kwh)
    if not d > 0:
        raise OptimizeError(f"energy_step_kwh must be > 0 kWh, got {energy_step_kwh}")
    if rounding == "up":
        units = np.ceil(e / d - 1e-9)
    elif rounding == "down":
        units = np.floor(e / d + 1e-9)
    else:
        raise OptimizeError(f"rounding must be 'up' or 'down', got {rounding!r}")
    return units * d
