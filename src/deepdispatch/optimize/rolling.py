"""Deterministic rolling horizon: the day optimised in windows of H steps, C committed each.

For the scale grid, where the whole day's model is too large to solve to
optimality within the time limit. From step t = 0, 0 + C, 2C, ...: solve steps
t..t+H-1 exactly from the committed state (the aircraft only wait after the window, so
the window ends without foresight of what follows), commit the first C steps' flow, move
on. The first window also chooses the initial placement. Every window gets the previous
window's solution as a MIP start (it is feasible there: the committed steps agree, its
flights beyond the old window are waits, which stay allowed), so a time-limited window
never ends below continuing the previous plan.

One model is built per case and re-solved (:class:`deepdispatch.optimize.resolve.
FlowResolver`), exact or discretised as the optimiser's (``energy_step_kwh``; with
``rounding="up"`` the plan is feasible for the true dynamics and its replayed profit is at
least the model's value, see :mod:`deepdispatch.optimize.discretise`). The committed flow
is a whole-day flow of the graph; it is decomposed into per-aircraft actions
(:func:`deepdispatch.optimize.decompose.decompose`) and replayed through
:func:`deepdispatch.dynamics.simulate`.

With H = C = T the rolling horizon is one solve of the whole day: the exact optimum (tested).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from deepdispatch.dynamics import Trajectory, simulate
from deepdispatch.instance import Instance
from deepdispatch.optimize.decompose import decompose, flow_objective
from deepdispatch.optimize.graph import DEFAULT_MAX_ARCS, SOURCE_ARC
from deepdispatch.optimize.resolve import FlowResolver
from deepdispatch.optimize.result import ABS_GAP_TOL, OptimizeError

__all__ = ["RollingResult", "rolling_horizon"]


@dataclass
class RollingResult:
    """One rolling-horizon run.

    Attributes
    ----------
    placement : numpy.ndarray
        (N,) initial vertiport ids, in increasing vertiport order.
    actions : numpy.ndarray
        (T, N) paper action codes.
    flow : numpy.ndarray
        (n_arcs,) the committed whole-day arc counts on the graph of
        :func:`deepdispatch.optimize.graph.build_graph` with the same options (a MIP start
        of :func:`deepdispatch.optimize.flow.solve_flow`).
    trajectory : Trajectory
        The plan's replay (profit = ``trajectory.total_profit``).
    objective : float
        The model's value of the committed flow ($).
    status : str
        ``optimal`` if every window was solved to optimality, else the first window's
        shortfall (``time_limit_at_step_{t}``).
    build_seconds : float
        Wall time of building the resolver's model.
    seconds : float
        Wall time of the whole run (build included).
    window_seconds : list[float]
        HiGHS time of each window.
    stats : dict
        Arcs, windows, window, commit and energy_step_kwh of the run.
    profit : float
        The replayed profit ($), ``trajectory.total_profit``.
    """

    placement: np.ndarray
    actions: np.ndarray
    flow: np.ndarray  # (n_arcs,) the committed whole-day arc flow (a MIP start of solve_flow)
    trajectory: Trajectory
    objective: float
    status: str
    build_seconds: float
    seconds: float
    window_seconds: list[float] = field(default_factory=list)
    stats: dict = field(default_factory=dict)

    @property
    def profit(self) -> float:
        """The replayed profit ($), ``trajectory.total_profit``."""
        return self.trajectory.total_profit


def rolling_horizon(inst: Instance, *, window: int, commit: int, time_limit_s: float = 10.0,
                    # over 80 lines by its docstring of 11 parameters; its code is under 50
                    energy_step_kwh: float | None = None, rounding: str = "up",
                    max_arcs: int = DEFAULT_MAX_ARCS, threads: int = 1, seed: int = 0,
                    log=None) -> RollingResult:
    """Plan ``inst`` by a rolling horizon of ``window`` steps committing ``commit`` per solve.

    Parameters
    ----------
    inst : Instance
        The instance planned.
    window : int
        Steps optimised by each solve.
    commit : int
        Steps of each solve's flow kept before the next solve, 1 <= commit <= window.
    time_limit_s : float
        HiGHS limit per window (seconds).
    energy_step_kwh : float, optional
        The graph's energy step (kWh); None = exact.
    rounding : str
        The graph's rounding of flight energies; discretised plans must round ``"up"`` to
        be feasible.
    max_arcs : int
        The graph's largest number of arcs.
    threads : int
        HiGHS threads.
    seed : int
        HiGHS random seed.
    log : logging.Logger, optional
        Where each window's span, status and time is logged (``info``); None: silent.

    Returns
    -------
    RollingResult
        The committed plan, its flow, replay and times.

    Raises
    ------
    OptimizeError
        For a bad option, a window without a plan, or a plan that does not replay to at
        least its model value (to its model value within a cent when exact).
    """
    window, commit = int(window), int(commit)
    if not 1 <= commit <= window:
        raise OptimizeError(f"rolling horizon needs 1 <= commit <= window, got commit {commit}, "
                            f"window {window}")
    if energy_step_kwh is not None and rounding != "up":
        raise OptimizeError("a rolling-horizon plan must be feasible: discretise with "
                            "rounding 'up'")
    t_start = time.perf_counter()
    resolver = FlowResolver(inst, 1, time_limit_s=time_limit_s, threads=threads, seed=seed,
                            energy_step_kwh=energy_step_kwh, rounding=rounding, max_arcs=max_arcs)
    g = resolver.graph
    past = np.zeros(g.n_arcs, dtype=np.int64)
    status = "optimal"
    start = None
    for t in range(0, inst.T, commit):
        sol = resolver.solve(t, past, inst.demand[t], horizon=min(window, inst.T - t),
                             choose_placement=(t == 0), start=start)
        if sol.flow is None:
            raise OptimizeError(f"{inst.source}: rolling-horizon window at step {t} found no plan "
                                f"({sol.status}) in {time_limit_s} s")
        if sol.status != "optimal" and status == "optimal":
            status = f"{sol.status}_at_step_{t}"
        keep = (g.arc_t >= t) & (g.arc_t < t + commit)
        if t == 0:
            keep |= g.arc_kind == SOURCE_ARC
        past[keep] = sol.flow[keep]
        start = sol.columns
        if log is not None:
            log.info("%s: window %d-%d (%s) in %.2f s", inst.case, t, min(t + window, inst.T) - 1,
                     sol.status, sol.seconds)
    placement, actions = decompose(inst, g, past)
    traj = simulate(inst, placement, actions)
    objective = flow_objective(inst, g, past)
    diff = traj.total_profit - objective
    exact = energy_step_kwh is None
    if (exact and abs(diff) >= ABS_GAP_TOL) or (not exact and diff <= -ABS_GAP_TOL):
        raise OptimizeError(f"{inst.source}: rolling-horizon plan replays to "
                            f"{traj.total_profit:.6f}, model value {objective:.6f}")
    return RollingResult(
        placement=placement, actions=actions, flow=past, trajectory=traj, objective=objective,
        status=status, build_seconds=resolver.build_seconds, seconds=time.perf_counter() - t_start,
        window_seconds=list(resolver.solve_seconds),
        stats={"arcs": g.n_arcs, "windows": math.ceil(inst.T / commit), "window": window,
               "commit": commit, "energy_step_kwh": energy_step_kwh},
    )
