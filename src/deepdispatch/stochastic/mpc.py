"""Rolling-horizon optimisers: ``mpc`` (mean lookahead) and ``mpc_saa`` (sampled lookahead).

At every step t, from the real state (locations, batteries), ``mpc`` solves exactly the
remaining steps t..T-1 with step t's realized demand and the mean demand after it, and
applies only step t's actions (through the dynamics, by the runner of
:mod:`deepdispatch.stochastic.online`). ``mpc_saa`` does the same with a sample-average
lookahead: K copies of the remaining problem, copy k facing step t's realized demand
and then the k-th of K sampled futures (training-stream days, the same at every step and
on every test day), the copies' step-t actions forced equal (the first stage), the
objective the mean of the copies' profits.

Re-solved, not rebuilt
----------------------
:class:`FlowResolver` builds the exact flow model of :mod:`deepdispatch.optimize.flow`
once per case (graph and linopy model, converted once to a HiGHS model; for K > 1 the
HiGHS model holds K copies of it plus one linking row per copy and arc), and each step
only changes bounds before calling HiGHS again:

- arcs of steps < t are fixed to the counts of the path the fleet really took (and the
  source arcs to the placement), so the flow starts from the real state at t: every
  state the dynamics reach is a node of the graph (the graph holds every valid move from
  every reachable state; a refused flight is a wait arc);
- passenger upper bounds w_r(s) <= d_r(s): 0 for s < t (past revenue is a constant),
  the realized demand of step t, the mean (or copy k's future) for s > t;
- linking rows x^k_a - x^0_a (K > 1): fixed to 0 for arcs of steps <= t, free after.

The model is built for a template instance with demand 1 on every (step, route), so
that it has a passenger variable wherever a flight arc exists; its demand bounds are then
set per solve. ``Highs.clearSolver`` before every run makes each solve a function of its
bounds alone (no warm start carried over from another day or step), so the actions are
a function of (t, state, demand of steps <= t): non-anticipative and reproducible.

Step t's flow is dealt to the aircraft as :func:`deepdispatch.optimize.flow.decompose`
does (the aircraft at a node take its used out-arcs in arc order). The joint action fits
the pads and every flight is valid, so the dynamics alter nothing and step t earns what
the model says.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import highspy
import linopy
import numpy as np
from scipy import sparse

from deepdispatch.dynamics import RECHARGE
from deepdispatch.instance import Instance
from deepdispatch.optimize.flow import (
    FLIGHT_ARC,
    RECHARGE_ARC,
    SOURCE_ARC,
    build_graph,
    build_model,
)
from deepdispatch.optimize.highs import check_solver_options
from deepdispatch.stochastic.scenarios import scenario_instance

__all__ = ["FlowResolver", "StepSolution", "MPCPolicy", "SAAPolicy"]

NODE_TOL_KWH = 1e-6  # a battery within this of a graph node's energy state is that node


@dataclass(frozen=True)
class StepSolution:
    """One re-solve. flow: (n_arcs,) integer arc flow of copy 0 (None if no solution);
    objective: HiGHS' objective ($, the mean over copies, past revenue excluded);
    status: ``optimal``, ``time_limit`` (incumbent kept) or ``no_solution``; seconds: wall
    time of the HiGHS run."""

    flow: np.ndarray | None
    objective: float
    status: str
    seconds: float


class FlowResolver:
    """The exact flow model of one case, built once, re-solved from any state.

    mean: the case's instance (graph, prices, the mean demand); copies: K (1 for
    ``mpc``); time_limit_s, threads, seed, mip_rel_gap: HiGHS options of every solve.
    """

    def __init__(self, mean: Instance, copies: int = 1, *, time_limit_s: float = 60.0,
                 threads: int = 1, seed: int = 0, mip_rel_gap: float = 0.0):
        check_solver_options(time_limit_s, mip_rel_gap, threads, seed)
        if int(copies) < 1:
            raise ValueError(f"copies must be >= 1, got {copies}")
        self.mean = mean
        self.K = K = int(copies)
        t0 = time.perf_counter()
        template = scenario_instance(mean, np.broadcast_to(mean.feasible, mean.demand.shape).astype(np.int64))
        g = self.graph = build_graph(template)
        fm = build_model(template, g)
        solver = linopy.solvers.Solver.from_name("highs", model=fm.model, io_api="direct", options={})
        base = solver.solver_model.getLp()
        vlabels = np.asarray(fm.model.matrices.vlabels)
        col_of = np.full(int(vlabels.max()) + 1, -1, dtype=np.int64)
        col_of[vlabels] = np.arange(vlabels.size)
        self.x_col = col_of[fm.x.labels.values.reshape(-1)]
        self.w_col = (col_of[fm.w.labels.values.reshape(-1)] if fm.w is not None
                      else np.zeros(0, dtype=np.int64))
        if (self.x_col < 0).any() or (self.w_col < 0).any():
            raise RuntimeError("a model variable has no HiGHS column")
        size = mean.M + 1
        keys = np.asarray(fm.trip_keys, dtype=np.int64)
        self.w_t, self.w_j, self.w_k = keys // (size * size), (keys // size) % size, keys % size
        n, r = int(base.num_col_), int(base.num_row_)
        self.n_cols = n
        am = base.a_matrix_
        parts = (np.asarray(am.value_), np.asarray(am.index_), np.asarray(am.start_))
        rowwise = am.format_ == highspy.MatrixFormat.kRowwise
        A = sparse.csr_matrix(parts, shape=(r, n)) if rowwise else sparse.csc_matrix(parts, shape=(r, n)).tocsr()
        self.moving = np.nonzero(g.arc_kind != SOURCE_ARC)[0]
        blocks = [sparse.block_diag([A] * K, format="csr")] if K > 1 else [A]
        n_link = (K - 1) * self.moving.size
        if K > 1:
            rows = np.repeat(np.arange(n_link), 2)
            cols = np.empty(2 * n_link, dtype=np.int64)
            kk = np.repeat(np.arange(1, K), self.moving.size)
            cols[0::2] = kk * n + np.tile(self.x_col[self.moving], K - 1)
            cols[1::2] = np.tile(self.x_col[self.moving], K - 1)
            vals = np.tile([1.0, -1.0], n_link)
            blocks.append(sparse.csr_matrix((vals, (rows, cols)), shape=(n_link, K * n)))
        full = sparse.vstack(blocks, format="csc")
        self.link_rows = r * K + np.arange(n_link)
        self.link_arc_t = np.tile(g.arc_t[self.moving], K - 1)

        lp = highspy.HighsLp()
        lp.num_col_ = K * n
        lp.num_row_ = full.shape[0]
        lp.col_cost_ = np.tile(np.asarray(base.col_cost_), K) / K
        self.col_lower = np.tile(np.asarray(base.col_lower_), K)
        self.col_upper = np.tile(np.asarray(base.col_upper_), K)
        lp.col_lower_ = self.col_lower
        lp.col_upper_ = self.col_upper
        lp.row_lower_ = np.r_[np.tile(np.asarray(base.row_lower_), K), np.full(n_link, -highspy.kHighsInf)]
        lp.row_upper_ = np.r_[np.tile(np.asarray(base.row_upper_), K), np.full(n_link, highspy.kHighsInf)]
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = full.indptr
        lp.a_matrix_.index_ = full.indices
        lp.a_matrix_.value_ = full.data
        lp.integrality_ = list(base.integrality_) * K
        lp.sense_ = highspy.ObjSense.kMaximize
        h = self.highs = highspy.Highs()
        h.setOptionValue("output_flag", False)
        for k, v in dict(time_limit=float(time_limit_s), mip_rel_gap=float(mip_rel_gap), mip_abs_gap=1e-6,
                         threads=int(threads), random_seed=int(seed)).items():
            h.setOptionValue(k, v)
        h.passModel(lp)
        self.x_ub = np.asarray(base.col_upper_)[self.x_col]

        # node lookup per (t, k): sorted energy states; arcs between nodes; out-arcs per node
        self._nodes: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        for t, k in {(int(a), int(b)) for a, b in zip(g.node_t, g.node_k, strict=True)}:
            ids = np.nonzero((g.node_t == t) & (g.node_k == k))[0]
            self._nodes[(t, k)] = (g.node_g[ids], ids)
        mv = self.moving
        self._arc_of = {(int(a), int(b)): int(i) for i, a, b in zip(mv, g.arc_tail[mv], g.arc_head[mv], strict=True)}
        self._src_of = {int(g.arc_dest[i]): int(i) for i in np.nonzero(g.arc_kind == SOURCE_ARC)[0]}
        self.build_seconds = time.perf_counter() - t0
        self.solve_seconds: list[float] = []

    # --- state <-> graph -------------------------------------------------------------------
    def nodes_of(self, t: int, location: np.ndarray, battery_kwh: np.ndarray) -> np.ndarray:
        """Graph node (t, L_i, B_max - B_i) of every aircraft, shape (N,)."""
        out = np.empty(len(location), dtype=np.int64)
        for i, (k, b) in enumerate(zip(location, battery_kwh, strict=True)):
            gs, ids = self._nodes.get((int(t), int(k)), (np.zeros(0), None))
            e = self.mean.battery_kwh - float(b)
            p = int(np.argmin(np.abs(gs - e))) if gs.size else -1
            if p < 0 or abs(gs[p] - e) > NODE_TOL_KWH:
                raise RuntimeError(f"aircraft {i} at vertiport {k} with {b} kWh in step {t} is not a "
                                   "state of the flow graph")
            out[i] = ids[p]
        return out

    def arcs_between(self, tails: np.ndarray, heads: np.ndarray) -> np.ndarray:
        """The arc of each aircraft's move from node ``tails[i]`` to node ``heads[i]``."""
        try:
            return np.array([self._arc_of[(int(a), int(b))] for a, b in zip(tails, heads, strict=True)])
        except KeyError as exc:
            raise RuntimeError(f"no arc between graph nodes {exc.args[0]}") from None

    def source_arcs(self, placement: np.ndarray) -> np.ndarray:
        return np.array([self._src_of[int(k)] for k in placement])

    # --- solve --------------------------------------------------------------------------------
    def solve(self, t: int, past_flow: np.ndarray, demand_t: np.ndarray,
              futures: np.ndarray | None = None) -> StepSolution:
        """Optimise steps t..T-1 given the fixed flow of the past and the demand ahead.

        past_flow: (n_arcs,) counts of the arcs taken before step t (source arcs = the
        placement; arcs of steps >= t are ignored); demand_t: (M+1, M+1) realized demand of
        step t; futures: (K, T, M+1, M+1) demand each copy sees after t (default: the mean).
        """
        g, K, n = self.graph, self.K, self.n_cols
        if futures is None:
            futures = np.broadcast_to(self.mean.demand, (K, *self.mean.demand.shape))
        futures = np.asarray(futures)
        if futures.shape != (K, *self.mean.demand.shape):
            raise ValueError(f"futures must have shape {(K, *self.mean.demand.shape)}, got {futures.shape}")
        fixed = (g.arc_t < t) | (g.arc_kind == SOURCE_ARC)
        x_lo = np.where(fixed, past_flow, 0.0)
        x_hi = np.where(fixed, past_flow, self.x_ub)
        lo, hi = self.col_lower.copy(), self.col_upper.copy()
        wt, wj, wk = self.w_t, self.w_j, self.w_k
        now = np.asarray(demand_t, dtype=float)[wj, wk]
        for k in range(K):
            off = k * n
            lo[off + self.x_col], hi[off + self.x_col] = x_lo, x_hi
            ahead = futures[k][wt, wj, wk].astype(float)
            hi[off + self.w_col] = np.where(wt < t, 0.0, np.where(wt == t, now, ahead))
            lo[off + self.w_col] = 0.0
        h = self.highs
        idx = np.arange(K * n, dtype=np.int32)
        h.changeColsBounds(idx.size, idx, lo, hi)
        if self.link_rows.size:
            rl = np.where(self.link_arc_t <= t, 0.0, -highspy.kHighsInf)
            ru = np.where(self.link_arc_t <= t, 0.0, highspy.kHighsInf)
            h.changeRowsBounds(self.link_rows.size, self.link_rows.astype(np.int32), rl, ru)
        h.clearSolver()
        t0 = time.perf_counter()
        h.run()
        seconds = time.perf_counter() - t0
        self.solve_seconds.append(seconds)
        model_status = h.getModelStatus()
        info = h.getInfo()
        has = int(info.primal_solution_status) == 2
        if not has:
            return StepSolution(None, float("nan"), "no_solution", seconds)
        x = np.asarray(h.getSolution().col_value)[self.x_col]
        flow = np.rint(x).astype(np.int64)
        if np.abs(x - flow).max(initial=0.0) > 1e-6:
            raise RuntimeError(f"step {t}: HiGHS returned a fractional arc flow")
        status = "optimal" if model_status == highspy.HighsModelStatus.kOptimal else "time_limit"
        return StepSolution(flow, float(info.objective_function_value), status, seconds)

    def actions_at(self, t: int, nodes: np.ndarray, flow: np.ndarray, location: np.ndarray) -> np.ndarray:
        """Deal step t's arc flow onto the aircraft at ``nodes`` (aircraft order, arc order)."""
        g = self.graph
        left = flow.copy()
        a = np.empty(nodes.size, dtype=np.int64)
        step_arcs = np.nonzero((g.arc_t == t) & (flow > 0))[0]
        out: dict[int, list[int]] = {}
        for arc in step_arcs:
            out.setdefault(int(g.arc_tail[arc]), []).append(int(arc))
        for i, node in enumerate(nodes):
            arcs = out.get(int(node), [])
            while arcs and left[arcs[0]] == 0:
                arcs.pop(0)
            if not arcs:
                raise RuntimeError(f"step {t}: the solved flow does not carry aircraft {i} out of its node")
            arc = arcs[0]
            left[arc] -= 1
            kind = g.arc_kind[arc]
            a[i] = RECHARGE if kind == RECHARGE_ARC else (int(g.arc_dest[arc]) if kind == FLIGHT_ARC
                                                          else int(location[i]))
        return a


class _RollingPolicy:
    """The shared step logic of :class:`MPCPolicy` and :class:`SAAPolicy`."""

    def __init__(self, resolver: FlowResolver, futures: np.ndarray | None):
        self.resolver = resolver
        self.futures = futures
        self.status = "ok"
        self._t = None

    def reset(self, placement: np.ndarray) -> None:
        self.status = "ok"
        self._past = np.zeros(self.resolver.graph.n_arcs, dtype=np.int64)
        np.add.at(self._past, self.resolver.source_arcs(placement), 1)
        self._prev = self.resolver.nodes_of(0, placement, np.full(len(placement), self.resolver.mean.battery_kwh))
        self._t = 0

    def act(self, t, location, battery_kwh, demand_t):
        if self._t is None or t != self._t:
            raise RuntimeError(f"step {t} out of order (expected {self._t}; call reset first)")
        nodes = self.resolver.nodes_of(t, location, battery_kwh)
        if t > 0:
            np.add.at(self._past, self.resolver.arcs_between(self._prev, nodes), 1)
        sol = self.resolver.solve(t, self._past, demand_t, self.futures)
        if sol.status != "optimal" and self.status == "ok":
            self.status = f"{sol.status}_at_step_{t}"
        a = (np.asarray(location, dtype=np.int64).copy() if sol.flow is None
             else self.resolver.actions_at(t, nodes, sol.flow, location))
        self._prev, self._t = nodes, t + 1
        return a


class MPCPolicy(_RollingPolicy):
    """``mpc``: exact re-optimisation of the remaining steps, mean demand after step t."""

    def __init__(self, mean: Instance, *, time_limit_s: float = 60.0, threads: int = 1, seed: int = 0):
        super().__init__(FlowResolver(mean, 1, time_limit_s=time_limit_s, threads=threads, seed=seed), None)


class SAAPolicy(_RollingPolicy):
    """``mpc_saa``: sample-average lookahead over the K days ``futures`` (K, T, M+1, M+1)
    (training-stream days; copy k sees future k's demand after step t)."""

    def __init__(self, mean: Instance, futures: np.ndarray, *, time_limit_s: float = 60.0,
                 threads: int = 1, seed: int = 0):
        futures = np.asarray(futures, dtype=np.int64)
        super().__init__(FlowResolver(mean, futures.shape[0], time_limit_s=time_limit_s, threads=threads,
                                      seed=seed), futures)
