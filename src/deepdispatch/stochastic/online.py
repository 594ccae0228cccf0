"""Online dispatch on a sampled day: the stage's simple policies (docs/spec.md section 9).

Information (docs/spec.md section 9): at step t an online method knows the state
(locations, batteries), the realized requests of step t and only the mean (the instance's
demand) of later steps. Every policy follows the interface of :mod:`deepdispatch.policy`
and is run by its one runner, :func:`deepdispatch.policy.run_online`, which enforces it by
construction: a policy is built from the case's *mean* instance and, at each step, is
called with ``(t, location, battery_kwh, demand_t)`` where ``demand_t`` is the read-only
(M+1, M+1) demand of step t of the day; it never receives the day itself. The joint action
is then applied to the day through :func:`deepdispatch.dynamics.step` (the one
implementation of the dynamics), so a policy's actions up to step t depend on the day only
through its demand of steps <= t (non-anticipativity; tested for every policy in
``tests/test_stochastic.py``).

Policies here: :class:`OptPlanPolicy` (a fixed plan, e.g. the deterministic optimum's)
and :class:`GreedyPolicy` (the greedy baseline of :mod:`deepdispatch.baselines` on the
forecast); the rolling-horizon optimisers are in :mod:`deepdispatch.stochastic.mpc`, the
trained networks in :mod:`deepdispatch.stochastic.trained`.
"""

from __future__ import annotations

import numpy as np

from deepdispatch.baselines import greedy_actions
from deepdispatch.instance import Instance
from deepdispatch.stochastic.scenario_files import scenario_instance

__all__ = ["OptPlanPolicy", "GreedyPolicy", "forecast"]


def forecast(mean: Instance, t: int, demand_t: np.ndarray) -> np.ndarray:
    """What an online method knows at step t.

    Parameters
    ----------
    mean : Instance
        The case's mean instance.
    t : int
        The step.
    demand_t : numpy.ndarray
        (M+1, M+1) the realized requests of step t.

    Returns
    -------
    numpy.ndarray
        (T, M+1, M+1) demand, int64: step t realized, the mean elsewhere (steps before t
        are the mean too: they are over).
    """
    d = np.array(mean.demand, dtype=np.int64)
    d[t] = demand_t
    return d


class OptPlanPolicy:
    """A fixed plan, executed as is whatever the demand.

    Parameters
    ----------
    actions : numpy.ndarray
        (T, N) paper action codes.
    """

    def __init__(self, actions: np.ndarray):
        self.actions = np.asarray(actions, dtype=np.int64)
        self.status = "ok"

    def reset(self, placement: np.ndarray) -> None:
        """Start a day; the plan's actions do not depend on the placement.

        Parameters
        ----------
        placement : numpy.ndarray
            (N,) vertiport ids (unused).
        """
        self.status = "ok"

    def act(self, t, location, battery_kwh, demand_t):
        """The plan's actions of step ``t``, whatever the state and the requests.

        Parameters
        ----------
        t : int
            The step.
        location : numpy.ndarray
            (N,) the aircraft's vertiports (unused).
        battery_kwh : numpy.ndarray
            (N,) the batteries in kWh (unused).
        demand_t : numpy.ndarray
            (M+1, M+1) step t's requests (unused).

        Returns
        -------
        numpy.ndarray
            (N,) a copy of the plan's step t.
        """
        return self.actions[t].copy()


class GreedyPolicy:
    """The greedy baseline closed-loop on the forecast.

    :func:`deepdispatch.baselines.greedy_actions` reads the demand of steps t and t + 1
    (its one-step lookahead); here it acts on an instance whose step t is the realized
    demand and whose step t + 1 is the mean (:func:`forecast`), so it never sees the
    day's later demand.

    Parameters
    ----------
    mean : Instance
        The case's mean instance (the forecast).
    """

    def __init__(self, mean: Instance):
        self.mean = mean
        self.status = "ok"

    def reset(self, placement: np.ndarray) -> None:
        """Start a day (the greedy rule keeps no state).

        Parameters
        ----------
        placement : numpy.ndarray
            (N,) vertiport ids (unused).
        """
        self.status = "ok"

    def act(self, t, location, battery_kwh, demand_t):
        """The greedy baseline's actions at step ``t`` on the forecast (:func:`forecast`).

        Parameters
        ----------
        t : int
            The step.
        location : numpy.ndarray
            (N,) the aircraft's vertiports.
        battery_kwh : numpy.ndarray
            (N,) the batteries in kWh.
        demand_t : numpy.ndarray
            (M+1, M+1) step t's realized requests.

        Returns
        -------
        numpy.ndarray
            (N,) action codes (:func:`deepdispatch.baselines.greedy_actions`).
        """
        known = scenario_instance(self.mean, forecast(self.mean, t, demand_t) * self.mean.feasible)
        return greedy_actions(known, t, location, battery_kwh)
