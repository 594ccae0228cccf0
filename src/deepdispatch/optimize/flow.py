"""The benchmark optimiser: an integer flow over a time-expanded graph with energy states.

Why aggregate:
The aircraft are identical, so a model with one binary per (aircraft, step, action) has
N! symmetric copies of every plan and the branch-and-bound proves little. Counting
aircraft per *state* removes that symmetry; the plan per aircraft is recovered afterwards
by decomposing the flow into paths (exact, see below).

Graph:
A node is ``(t, k, g)``: step t in 0..T, vertiport k, energy used since the last full
charge g (kWh; battery B = B_max - g). Batteries change only by route energies
e * l_jk and by full recharges, so the reachable g form a finite set, enumerated forward
from g = 0 at t = 0 (:func:`build_graph`). Arcs leave a node at t < T and enter a node at
t + 1:

- *wait*      (t, k, g) -> (t+1, k, g),                      cost 0;
- *recharge*  (t, k, g) -> (t+1, k, 0) for g > 0,            cost g * E(t)  (SPEC rule 4);
- *flight*    (t, j, g) -> (t+1, k, g + e l_jk) for (j, k) in R_f with
  B_max - g >= e l_jk - 1e-9 (rule 1's validity test),       cost rho_o (C+1) l_jk;
- *source*    -> (0, k, 0): the initial placement, all batteries full.

Variables:
- x_a in Z+ for every arc a: number of aircraft taking it (source arcs: 0..pads[k]);
- w_tr in [0, d_r(t)] (continuous) for every route r and step t with demand: passengers.

Constraints:
- fleet:         sum of source arcs = N;
- conservation:  for every node at t < T, inflow = outflow;
- pads:          for t = 1..T and every k, sum of arcs entering (t, k, *) <= pads[k] (the
                 end-of-step occupancy of step t-1; departures free pads in the same step);
                 at t = 0 the source arcs' bounds;
- passengers:    w_tr <= C * sum of flight arcs on r in step t (and w_tr <= d_r(t)).

Objective: maximise sum rho l_r w_tr - sum cost_a x_a, the episode profit of SPEC 4.

Why it is exact:
Every SPEC-4 plan maps to a feasible flow with the same profit: rule 3 serves
min(d, C F) passengers on a route flown F times, which the LP attains with w = min(d, C F);
the pad rule's alterations only turn flights into waits, which a flow can express
directly. Conversely an integer flow decomposes into N aircraft paths
(:func:`deepdispatch.optimize.decompose.decompose`): aircraft are numbered in increasing
vertiport order at t = 0 (SPEC 4), and at each step the aircraft sitting at a node are
dealt onto its out-arcs (:func:`deepdispatch.optimize.graph.deal_step`).
Replaying these actions through :func:`deepdispatch.dynamics.simulate` alters nothing:
every flight is valid (the graph only has valid flights), the end occupancy fits every
vertiport (pad constraint), and the greedy passenger rule serves min(d, C F) on every
route, which equals w at the optimum (w's coefficient rho l > 0 and d, C F are
integers). The replayed profit is checked against the objective to the cent.

Energy discretisation and MIP start:
Two options serve the scale benchmark (``benchmarks/bench_scale.py``) and the scale
stage (a MIP start: the rolling horizon's flow), not the study's 36 cases (always solved
exact and without a start), and their code lives in its own modules:
``energy_step_kwh``/``rounding`` round flight energies to whole steps of D kWh
so that large networks keep few energy states (:mod:`deepdispatch.optimize.discretise`:
the rounding, and why the two roundings bracket the true optimum); ``start`` hands HiGHS
a feasible plan as its first incumbent (:mod:`deepdispatch.optimize.start`).

This module holds the optimiser's input check (:func:`validate_for_optimizer`), the model
(:func:`build_model`) and :func:`solve_flow`; the graph is built by
:mod:`deepdispatch.optimize.graph`, and a solved flow is decomposed into per-aircraft plans
(and its profit computed) by :mod:`deepdispatch.optimize.decompose`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import linopy
import numpy as np
import xarray as xr
from linopy.constants import TERM_DIM
from scipy import sparse

from deepdispatch.dynamics import Trajectory, simulate
from deepdispatch.instance import Instance
from deepdispatch.optimize.decompose import decompose, flow_objective
from deepdispatch.optimize.graph import (
    DEFAULT_MAX_ARCS,
    FLIGHT_ARC,
    SOURCE_ARC,
    Graph,
    build_graph,
)
from deepdispatch.optimize.highs import (
    SolveInfo,
    check_solver_options,
    solve_highs,
    solver_version,
)
from deepdispatch.optimize.result import ABS_GAP_TOL, OptimizeError, OptResult
from deepdispatch.optimize.start import start_flow, start_values

__all__ = [
    "build_model",
    "solve_flow",
    "validate_for_optimizer",
]



def validate_for_optimizer(inst: Instance) -> None:
    """Raise :class:`OptimizeError` for an instance the optimiser cannot solve.

    Covers instances built without :func:`deepdispatch.instance.load_instance`'s checks.

    Parameters
    ----------
    inst : Instance
        The instance checked.

    Raises
    ------
    OptimizeError
        For an empty fleet, fewer pads than aircraft, a route longer than the range, a
        negative demand or a non-finite electricity price.
    """
    src = inst.source
    if inst.N < 1:
        raise OptimizeError(f"{src}: the fleet is empty (N = {inst.N})")
    if inst.total_pads < inst.N:
        raise OptimizeError(
            f"{src}: no initial placement exists: N = {inst.N} aircraft but only "
            f"{inst.total_pads} pads in total (pads per vertiport {inst.pads[1:].tolist()})"
        )
    too_long = inst.feasible & (inst.miles > inst.range_miles + 1e-9)
    if too_long.any():
        j, k = (int(v) for v in np.argwhere(too_long)[0])
        raise OptimizeError(
            f"{src}: route ({j}, {k}) is {inst.miles[j, k]:.3f} mi, longer than the aircraft "
            f"range {inst.range_miles} mi: it could never be flown (docs/spec.md section 1)"
        )
    if (inst.demand < 0).any():
        t, j, k = (int(v) for v in np.argwhere(inst.demand < 0)[0])
        raise OptimizeError(f"{src}: negative demand {int(inst.demand[t, j, k])} "
                            f"on ({j}, {k}) in step {t}")
    if not np.all(np.isfinite(inst.price_per_kwh)):
        raise OptimizeError(f"{src}: electricity prices must be finite")


def _rows_constraint(
    m: linopy.Model, mat: sparse.csr_matrix, labels: np.ndarray, sign: str, rhs: np.ndarray,
    name: str
) -> None:
    """Add constraints ``mat[r] @ vars sign rhs[r]`` for every row r of ``mat``.

    ``mat`` columns index ``labels`` (global linopy variable labels). linopy stores a
    constraint block as a dense (rows, terms) array, so rows are grouped by their number
    of terms (buckets of powers of two, one block each) to keep memory within twice the
    non-zeros even when a few rows (recharge nodes) have thousands of terms.

    Each block's data (coefficients, variables, sign, right-hand side) is handed to
    linopy as a ready :class:`linopy.Constraint`: the operator path (``expr <= rhs``)
    aligns and merges xarray objects once more per block, which was about half of the
    build time of a small model; the rows, and the model HiGHS receives, are the same.
    """
    if sign not in ("==", "<="):
        raise ValueError(sign)
    mat = sparse.csr_matrix(mat)
    mat.eliminate_zeros()
    n_rows = mat.shape[0]
    if n_rows == 0:
        return
    rhs = np.asarray(rhs, dtype=float)
    nnz = np.diff(mat.indptr)
    bucket = np.ceil(np.log2(np.maximum(nnz, 1))).astype(np.int64)
    for b in np.unique(bucket):
        rows_b = np.nonzero(bucket == b)[0]
        sub = mat[rows_b]
        nnz_b = np.diff(sub.indptr)
        width = max(int(nnz_b.max()), 1)
        vars_ = np.full((rows_b.size, width), -1, dtype=np.int64)
        coeffs = np.zeros((rows_b.size, width), dtype=float)
        row = np.repeat(np.arange(rows_b.size), nnz_b)
        pos = np.arange(sub.nnz) - np.repeat(sub.indptr[:-1], nnz_b)
        vars_[row, pos] = labels[sub.indices]
        coeffs[row, pos] = sub.data
        dim = f"{name}_{b}_row"
        data = xr.Dataset(
            {
                "coeffs": ((dim, TERM_DIM), coeffs),
                "vars": ((dim, TERM_DIM), vars_),
                "sign": ((dim,), np.full(rows_b.size, "=" if sign == "==" else sign)),
                "rhs": ((dim,), rhs[rows_b]),
            },
            coords={dim: rows_b},
        )
        m.add_constraints(linopy.Constraint(data, m, skip_broadcast=True), name=f"{name}_{b}")


@dataclass(frozen=True)
class FlowModel:
    """A built model and what is needed to read its solution.

    Attributes
    ----------
    model : linopy.Model
        The MILP.
    graph : Graph
        The graph it is built on.
    x : linopy.Variable
        Aircraft per arc, dimension ``arc``.
    w : linopy.Variable or None
        Passengers per trip, dimension ``trip``; None when no trip has demand and a flight.
    trip_keys : numpy.ndarray
        (t, origin, destination) of each trip of w as the flat index
        t*(M+1)^2 + j*(M+1) + k.
    """

    model: linopy.Model
    graph: Graph
    x: linopy.Variable
    w: linopy.Variable | None
    trip_keys: np.ndarray  # (t, origin, destination) flat index t*(M+1)^2 + j*(M+1) + k of w


def build_model(inst: Instance, graph: Graph, placement: np.ndarray | None = None) -> FlowModel:
    """The linopy MILP of the module docstring on ``graph``.

    Parameters
    ----------
    inst : Instance
        The instance modelled.
    graph : Graph
        Its graph (:func:`build_graph`).
    placement : numpy.ndarray, optional
        (N,) vertiport ids of a fixed initial placement (source arcs fixed to its counts
        per vertiport); None lets the model choose it.

    Returns
    -------
    FlowModel
        The model and its variables.
    """
    M, T = inst.M, inst.T
    g = graph
    m = linopy.Model()
    n_arcs = g.n_arcs
    ub = np.full(n_arcs, float(inst.N))
    src = g.arc_kind == SOURCE_ARC
    ub[src] = np.minimum(inst.pads[g.arc_dest[src]], inst.N)
    lb = np.zeros(n_arcs)
    if placement is not None:
        counts = np.bincount(np.asarray(placement, dtype=np.int64), minlength=M + 1)
        lb[src] = ub[src] = counts[g.arc_dest[src]]
    x = m.add_variables(
        lower=xr.DataArray(lb, dims=["arc"]),
        upper=xr.DataArray(ub, dims=["arc"]),
        integer=True,
        name="x",
    )
    xl = x.labels.values.reshape(-1)

    # fleet
    m.add_constraints(x.isel(arc=np.nonzero(src)[0]).sum() == inst.N, name="fleet")
    _conservation_rows(m, g, xl, T)
    _pad_rows(m, inst, g, xl)
    w, wkeys, revenue = _passenger_rows(m, inst, g, xl)

    obj = (x * xr.DataArray(-g.arc_cost, dims=["arc"])).sum()
    if w is not None:
        obj = obj + (w * xr.DataArray(revenue, dims=["trip"])).sum()
    m.add_objective(obj, sense="max")
    return FlowModel(model=m, graph=g, x=x, w=w, trip_keys=wkeys if w is not None else wkeys[:0])


def _conservation_rows(m: linopy.Model, g: Graph, xl: np.ndarray, T: int) -> None:
    """Conservation at nodes t < T: inflow - outflow == 0 (``xl``: the arcs' labels)."""
    n_arcs = g.n_arcs
    inner = np.nonzero(g.node_t < T)[0]
    row_of = np.full(g.n_nodes, -1, dtype=np.int64)
    row_of[inner] = np.arange(inner.size)
    arcs = np.arange(n_arcs)
    hin = row_of[g.arc_head]
    in_ok = hin >= 0
    has_tail = g.arc_tail >= 0
    tout = np.where(has_tail, row_of[np.where(has_tail, g.arc_tail, 0)], -1)
    out_ok = tout >= 0
    rows = np.r_[hin[in_ok], tout[out_ok]]
    cols = np.r_[arcs[in_ok], arcs[out_ok]]
    vals = np.r_[np.ones(in_ok.sum()), -np.ones(out_ok.sum())]
    A = sparse.csr_matrix((vals, (rows, cols)), shape=(inner.size, n_arcs))
    _rows_constraint(m, A, xl, "==", np.zeros(inner.size), "conserve")


def _pad_rows(m: linopy.Model, inst: Instance, g: Graph, xl: np.ndarray) -> None:
    """Pads at the end of every step: arcs entering (t, k, *), t = 1..T, <= pads[k]."""
    M, T = inst.M, inst.T
    arcs = np.arange(g.n_arcs)
    moving = g.arc_kind != SOURCE_ARC
    ht = g.node_t[g.arc_head]
    hk = g.node_k[g.arc_head]
    prow = (ht - 1) * M + (hk - 1)
    P = sparse.csr_matrix(
        (np.ones(moving.sum()), (prow[moving], arcs[moving])), shape=(T * M, g.n_arcs)
    )
    _rows_constraint(m, P, xl, "<=", np.tile(inst.pads[1:].astype(float), T), "pads")


def _passenger_rows(m: linopy.Model, inst: Instance, g: Graph, xl: np.ndarray
                    ) -> tuple[linopy.Variable | None, np.ndarray, np.ndarray]:
    """Passengers: w_tr <= C * flights on r in step t, w_tr <= d.

    (w or None, the trip keys of w, the revenue per passenger of each trip), w only for
    the (t, route) with demand and a flight arc.
    """
    M, n_arcs = inst.M, g.n_arcs
    fl = g.arc_kind == FLIGHT_ARC
    size = M + 1
    fkey = g.arc_t * size * size + g.arc_from * size + g.arc_dest
    dem = inst.demand.reshape(-1)
    wkeys = np.nonzero(dem > 0)[0]
    w = None
    revenue = np.zeros(0)
    if wkeys.size:
        # keep only (t, route) with demand and a flight arc
        present = np.isin(wkeys, fkey[fl])
        wkeys = wkeys[present]
    if wkeys.size:
        w = m.add_variables(
            lower=xr.DataArray(np.zeros(wkeys.size), dims=["trip"]),
            upper=xr.DataArray(dem[wkeys].astype(float), dims=["trip"]),
            name="w",
        )
        wl = w.labels.values.reshape(-1)
        wrow = {int(kk): i for i, kk in enumerate(wkeys)}
        fa = np.nonzero(fl)[0]
        frow = np.array([wrow.get(int(kk), -1) for kk in fkey[fa]], dtype=np.int64)
        ok = frow >= 0
        labels = np.r_[wl, xl]
        rows = np.r_[np.arange(wkeys.size), frow[ok]]
        cols = np.r_[np.arange(wkeys.size), wkeys.size + fa[ok]]
        vals = np.r_[np.ones(wkeys.size), -float(inst.capacity) * np.ones(ok.sum())]
        W = sparse.csr_matrix((vals, (rows, cols)), shape=(wkeys.size, wkeys.size + n_arcs))
        _rows_constraint(m, W, labels, "<=", np.zeros(wkeys.size), "seats")
        j = (wkeys // size) % size
        k = wkeys % size
        revenue = inst.fare_per_passenger_mile * inst.miles[j, k]
    return w, wkeys, revenue


def solve_flow(
    # over 80 lines by its docstring of 13 parameters; the code is split into helpers
    inst: Instance,
    *,
    time_limit_s: float = 600.0,
    mip_rel_gap: float = 0.0,
    threads: int = 1,
    seed: int = 0,
    energy_step_kwh: float | None = None,
    rounding: str = "up",
    log_file: str | Path | None = None,
    max_arcs: int = DEFAULT_MAX_ARCS,
    highs_options: dict | None = None,
    start: str | np.ndarray | None = None,
    start_placement: np.ndarray | None = None,
    placement: np.ndarray | None = None,
) -> OptResult:
    """Build and solve the flow model; decompose, replay and check the plan.

    Parameters
    ----------
    inst : Instance
        The instance solved.
    time_limit_s : float
        Solver wall-clock limit (seconds).
    mip_rel_gap : float
        Relative gap at which HiGHS stops (0: proven optimum).
    threads : int
        HiGHS threads.
    seed : int
        HiGHS random seed.
    energy_step_kwh : float, optional
        None: the exact model; else the energy discretisation step (kWh,
        :mod:`deepdispatch.optimize.discretise`).
    rounding : str
        "up" or "down": how a discretised model rounds flight energies.
    log_file : str or Path, optional
        Where HiGHS writes its log; None: no log.
    max_arcs : int
        The largest graph built (:func:`build_graph`).
    highs_options : dict, optional
        Further HiGHS options (:func:`deepdispatch.optimize.highs.solve_highs`).
    start : str or numpy.ndarray, optional
        None (no MIP start; the study cases need none), ``"greedy"`` (the greedy baseline's
        plan from ``start_placement`` mapped onto the graph by
        :func:`deepdispatch.optimize.start.start_flow`; the all-wait plan instead if the
        greedy one loses money), ``"wait"`` (profit 0), or an integer arc flow of this
        graph (``(n_arcs,)``: e.g. :attr:`deepdispatch.optimize.rolling.RollingResult.flow`,
        built on the same graph options). The start is HiGHS' first incumbent, and the
        returned plan is never worse than it (the start itself is returned if HiGHS ends
        with nothing better).
    start_placement : numpy.ndarray, optional
        (N,) the greedy start's placement (default ``placement``, else
        :func:`deepdispatch.plans.default_placement`).
    placement : numpy.ndarray, optional
        (N,) vertiport ids: the initial placement is fixed to it (the optimum over plans
        from that placement; the plan's aircraft keep these numbers) instead of chosen by
        the model; it is also the MIP start's placement.

    Returns
    -------
    OptResult
        The plan, its replay, objective, bound, relative gap, status and times (seconds).

    Raises
    ------
    OptimizeError
        For bad input, or when the replayed profit of an exact model's solution differs
        from its objective by a cent or more (a conservative one's falls a cent short).
    """
    validate_for_optimizer(inst)
    check_solver_options(time_limit_s, mip_rel_gap, threads, seed)
    fixed = None if placement is None else np.asarray(placement, dtype=np.int64)
    if fixed is not None:
        inst.check_placement(fixed)
        start_placement = fixed if start_placement is None else start_placement
    t0 = time.perf_counter()
    graph = build_graph(inst, energy_step_kwh, rounding, max_arcs=max_arcs)
    fm = build_model(inst, graph, fixed)
    t1 = time.perf_counter()
    sflow, start_obj, start_used = _mip_start(inst, graph, start, start_placement)
    start_s = time.perf_counter() - t1
    build_s = time.perf_counter() - t0
    info = solve_highs(
        fm.model, time_limit_s=time_limit_s, mip_rel_gap=mip_rel_gap, threads=threads,
        seed=seed, log_file=log_file, highs_options=highs_options,
        start=None if sflow is None else start_values(inst, fm, sflow),
    )
    exact = energy_step_kwh is None
    flow, objective, returned_start = _best_flow(inst, fm, info, sflow, start_obj)
    placement = actions = traj = None
    if flow is not None:
        placement, actions, traj = _replay(inst, graph, flow, fixed, info, objective,
                                           exact=exact, rounding=rounding)
    status, gap, proven = _status(info, flow, objective, exact)
    return OptResult(
        objective=objective, bound=info.bound, gap=float(gap), status=status,
        optimal=bool(proven and exact), placement=placement, actions=actions, trajectory=traj,
        build_seconds=build_s, solve_seconds=info.seconds, solver_version=solver_version(),
        formulation="flow", threads=int(threads), seed=int(seed), energy_step_kwh=energy_step_kwh,
        stats={
            "nodes": graph.n_nodes,
            "arcs": graph.n_arcs,
            "energy_states": graph.energy_states(),
            "rounding": None if exact else rounding,
            "variables": int(fm.model.nvars),
            "start": start_used,
            "start_objective": float(start_obj),
            "start_seconds": start_s,
            "returned_start": returned_start,
        },
    )


def _mip_start(inst: Instance, graph: Graph, start: str | np.ndarray | None,
               start_placement: np.ndarray | None) -> tuple[np.ndarray | None, float, str | None]:
    """:func:`solve_flow`'s MIP start: (its arc flow, its profit, the start used), or
    (None, NaN, None) without one; an arc-flow start is checked to be a whole day's flow."""
    if isinstance(start, np.ndarray):
        sflow = np.asarray(start, dtype=np.int64)
        if sflow.shape != (graph.n_arcs,) or (sflow < 0).any():
            raise OptimizeError(f"{inst.source}: a MIP start flow needs {graph.n_arcs} counts >= 0 "
                                f"(one per arc of this graph), got shape {sflow.shape}")
        decompose(inst, graph, sflow)  # a whole-day flow of N aircraft, or OptimizeError
        return sflow, flow_objective(inst, graph, sflow), "flow"
    if start is None:
        return None, np.nan, None
    sflow = start_flow(inst, graph, start, start_placement)
    start_obj = flow_objective(inst, graph, sflow)
    if start == "greedy" and start_obj < 0:
        sflow = start_flow(inst, graph, "wait", start_placement)
        return sflow, flow_objective(inst, graph, sflow), "wait"
    return sflow, start_obj, start


def _best_flow(inst: Instance, fm: FlowModel, info: SolveInfo, sflow: np.ndarray | None,
               start_obj: float) -> tuple[np.ndarray | None, float, bool]:
    """The flow :func:`solve_flow` returns: HiGHS' solution, or the MIP start when HiGHS
    found nothing better; (flow or None, its objective, whether it is the start)."""
    objective = info.objective
    flow = None
    if info.has_solution:
        flow = fm.x.solution.values.reshape(-1)
        # the model's objective at this flow with the best passengers, w = min(d, C F):
        # equals HiGHS' value at a proven optimum, and may exceed a time-limited incumbent
        objective = flow_objective(inst, fm.graph, flow)
    if sflow is not None and (flow is None or objective < start_obj - 1e-9):
        return sflow, start_obj, True
    return flow, objective, False


def _replay(inst: Instance, graph: Graph, flow: np.ndarray, fixed: np.ndarray | None,
            info: SolveInfo, objective: float, *, exact: bool, rounding: str
            ) -> tuple[np.ndarray, np.ndarray, Trajectory]:
    """Decompose and replay :func:`solve_flow`'s flow; (placement, actions, trajectory).

    OptimizeError when a proven optimum's flow objective differs from HiGHS' by a cent,
    an exact plan's replay from its objective by a cent, or a conservative plan replays
    to less than its objective.
    """
    placement, actions = decompose(inst, graph, flow, placement=fixed)
    if info.termination == "optimal" and abs(objective - info.objective) >= ABS_GAP_TOL:
        raise OptimizeError(
            f"{inst.source}: flow objective {objective:.6f} differs from the solver's "
            f"{info.objective:.6f}"
        )
    traj = simulate(inst, placement, actions)
    diff = traj.total_profit - objective
    if exact and abs(diff) >= ABS_GAP_TOL:
        raise OptimizeError(
            f"{inst.source}: replayed profit {traj.total_profit:.6f} differs from the "
            f"model objective {objective:.6f} by {diff:.6f} $ (>= 1 cent)"
        )
    if not exact and rounding == "up" and diff <= -ABS_GAP_TOL:
        raise OptimizeError(
            f"{inst.source}: conservative discretised plan replays to {traj.total_profit:.6f}"
            f" < objective {objective:.6f}"
        )
    return placement, actions, traj


def _status(info: SolveInfo, flow: np.ndarray | None, objective: float,
            exact: bool) -> tuple[str, float, bool]:
    """(status, relative gap, proven) of :func:`solve_flow`'s result: proven when the
    bound is within a cent of the objective of an optimal termination."""
    proven = (
        flow is not None
        and info.termination == "optimal"
        and (info.bound - objective) < ABS_GAP_TOL
    )
    if proven:
        return ("optimal" if exact else "optimal_discretised"), 0.0, True
    gap = (
        abs(info.bound - objective) / max(abs(objective), 1e-9)
        if flow is not None and np.isfinite(info.bound)
        else np.inf
    )
    return info.termination, gap, False
