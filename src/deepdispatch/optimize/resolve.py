"""The flow model of :mod:`deepdispatch.optimize.flow`, built once and re-solved from any state.

:class:`FlowResolver` is the one re-optimisation engine of the package: the rolling
horizons of the stochastic stage (``mpc``, ``mpc_saa``: :mod:`deepdispatch.stochastic.mpc`)
and the deterministic rolling horizon of the scale grid
(:mod:`deepdispatch.optimize.rolling`) all call it.

It builds the flow model once per case (graph and linopy model, converted once to a
HiGHS model; for K > 1 copies the HiGHS model holds K copies of it plus one linking row
per copy and arc), and each solve only changes bounds before calling HiGHS again:

- arcs of steps < t are fixed to the counts of the path the fleet really took (and the
  source arcs to the placement, unless ``choose_placement`` at t = 0), so the flow starts
  from the real state at t;
- passenger upper bounds w_r(s) <= d_r(s): 0 for s < t (past revenue is a constant),
  the given demand of step t, the mean (or copy k's future) for s > t;
- with a ``horizon`` H, steps s >= t + H earn nothing and their aircraft only wait (the
  lookahead window of a rolling horizon; waiting is always feasible, so is the window);
- linking rows x^k_a - x^0_a (K > 1): fixed to 0 for arcs of steps <= t, free after.

The model is built for a template instance with demand 1 on every (step, route), so
that it has a passenger variable wherever a flight arc exists; its demand bounds are then
set per solve. ``Highs.clearSolver`` before every run makes each solve a function of its
bounds (and of the MIP start, when one is given) alone: no warm start is carried over
from another day or step unless the caller hands one over.

The graph is exact by default; ``energy_step_kwh`` discretises it as
:func:`deepdispatch.optimize.graph.build_graph` does (the scale grid's larger networks).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import highspy
import linopy
import numpy as np
from scipy import sparse

from deepdispatch.instance import Instance
from deepdispatch.optimize.flow import FlowModel, build_model
from deepdispatch.optimize.graph import (
    DEFAULT_MAX_ARCS,
    SOURCE_ARC,
    WAIT_ARC,
    Graph,
    build_graph,
    deal_step,
)
from deepdispatch.optimize.highs import check_solver_options

__all__ = ["FlowResolver", "StepSolution", "NODE_TOL_KWH"]

NODE_TOL_KWH = 1e-6  # a battery within this of a graph node's energy state is that node


@dataclass(frozen=True)
class StepSolution:
    """One re-solve.

    Attributes
    ----------
    flow : numpy.ndarray or None
        (n_arcs,) integer arc flow of copy 0 (None if no solution).
    objective : float
        HiGHS' objective ($, the mean over copies, past revenue excluded).
    status : str
        ``optimal``, ``time_limit`` (incumbent kept) or ``no_solution``.
    seconds : float
        Wall time of the HiGHS run.
    columns : numpy.ndarray or None
        Every HiGHS column's value (a MIP start for the next solve, see
        :meth:`FlowResolver.solve`), None without a solution.
    """

    flow: np.ndarray | None
    objective: float
    status: str
    seconds: float
    columns: np.ndarray | None = None


class FlowResolver:
    """The exact flow model of one case, built once, re-solved from any state.

    Parameters
    ----------
    mean : Instance
        The case's instance (graph, prices, the mean demand).
    copies : int
        K, the demand copies optimised together (1 for ``mpc``), >= 1.
    time_limit_s : float
        HiGHS time limit of every solve (seconds).
    threads : int
        HiGHS threads of every solve.
    seed : int
        HiGHS random seed of every solve.
    mip_rel_gap : float
        HiGHS relative gap of every solve.
    energy_step_kwh : float, optional
        The graph's energy step (kWh, :func:`build_graph`); None = exact.
    rounding : str
        The graph's rounding of flight energies (:func:`build_graph`).
    max_arcs : int
        The graph's largest number of arcs (:func:`build_graph`).
    feasibility_jump : bool
        Whether HiGHS runs its feasibility-jump heuristic before the root LP (its default).
        Off, the one-future re-solves of the uncertain-demand stage take about a quarter
        less time and end at the same optimum, not always at the same optimal flow
        (``docs/benchmarks/default_run.md``, "HiGHS's feasibility jump").

    Attributes
    ----------
    graph : Graph
        The flow graph every solve's flow is of.
    build_seconds : float
        Wall time of building the model.
    solve_seconds : list[float]
        Wall time of every HiGHS run so far.

    Raises
    ------
    ValueError
        For a nonsensical solver option or copies < 1.
    """

    def __init__(self, mean: Instance, copies: int = 1, *, time_limit_s: float = 60.0,
                 threads: int = 1, seed: int = 0, mip_rel_gap: float = 0.0,
                 energy_step_kwh: float | None = None, rounding: str = "up",
                 max_arcs: int = DEFAULT_MAX_ARCS, feasibility_jump: bool = True):
        check_solver_options(time_limit_s, mip_rel_gap, threads, seed)
        if int(copies) < 1:
            raise ValueError(f"copies must be >= 1, got {copies}")
        self.mean = mean
        self.K = K = int(copies)
        t0 = time.perf_counter()
        ones = np.broadcast_to(mean.feasible, mean.demand.shape).astype(np.int64)
        template = replace(mean, demand=ones)  # only the model's variables depend on it
        g = self.graph = build_graph(template, energy_step_kwh, rounding, max_arcs=max_arcs)
        fm = build_model(template, g)
        solver = linopy.solvers.Solver.from_name("highs", model=fm.model, io_api="direct",
                                                 options={})
        base = solver.solver_model.getLp()
        self._map_columns(fm)
        n, r = int(base.num_col_), int(base.num_row_)
        self.n_cols = n
        self.moving = np.nonzero(g.arc_kind != SOURCE_ARC)[0]
        full = _stack_copies(_lp_matrix(base), self.x_col[self.moving], K)
        n_link = (K - 1) * self.moving.size
        self.link_rows = r * K + np.arange(n_link)
        self.link_arc_t = np.tile(g.arc_t[self.moving], K - 1)
        self.col_lower = np.tile(np.asarray(base.col_lower_), K)
        self.col_upper = np.tile(np.asarray(base.col_upper_), K)
        lp = _copies_lp(base, full, K, n_link, self.col_lower, self.col_upper)
        self.highs = _highs(lp, dict(time_limit=float(time_limit_s),
                                     mip_rel_gap=float(mip_rel_gap), mip_abs_gap=1e-6,
                                     threads=int(threads), random_seed=int(seed),
                                     mip_heuristic_run_feasibility_jump=bool(feasibility_jump)))
        self.x_ub = np.asarray(base.col_upper_)[self.x_col]
        self._index_graph(g)
        self.build_seconds = time.perf_counter() - t0
        self.solve_seconds: list[float] = []

    def reprice(self, price_per_kwh: np.ndarray) -> None:
        """Set every later solve's electricity prices: the recharge arcs' costs in the model,
        in :attr:`graph` (:meth:`deepdispatch.optimize.graph.Graph.repriced`) and in
        :attr:`mean`.

        Parameters
        ----------
        price_per_kwh : numpy.ndarray
            (T,) the price of every step ($/kWh).

        Raises
        ------
        ValueError
            For prices of the wrong shape.
        """
        price = np.asarray(price_per_kwh, dtype=float)
        if price.shape != (self.mean.T,):
            raise ValueError(f"prices must have shape {(self.mean.T,)}, got {price.shape}")
        self.graph = self.graph.repriced(price)
        self.mean = replace(self.mean, price_per_kwh=price)
        cost = -self.graph.arc_cost / self.K
        for k in range(self.K):
            idx = (k * self.n_cols + self.x_col).astype(np.int32)
            self.highs.changeColsCost(idx.size, idx, cost)

    def _map_columns(self, fm: FlowModel) -> None:
        """The HiGHS column of every arc (``x_col``) and passenger variable (``w_col``), and
        the passenger variables' step and route (``w_t``, ``w_j``, ``w_k``)."""
        vlabels = np.asarray(fm.model.matrices.vlabels)
        col_of = np.full(int(vlabels.max()) + 1, -1, dtype=np.int64)
        col_of[vlabels] = np.arange(vlabels.size)
        self.x_col = col_of[fm.x.labels.values.reshape(-1)]
        self.w_col = (col_of[fm.w.labels.values.reshape(-1)] if fm.w is not None
                      else np.zeros(0, dtype=np.int64))
        if (self.x_col < 0).any() or (self.w_col < 0).any():
            raise RuntimeError("a model variable has no HiGHS column")
        size = self.mean.M + 1
        keys = np.asarray(fm.trip_keys, dtype=np.int64)
        self.w_t, self.w_j, self.w_k = keys // (size * size), (keys // size) % size, keys % size

    def _index_graph(self, g: Graph) -> None:
        """Node lookup per (t, k): sorted energy states; arcs between nodes; source arcs."""
        self._nodes: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
        for t, k in {(int(a), int(b)) for a, b in zip(g.node_t, g.node_k, strict=True)}:
            ids = np.nonzero((g.node_t == t) & (g.node_k == k))[0]
            self._nodes[(t, k)] = (g.node_g[ids], ids)
        mv = self.moving
        self._arc_of = {(int(a), int(b)): int(i)
                        for i, a, b in zip(mv, g.arc_tail[mv], g.arc_head[mv], strict=True)}
        self._src_of = {int(g.arc_dest[i]): int(i) for i in np.nonzero(g.arc_kind == SOURCE_ARC)[0]}

    # --- state <-> graph -------------------------------------------------------------------
    def nodes_of(self, t: int, location: np.ndarray, battery_kwh: np.ndarray) -> np.ndarray:
        """Graph node (t, L_i, B_max - B_i) of every aircraft.

        Parameters
        ----------
        t : int
            The step.
        location : numpy.ndarray
            (N,) vertiport ids L_i.
        battery_kwh : numpy.ndarray
            (N,) batteries B_i (kWh).

        Returns
        -------
        numpy.ndarray
            (N,) int64 node ids.

        Raises
        ------
        RuntimeError
            When an aircraft's state is not a node of the graph (its energy used differs
            from every node's at (t, L_i) by more than NODE_TOL_KWH).
        """
        out = np.empty(len(location), dtype=np.int64)
        for i, (k, b) in enumerate(zip(location, battery_kwh, strict=True)):
            gs, ids = self._nodes.get((int(t), int(k)), (np.zeros(0), None))
            e = self.mean.battery_kwh - float(b)
            p = int(np.argmin(np.abs(gs - e))) if gs.size else -1
            if p < 0 or abs(gs[p] - e) > NODE_TOL_KWH:
                raise RuntimeError(f"aircraft {i} at vertiport {k} with {b} kWh in step {t} is not "
                                   "a state of the flow graph")
            out[i] = ids[p]
        return out

    def arcs_between(self, tails: np.ndarray, heads: np.ndarray) -> np.ndarray:
        """The arc of each aircraft's move from node ``tails[i]`` to node ``heads[i]``.

        Parameters
        ----------
        tails : numpy.ndarray
            (N,) node of every aircraft before the move.
        heads : numpy.ndarray
            (N,) node of every aircraft after it.

        Returns
        -------
        numpy.ndarray
            (N,) arc ids.

        Raises
        ------
        RuntimeError
            When no moving arc joins a pair of nodes.
        """
        try:
            return np.array([self._arc_of[(int(a), int(b))]
                             for a, b in zip(tails, heads, strict=True)])
        except KeyError as exc:
            raise RuntimeError(f"no arc between graph nodes {exc.args[0]}") from None

    def source_arcs(self, placement: np.ndarray) -> np.ndarray:
        """The source arc of each aircraft's initial vertiport.

        Parameters
        ----------
        placement : numpy.ndarray
            (N,) initial vertiport ids.

        Returns
        -------
        numpy.ndarray
            (N,) arc ids.
        """
        return np.array([self._src_of[int(k)] for k in placement])

    # --- solve --------------------------------------------------------------------------------
    def solve(self, t: int, past_flow: np.ndarray, demand_t: np.ndarray,
              futures: np.ndarray | None = None, *, horizon: int | None = None,
              choose_placement: bool = False, start: np.ndarray | None = None) -> StepSolution:
        """Optimise steps t..T-1 given the fixed flow of the past and the demand ahead.

        Parameters
        ----------
        t : int
            The first step optimised.
        past_flow : numpy.ndarray
            (n_arcs,) counts of the arcs taken before step t (source arcs = the placement;
            arcs of steps >= t are ignored).
        demand_t : numpy.ndarray
            (M+1, M+1) realized demand of step t.
        futures : numpy.ndarray, optional
            (K, T, M+1, M+1) demand each copy sees after t (default: the mean).
        horizon : int, optional
            H: steps t..t+H-1 optimised, the aircraft only wait after them (None: to day's end).
        choose_placement : bool
            The source arcs are free (t = 0 only: the solve also chooses the initial
            placement).
        start : numpy.ndarray, optional
            A MIP start, the ``columns`` of an earlier solution of this resolver that is
            feasible here (HiGHS checks it).

        Returns
        -------
        StepSolution
            The solve: copy 0's flow, objective, status, time and columns.

        Raises
        ------
        ValueError
            For choose_placement at t > 0, a horizon < 1 or futures of the wrong shape.
        RuntimeError
            When HiGHS returns a fractional arc flow.
        """
        K, n = self.K, self.n_cols
        if choose_placement and t != 0:
            raise ValueError("choose_placement needs t = 0")
        if horizon is not None and int(horizon) < 1:
            raise ValueError(f"horizon must be >= 1 step, got {horizon}")
        if futures is None:
            futures = np.broadcast_to(self.mean.demand, (K, *self.mean.demand.shape))
        futures = np.asarray(futures)
        if futures.shape != (K, *self.mean.demand.shape):
            raise ValueError(f"futures must have shape {(K, *self.mean.demand.shape)}, got "
                             f"{futures.shape}")
        end = self.mean.T if horizon is None else t + int(horizon)
        lo, hi = self._column_bounds(t, past_flow, demand_t, futures, end=end,
                                     choose_placement=choose_placement)
        h = self.highs
        idx = np.arange(K * n, dtype=np.int32)
        h.changeColsBounds(idx.size, idx, lo, hi)
        if self.link_rows.size:
            rl = np.where(self.link_arc_t <= t, 0.0, -highspy.kHighsInf)
            ru = np.where(self.link_arc_t <= t, 0.0, highspy.kHighsInf)
            h.changeRowsBounds(self.link_rows.size, self.link_rows.astype(np.int32), rl, ru)
        h.clearSolver()
        if start is not None:
            sol = highspy.HighsSolution()
            sol.col_value = np.clip(np.asarray(start, dtype=float), lo, hi).tolist()
            sol.value_valid = True
            h.setSolution(sol)
        t0 = time.perf_counter()
        h.run()
        seconds = time.perf_counter() - t0
        self.solve_seconds.append(seconds)
        model_status = h.getModelStatus()
        info = h.getInfo()
        has = int(info.primal_solution_status) == 2
        if not has:
            return StepSolution(None, float("nan"), "no_solution", seconds)
        cols = np.asarray(h.getSolution().col_value)
        x = cols[self.x_col]
        flow = np.rint(x).astype(np.int64)
        if np.abs(x - flow).max(initial=0.0) > 1e-6:
            raise RuntimeError(f"step {t}: HiGHS returned a fractional arc flow")
        status = "optimal" if model_status == highspy.HighsModelStatus.kOptimal else "time_limit"
        return StepSolution(flow, float(info.objective_function_value), status, seconds, cols)

    def _column_bounds(self, t: int, past_flow: np.ndarray, demand_t: np.ndarray,
                       futures: np.ndarray, *, end: int,
                       choose_placement: bool) -> tuple[np.ndarray, np.ndarray]:
        """Every HiGHS column's (lower, upper) bound for a solve from step t: past arcs
        fixed to ``past_flow``, moves after the window's ``end`` only waits, passengers
        up to the demand of step t and of each copy's future, 0 outside t..end-1."""
        g, K, n = self.graph, self.K, self.n_cols
        src = g.arc_kind == SOURCE_ARC  # (their arc_t is -1)
        fixed = ((g.arc_t < t) & ~src) | (src & (not choose_placement))
        x_lo = np.where(fixed, past_flow, 0.0)
        x_hi = np.where(fixed, past_flow, self.x_ub)
        if end < self.mean.T:
            x_hi = np.where((g.arc_t >= end) & (g.arc_kind != WAIT_ARC), 0.0, x_hi)
        lo, hi = self.col_lower.copy(), self.col_upper.copy()
        wt, wj, wk = self.w_t, self.w_j, self.w_k
        now = np.asarray(demand_t, dtype=float)[wj, wk]
        for k in range(K):
            off = k * n
            lo[off + self.x_col], hi[off + self.x_col] = x_lo, x_hi
            ahead = futures[k][wt, wj, wk].astype(float)
            hi[off + self.w_col] = np.where((wt < t) | (wt >= end), 0.0,
                                            np.where(wt == t, now, ahead))
            lo[off + self.w_col] = 0.0
        return lo, hi

    def actions_at(self, t: int, nodes: np.ndarray, flow: np.ndarray) -> np.ndarray:
        """Deal step t's arc flow onto the aircraft at ``nodes`` (aircraft order, arc order).

        Parameters
        ----------
        t : int
            The step.
        nodes : numpy.ndarray
            (N,) node of every aircraft at step t (:meth:`nodes_of`).
        flow : numpy.ndarray
            (n_arcs,) a solved flow (:attr:`StepSolution.flow`).

        Returns
        -------
        numpy.ndarray
            (N,) int64 paper action codes (:func:`deepdispatch.optimize.graph.deal_step`).

        Raises
        ------
        OptimizeError
            When the flow does not carry an aircraft out of its node.
        """
        return deal_step(self.graph, t, nodes, flow)[0]


def _lp_matrix(base: highspy.HighsLp) -> sparse.csr_matrix:
    """The constraint matrix of a HiGHS model as CSR, (rows, columns)."""
    n, r = int(base.num_col_), int(base.num_row_)
    am = base.a_matrix_
    parts = (np.asarray(am.value_), np.asarray(am.index_), np.asarray(am.start_))
    rowwise = am.format_ == highspy.MatrixFormat.kRowwise
    return (sparse.csr_matrix(parts, shape=(r, n)) if rowwise
            else sparse.csc_matrix(parts, shape=(r, n)).tocsr())


def _stack_copies(A: sparse.csr_matrix, x_moving: np.ndarray, K: int) -> sparse.csc_matrix:
    """K copies of ``A`` on the diagonal and, for K > 1, one linking row x^k_a - x^0_a per
    copy k >= 1 and moving arc a (``x_moving``: the moving arcs' columns in one copy)."""
    r, n = A.shape
    blocks = [sparse.block_diag([A] * K, format="csr")] if K > 1 else [A]
    n_link = (K - 1) * x_moving.size
    if K > 1:
        rows = np.repeat(np.arange(n_link), 2)
        cols = np.empty(2 * n_link, dtype=np.int64)
        kk = np.repeat(np.arange(1, K), x_moving.size)
        cols[0::2] = kk * n + np.tile(x_moving, K - 1)
        cols[1::2] = np.tile(x_moving, K - 1)
        vals = np.tile([1.0, -1.0], n_link)
        blocks.append(sparse.csr_matrix((vals, (rows, cols)), shape=(n_link, K * n)))
    return sparse.vstack(blocks, format="csc")


def _copies_lp(base: highspy.HighsLp, full: sparse.csc_matrix, K: int, n_link: int,
               col_lower: np.ndarray, col_upper: np.ndarray) -> highspy.HighsLp:
    """The HiGHS model of K copies of ``base`` (matrix ``full`` of :func:`_stack_copies`),
    maximising the mean of the copies' objectives; linking rows free (set per solve)."""
    lp = highspy.HighsLp()
    lp.num_col_ = K * int(base.num_col_)
    lp.num_row_ = full.shape[0]
    lp.col_cost_ = np.tile(np.asarray(base.col_cost_), K) / K
    lp.col_lower_ = col_lower
    lp.col_upper_ = col_upper
    lp.row_lower_ = np.r_[np.tile(np.asarray(base.row_lower_), K),
                          np.full(n_link, -highspy.kHighsInf)]
    lp.row_upper_ = np.r_[np.tile(np.asarray(base.row_upper_), K),
                          np.full(n_link, highspy.kHighsInf)]
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = full.indptr
    lp.a_matrix_.index_ = full.indices
    lp.a_matrix_.value_ = full.data
    lp.integrality_ = list(base.integrality_) * K
    lp.sense_ = highspy.ObjSense.kMaximize
    return lp


def _highs(lp: highspy.HighsLp, options: dict) -> highspy.Highs:
    """A silent HiGHS instance holding ``lp``, with ``options`` set."""
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    for k, v in options.items():
        h.setOptionValue(k, v)
    h.passModel(lp)
    return h
