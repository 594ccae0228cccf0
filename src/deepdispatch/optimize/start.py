"""MIP starts for the flow model: a feasible arc flow from a simple plan.

``solve_flow(..., start="greedy")`` (:func:`deepdispatch.optimize.flow.solve_flow`) hands
HiGHS the greedy baseline's plan mapped onto the graph (:func:`start_flow`; run on the
modelled batteries, so it is feasible for a discretised model too, see
:mod:`deepdispatch.optimize.discretise`) as its first incumbent (:func:`start_values`)
and returns a plan never worse than it. The study's cases solve to optimality in about a
second without one, so the study's rule passes none; the scale benchmark
(``benchmarks/bench_scale.py``) uses it, where a time-limited solve must never end below
the greedy plan. The scale stage's optimiser starts instead from the rolling horizon's
committed flow (:mod:`deepdispatch.optimize.rolling`), handed to ``solve_flow`` as an arc
flow.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from deepdispatch.baselines import greedy_actions
from deepdispatch.dynamics import BATTERY_TOL_KWH, RECHARGE, resolve_pads
from deepdispatch.instance import Instance
from deepdispatch.optimize.discretise import route_energy_kwh
from deepdispatch.optimize.graph import FLIGHT_ARC, RECHARGE_ARC, SOURCE_ARC, WAIT_ARC, Graph
from deepdispatch.optimize.result import OptimizeError
from deepdispatch.plans import initial_placement

if TYPE_CHECKING:  # the flow model only as a type: deepdispatch.optimize.flow imports this module
    from deepdispatch.optimize.flow import FlowModel

__all__ = ["START_POLICIES", "start_flow", "start_values"]

START_POLICIES = ("greedy", "wait")


def _trip_flights(inst: Instance, graph: Graph, flow: np.ndarray) -> np.ndarray:
    """Flights per (t, origin, destination), flat index t*(M+1)^2 + j*(M+1) + k."""
    g = graph
    size = inst.M + 1
    fl = (g.arc_kind == FLIGHT_ARC) & (flow > 0)
    F = np.zeros(inst.T * size * size)
    np.add.at(F, g.arc_t[fl] * size * size + g.arc_from[fl] * size + g.arc_dest[fl], flow[fl])
    return F


def start_flow(
    inst: Instance, graph: Graph, policy: str = "greedy", placement: np.ndarray | None = None
) -> np.ndarray:
    """A feasible integer arc flow of ``graph`` (a MIP start): the plan of ``policy``.

    On the exact graph the greedy flow is the greedy baseline's plan, and its
    :func:`~deepdispatch.optimize.decompose.flow_objective` that plan's replayed profit.

    Parameters
    ----------
    inst : Instance
        The instance.
    graph : Graph
        The graph the flow is of (exact or discretised).
    policy : str
        ``"wait"`` (every aircraft waits: profit 0) or ``"greedy"`` (the greedy baseline of
        :mod:`deepdispatch.baselines`, run closed-loop on the *modelled* batteries: it
        decides from battery B_max - g of its graph node, a flight the model does not allow
        (rounded-up energy over the battery) becomes a wait, SPEC rule 2 resolves the pads).
    placement : numpy.ndarray, optional
        (N,) initial vertiport ids (default :func:`deepdispatch.plans.default_placement`).

    Returns
    -------
    numpy.ndarray
        (n_arcs,) int64 arc counts of the plan.

    Raises
    ------
    OptimizeError
        For an unknown policy, or a plan that leaves the graph.
    """

    if policy not in START_POLICIES:
        raise OptimizeError(f"unknown start policy {policy!r}; expected one of "
                            f"{list(START_POLICIES)}")
    g = graph
    loc = initial_placement(inst, placement)
    energy = route_energy_kwh(inst, g.energy_step_kwh, g.rounding or "up")
    size = inst.M + 1
    flow = np.zeros(g.n_arcs, dtype=np.int64)
    # source arc and its head node per vertiport
    src = np.nonzero(g.arc_kind == SOURCE_ARC)[0]
    src_of = np.full(size, -1, dtype=np.int64)
    src_of[g.arc_dest[src]] = src
    np.add.at(flow, src_of[loc], 1)
    node = g.arc_head[src_of[loc]]
    # moving arcs sorted by (tail, kind, destination)
    mv = np.nonzero(g.arc_tail >= 0)[0]
    akey = (g.arc_tail[mv] * 4 + g.arc_kind[mv]) * size + g.arc_dest[mv]
    order = np.argsort(akey, kind="stable")
    akey, mv = akey[order], mv[order]
    bmax = inst.battery_kwh
    for t in range(inst.T):
        gval = g.node_g[node]
        if policy == "greedy":
            a = greedy_actions(inst, t, loc, bmax - gval)
            requested = (a != RECHARGE) & (a != loc)
            dest = np.where(requested, a, loc)
            valid = (requested & inst.feasible[loc, dest]
                     & (bmax - gval >= energy[loc, dest] - BATTERY_TOL_KWH))
            flying = resolve_pads(inst, loc, dest, valid)
            charging = (a == RECHARGE) & (gval > 0)
        else:
            dest = loc
            flying = charging = np.zeros(inst.N, dtype=bool)
        kind = np.where(flying, FLIGHT_ARC, np.where(charging, RECHARGE_ARC, WAIT_ARC))
        end = np.where(flying, dest, loc)
        want = (node * 4 + kind) * size + end
        pos = np.searchsorted(akey, want)
        if (pos >= akey.size).any() or (akey[np.minimum(pos, akey.size - 1)] != want).any():
            raise OptimizeError(f"{inst.source}: the {policy} start left the graph at step {t}")
        arcs = mv[pos]
        np.add.at(flow, arcs, 1)
        node = g.arc_head[arcs]
        loc = end
    return flow


def start_values(inst: Instance, fm: FlowModel, flow: np.ndarray) -> dict[str, np.ndarray]:
    """Values of every model variable for an integer arc flow (w = min(d, C F)).

    Parameters
    ----------
    inst : Instance
        The instance of the model.
    fm : FlowModel
        The model.
    flow : numpy.ndarray
        (n_arcs,) integer arc flow of the model's graph.

    Returns
    -------
    dict[str, numpy.ndarray]
        ``{"x": arc counts, "w": passengers per trip}`` (``w`` only when the model has
        passenger variables), the ``start`` of :func:`deepdispatch.optimize.highs.solve_highs`.
    """
    vals = {"x": flow.astype(float)}
    if fm.w is not None:
        F = _trip_flights(inst, fm.graph, flow)
        vals["w"] = np.minimum(inst.demand.reshape(-1)[fm.trip_keys],
                               inst.capacity * F[fm.trip_keys])
    return vals
