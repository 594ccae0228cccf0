"""Decomposition of a solved integer flow into per-aircraft plans, and the flow's profit.

The flow model of :mod:`deepdispatch.optimize.flow` counts aircraft per state; a plan
per aircraft is recovered from its arc flow by :func:`decompose`: aircraft are numbered
in increasing vertiport order at t = 0 (docs/spec.md section 4), and at each step the
aircraft sitting at a node are dealt onto its out-arcs
(:func:`deepdispatch.optimize.graph.deal_step`). :func:`renumber` moves a plan onto
another numbering of the same placement, and :func:`flow_objective` is a flow's profit
with the best passengers, w = min(d, C F) (the model's objective at that flow).
"""

from __future__ import annotations

import numpy as np

from deepdispatch.instance import Instance
from deepdispatch.optimize.graph import FLIGHT_ARC, SOURCE_ARC, Graph, deal_step
from deepdispatch.optimize.result import OptimizeError

__all__ = ["decompose", "flow_objective", "renumber"]


def decompose(inst: Instance, graph: Graph, flow: np.ndarray,
              placement: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Split an integer arc flow into per-aircraft (placement (N,), actions (T, N)).

    Aircraft are numbered in increasing vertiport order at t = 0 (docs/spec.md section 4);
    at each step the aircraft at a node take its out-arcs in arc order
    (:func:`deepdispatch.optimize.graph.deal_step`).

    Parameters
    ----------
    inst : Instance
        The instance of the flow.
    graph : Graph
        The graph the flow is of.
    flow : numpy.ndarray
        (n_arcs,) whole-day arc flow of N aircraft (non-negative integers).
    placement : numpy.ndarray, optional
        (N,) ids the flow starts from, in any order: each column then goes to that
        placement's aircraft at the same vertiport instead (:func:`renumber`; the aircraft
        are identical: the plan and its profit are the same).

    Returns
    -------
    placement : numpy.ndarray
        (N,) int64 initial vertiport ids: sorted, or a copy of ``placement``.
    actions : numpy.ndarray
        (T, N) int64 paper action codes.

    Raises
    ------
    OptimizeError
        When the flow is not non-negative integers, does not place N aircraft, is not
        conserved, or does not start from ``placement``.
    """
    sorted_placement, actions = _decompose(inst, graph, flow)
    if placement is None:
        return sorted_placement, actions
    try:
        return renumber(sorted_placement, actions, placement)
    except OptimizeError as exc:
        raise OptimizeError(f"{inst.source}: {exc}") from None


def renumber(placement: np.ndarray, actions: np.ndarray,
             target: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Renumber a plan's aircraft so that they start from ``target``.

    The r-th aircraft (in number order) starting at vertiport k becomes the r-th aircraft
    of ``target`` at k: the aircraft are identical, so the plan and its profit are the
    same. :func:`decompose` (a flow's sorted plan onto a given placement) and
    :func:`deepdispatch.optimize.per_aircraft.solve_per_aircraft` (a solved plan into
    increasing vertiport order) both call it.

    Parameters
    ----------
    placement : numpy.ndarray
        (N,) initial vertiport ids of the plan's aircraft.
    actions : numpy.ndarray
        (T, N) the plan's actions, column i of aircraft i.
    target : numpy.ndarray, optional
        (N,) the placement wanted, a reordering of ``placement`` (default: ``placement``
        sorted, the numbering of docs/spec.md section 4).

    Returns
    -------
    placement : numpy.ndarray
        (N,) int64 copy of ``target``.
    actions : numpy.ndarray
        (T, N) int64 actions with the columns renumbered.

    Raises
    ------
    OptimizeError
        When ``target`` is not a reordering of ``placement``.
    """
    placement = np.asarray(placement, dtype=np.int64)
    src = np.argsort(placement, kind="stable")
    target = placement[src] if target is None else np.asarray(target, dtype=np.int64)
    dst = np.argsort(target, kind="stable")
    if not np.array_equal(placement[src], target[dst]):
        raise OptimizeError(f"the aircraft start from {placement[src].tolist()}, not from the "
                            f"placement {target.tolist()}")
    out = np.empty_like(actions, dtype=np.int64)
    out[:, dst] = actions[:, src]
    return target.copy(), out


def _decompose(inst: Instance, graph: Graph, flow: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    g = graph
    raw = np.asarray(flow, dtype=float)
    flow = np.rint(raw).astype(np.int64)
    if np.abs(raw - flow).max(initial=0.0) > 1e-6 or (flow < 0).any():
        raise OptimizeError("arc flow must be non-negative integers")
    src = np.nonzero((g.arc_kind == SOURCE_ARC) & (flow > 0))[0]
    src = src[np.argsort(g.arc_dest[src], kind="stable")]
    placement = np.repeat(g.arc_dest[src], flow[src])
    at_node = np.repeat(g.arc_head[src], flow[src])
    if placement.size != inst.N:
        raise OptimizeError(f"flow places {placement.size} aircraft, expected N = {inst.N}")
    actions = np.zeros((inst.T, inst.N), dtype=np.int64)
    used = np.nonzero((g.arc_tail >= 0) & (flow > 0))[0]
    used_t = g.arc_t[used]
    for t in range(inst.T):
        actions[t], at_node = deal_step(g, t, at_node, flow, arcs=used[used_t == t])
    return placement.astype(np.int64), actions


def flow_objective(inst: Instance, graph: Graph, flow: np.ndarray) -> float:
    """Profit ($) of an integer arc flow with passengers w = min(d, C F) on every route
    and step flown F times: the model's objective with the best w for this flow.

    Parameters
    ----------
    inst : Instance
        The instance of the flow.
    graph : Graph
        The graph the flow is of.
    flow : numpy.ndarray
        (n_arcs,) integer arc flow (rounded to integers).

    Returns
    -------
    float
        Revenue minus the arcs' costs ($).
    """
    g = graph
    x = np.rint(np.asarray(flow, dtype=float))
    size = inst.M + 1
    fl = (g.arc_kind == FLIGHT_ARC) & (x > 0)
    F = np.zeros(inst.T * size * size)
    np.add.at(F, g.arc_t[fl] * size * size + g.arc_from[fl] * size + g.arc_dest[fl], x[fl])
    F = F.reshape(inst.T, size, size)
    w = np.minimum(inst.demand, inst.capacity * F)
    revenue = float((inst.fare_per_passenger_mile * w * inst.miles[None]).sum())
    return revenue - float((g.arc_cost * x).sum())
