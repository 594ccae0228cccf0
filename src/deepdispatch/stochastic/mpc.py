"""Rolling-horizon optimisers: ``mpc`` (mean lookahead), ``mpc_tuned`` (a learned forecast)
and ``mpc_saa`` (sampled lookahead).

At every step t, from the real state (locations, batteries), ``mpc`` solves exactly the
remaining steps t..T-1 with step t's realized demand and the mean demand after it, and
applies only step t's actions (through the dynamics, by the runner of
:mod:`deepdispatch.stochastic.online`). ``mpc_saa`` does the same with a sample-average
lookahead: K copies of the remaining problem, copy k facing step t's realized demand
and then the k-th of K sampled futures (training-stream days, the same at every step and
on every test day), the copies' step-t actions forced equal (the first stage), the
objective the mean of the copies' profits.

``mpc_tuned`` is ``mpc`` planning against ``scale`` x the mean demand after step t, the
scale learned per case from the profit it realises on training days
(:mod:`deepdispatch.stochastic.tuned`).

**Re-solved, not rebuilt**

Both re-solve one flow model per case, built once:
:class:`deepdispatch.optimize.resolve.FlowResolver` (the bounds each solve changes are
listed there). Each solve starts from the real state at t: every state the dynamics
reach is a node of the exact graph (the graph holds every valid move from every
reachable state; a refused flight is a wait arc). No MIP start is handed over, so each
solve is a function of its bounds alone and the actions are a function of (t, state,
demand of steps <= t): non-anticipative and reproducible.

Step t's flow is dealt to the aircraft as :func:`deepdispatch.optimize.decompose.decompose`
does (the aircraft at a node take its used out-arcs in arc order). The joint action fits
the pads and every flight is valid, so the dynamics alter nothing and step t earns what
the model says.
"""

from __future__ import annotations

import numpy as np

from deepdispatch.instance import Instance
from deepdispatch.optimize.resolve import FlowResolver

__all__ = ["MPCPolicy", "TunedMPCPolicy", "SAAPolicy", "ONE_FUTURE_FEASIBILITY_JUMP"]

# HiGHS's feasibility jump in the one-future re-solves (mpc, mpc_tuned and its tuning,
# hindsight): off, mpc's re-solves of the 36 cases' pilot days took 26% less HiGHS time, each
# at the same optimum (docs/benchmarks/default_run.md, "HiGHS's feasibility jump").
# mpc_saa's K-copy models keep HiGHS's default: there it saved nothing measurable.
ONE_FUTURE_FEASIBILITY_JUMP = False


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
        self._prev = self.resolver.nodes_of(0, placement,
                                            np.full(len(placement), self.resolver.mean.battery_kwh))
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
             else self.resolver.actions_at(t, nodes, sol.flow))
        self._prev, self._t = nodes, t + 1
        return a


class MPCPolicy(_RollingPolicy):
    """``mpc``: exact re-optimisation of the remaining steps, mean demand after step t.

    Parameters
    ----------
    mean : Instance
        The case's mean instance (the forecast).
    time_limit_s : float
        HiGHS's limit per re-solve, in seconds.
    threads : int
        HiGHS's threads.
    seed : int
        HiGHS's seed.
    feasibility_jump : bool
        HiGHS's feasibility-jump heuristic in every re-solve
        (:class:`~deepdispatch.optimize.resolve.FlowResolver`).
    """

    def __init__(self, mean: Instance, *, time_limit_s: float = 60.0, threads: int = 1,
                 seed: int = 0, feasibility_jump: bool = ONE_FUTURE_FEASIBILITY_JUMP):
        super().__init__(FlowResolver(mean, 1, time_limit_s=time_limit_s, threads=threads,
                                      seed=seed, feasibility_jump=feasibility_jump), None)


class TunedMPCPolicy(_RollingPolicy):
    """``mpc_tuned``: :class:`MPCPolicy` planning against ``scale`` x the mean demand after
    step t (step t's realized demand as it is).

    Parameters
    ----------
    mean : Instance
        The case's mean instance (the forecast).
    scale : float
        The forecast's scale (> 0).
    time_limit_s : float
        HiGHS's limit per re-solve, in seconds.
    threads : int
        HiGHS's threads.
    seed : int
        HiGHS's seed.
    resolver : FlowResolver, optional
        A built one-future model of the case to re-solve (e.g. shared by the scales a
        tuning tries; the three settings above are then its own); None builds one.

    Raises
    ------
    ValueError
        When ``scale`` is not > 0.
    """

    def __init__(self, mean: Instance, scale: float, *, time_limit_s: float = 60.0,
                 threads: int = 1, seed: int = 0, resolver: FlowResolver | None = None):
        if not float(scale) > 0:
            raise ValueError(f"mpc_tuned: the forecast scale must be > 0, got {scale}")
        self.scale = float(scale)
        resolver = resolver or FlowResolver(mean, 1, time_limit_s=time_limit_s, threads=threads,
                                            seed=seed,
                                            feasibility_jump=ONE_FUTURE_FEASIBILITY_JUMP)
        super().__init__(resolver, (self.scale * np.asarray(mean.demand, dtype=float))[None])


class SAAPolicy(_RollingPolicy):
    """``mpc_saa``: sample-average lookahead over the K days ``futures``.

    Parameters
    ----------
    mean : Instance
        The case's mean instance.
    futures : numpy.ndarray
        (K, T, M+1, M+1) training-stream days; copy k sees future k's demand after step t.
    time_limit_s : float
        HiGHS's limit per re-solve, in seconds.
    threads : int
        HiGHS's threads.
    seed : int
        HiGHS's seed.
    """

    def __init__(self, mean: Instance, futures: np.ndarray, *, time_limit_s: float = 60.0,
                 threads: int = 1, seed: int = 0):
        futures = np.asarray(futures, dtype=np.int64)
        super().__init__(FlowResolver(mean, futures.shape[0], time_limit_s=time_limit_s,
                                      threads=threads, seed=seed), futures)

