"""Online dispatch on a sampled day: one policy interface, one runner (SPEC section 9).

Information (SPEC section 9): at step t an online method knows the state (locations,
batteries), the realized requests of step t and only the mean (the instance's demand)
of later steps. :func:`run_online` enforces it by construction: a policy is built from
the case's *mean* instance and, at each step, is called with ``(t, location,
battery_kwh, demand_t)`` where ``demand_t`` is the read-only (M+1, M+1) demand of step t
of the day; it never receives the day itself. The joint action is then applied to the
day through :func:`deepdispatch.dynamics.step` (the one implementation of SPEC 4), so a
policy's actions up to step t depend on the day only through its demand of steps <= t
(non-anticipativity; tested for every policy in ``tests/test_stochastic.py``).

Policies here: :class:`OptPlanPolicy` (a fixed plan, e.g. the deterministic optimum's)
and :class:`GreedyPolicy` (the greedy baseline of :mod:`deepdispatch.baselines` on the
forecast); the rolling-horizon optimisers are in :mod:`deepdispatch.stochastic.mpc`, the
trained networks in :mod:`deepdispatch.stochastic.trained`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from deepdispatch.baselines import greedy_actions, rollout
from deepdispatch.dynamics import Trajectory
from deepdispatch.instance import Instance
from deepdispatch.stochastic.scenarios import scenario_instance

__all__ = ["OnlinePolicy", "OnlineRun", "run_online", "OptPlanPolicy", "GreedyPolicy", "forecast"]


class OnlinePolicy(Protocol):
    """An online dispatcher of one case (built from its mean instance).

    ``reset(placement)`` starts a day from ``placement`` ((N,) ids, batteries full);
    ``act(t, location, battery_kwh, demand_t)`` returns the joint action (N,) of step t
    from the state (ids (N,), kWh (N,)) and step t's realized demand (M+1, M+1).
    ``status`` is ``"ok"`` or what went wrong on the current day (e.g. a solver time-out).
    """

    status: str

    def reset(self, placement: np.ndarray) -> None: ...

    def act(self, t: int, location: np.ndarray, battery_kwh: np.ndarray,
            demand_t: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class OnlineRun:
    """One day of one online policy: its trajectory on the day, the wall-clock seconds
    of each step's decision (shape (T,)) and the policy's status."""

    trajectory: Trajectory
    step_seconds: np.ndarray
    status: str

    @property
    def profit(self) -> float:
        return self.trajectory.total_profit

    @property
    def online_seconds(self) -> float:
        return float(self.step_seconds.sum())


def run_online(day: Instance, policy: OnlinePolicy, placement: np.ndarray) -> OnlineRun:
    """Run ``policy`` through ``day`` (an instance holding the day's realized demand).

    The policy sees step t's demand only at step t (a read-only copy) and the state
    reached by the dynamics; batteries start full at ``placement``.
    """
    loc = np.asarray(placement, dtype=np.int64).copy()
    day.check_placement(loc)
    policy.reset(loc.copy())
    secs: list[float] = []

    def act(t: int, location: np.ndarray, battery_kwh: np.ndarray) -> np.ndarray:
        d_t = np.array(day.demand[t], dtype=np.int64)
        d_t.setflags(write=False)
        t0 = time.perf_counter()
        a = policy.act(t, location.copy(), battery_kwh.copy(), d_t)
        secs.append(time.perf_counter() - t0)
        return a

    traj = rollout(day, loc, act)
    return OnlineRun(trajectory=traj, step_seconds=np.array(secs), status=str(policy.status))


def forecast(mean: Instance, t: int, demand_t: np.ndarray) -> np.ndarray:
    """What an online method knows at step t: (T, M+1, M+1) demand, step t realized,
    the mean elsewhere (steps before t are the mean too: they are over)."""
    d = np.array(mean.demand, dtype=np.int64)
    d[t] = demand_t
    return d


class OptPlanPolicy:
    """A fixed plan ((T, N) paper action codes), executed as is whatever the demand."""

    def __init__(self, actions: np.ndarray):
        self.actions = np.asarray(actions, dtype=np.int64)
        self.status = "ok"

    def reset(self, placement: np.ndarray) -> None:
        self.status = "ok"

    def act(self, t, location, battery_kwh, demand_t):
        return self.actions[t].copy()


class GreedyPolicy:
    """The greedy baseline closed-loop on the forecast.

    :func:`deepdispatch.baselines.greedy_actions` reads the demand of steps t and t + 1
    (its one-step lookahead); here it acts on an instance whose step t is the realized
    demand and whose step t + 1 is the mean (:func:`forecast`), so it never sees the
    day's later demand.
    """

    def __init__(self, mean: Instance):
        self.mean = mean
        self.status = "ok"

    def reset(self, placement: np.ndarray) -> None:
        self.status = "ok"

    def act(self, t, location, battery_kwh, demand_t):
        known = scenario_instance(self.mean, forecast(self.mean, t, demand_t) * self.mean.feasible)
        return greedy_actions(known, t, location, battery_kwh)
