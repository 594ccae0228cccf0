"""stable-baselines3 callbacks of DQN training, one concern each, combined with
``CallbackList`` by :func:`deepdispatch.agents.train.train` in this order:

1. :class:`CurveCallback`: the training curve (one row per episode).
2. :class:`GreedyEvalCallback`: the greedy plan every ``eval_every_episodes`` episodes;
   keeps the best plan and (``keep_best``) the network that made it. Evaluation reads
   the network and steps its own environment only: it never changes training (tested).
3. :class:`DemoSearchCallback`: search-guided demonstrations (``demo_search_evals`` > 0):
   local searches from the best plan so far, whose best plan is replayed into the replay
   buffer (:meth:`~deepdispatch.agents.dqn.DispatchDQN.set_demo`).
4. :class:`EarlyStopCallback`: ends training once the greedy evaluations have stopped
   improving (``early_stop_patience`` > 0).
5. :class:`ProgressLogCallback`: a log line every 10% of training.

Each callback counts episodes on its own from the ``dones`` of the single training env.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from deepdispatch.agents.common import demo_episode, greedy_actions, greedy_episode, make_env
from deepdispatch.agents.profiles import DQNHyper
from deepdispatch.agents.rollout import rollout_plan
from deepdispatch.instance import Instance
from deepdispatch.localsearch import improve_plan

__all__ = ["CURVE_COLUMNS", "EVAL_COLUMNS", "EVALS_FILE", "CurveCallback", "GreedyEvalCallback",
           "ScoredEvalCallback", "DemoSearchCallback", "EarlyStopCallback", "ProgressLogCallback"]

log = logging.getLogger(__name__)

CURVE_COLUMNS = ["episode", "timesteps", "episode_reward", "episode_profit", "exploration_rate"]
EVAL_COLUMNS = ["episode", "timesteps", "value", "cpu_seconds", "eval_seconds"]
EVALS_FILE = "evaluations.csv"  # a training run's greedy evaluations (EVAL_COLUMNS)


class CurveCallback(BaseCallback):
    """Per training episode: episode, timesteps, episode_reward, episode_profit (dollars,
    from the dynamics via ``info["profit"]``), exploration_rate (:data:`CURVE_COLUMNS`)."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[tuple] = []
        self._reward = 0.0
        self._profit = 0.0

    def _on_step(self) -> bool:
        self._reward += float(self.locals["rewards"][0])
        self._profit += self.locals["infos"][0]["profit"]
        if self.locals["dones"][0]:
            self.rows.append((len(self.rows) + 1, self.num_timesteps, self._reward, self._profit,
                              float(self.model.exploration_rate)))
            self._reward = self._profit = 0.0
        return True


class GreedyEvalCallback(BaseCallback):
    """The greedy plan of the online network after every ``every``-th episode (and on
    :meth:`evaluate`): ``best_profit``, ``best_actions``, ``best_episode`` of the best so
    far and, with ``keep_best``, a copy of that network's parameters (:meth:`restore_best`).

    ``history`` holds one row per evaluation (:data:`EVAL_COLUMNS`): the episode, the
    timesteps, the value (greedy profit in dollars, or the score), the process's CPU
    seconds since the callback was made and the CPU seconds of the evaluation itself, so
    that a run's evaluations can be read back (what a shorter training or rarer
    evaluations would have kept: ``benchmarks/bench_early_stop.py``; the training writes
    them to ``evaluations.csv``);
    ``since_best``: evaluations since the best one (0 right after a better one).

    Parameters
    ----------
    inst : Instance
        The instance the greedy plans are played on.
    placement : numpy.ndarray
        (N,) initial vertiport ids of the plans.
    hyper : DQNHyper
        The run's hyperparameters (``eval_every_episodes`` as ``every``, ``keep_best``,
        and the environment's settings).
    """

    def __init__(self, inst: Instance, placement: np.ndarray, hyper: DQNHyper) -> None:
        super().__init__()
        self.inst, self.placement = inst, placement
        self.env = make_env(inst, placement, hyper)
        self.every = hyper.eval_every_episodes
        self.keep_best = hyper.keep_best
        self.episodes = 0
        self.best_profit = -np.inf
        self.best_actions: np.ndarray | None = None
        self.best_episode: int | None = None
        self.best_state: dict | None = None
        self.history: list[tuple[int, int, float, float]] = []
        self.since_best = 0
        self._cpu0 = time.process_time()

    def _on_step(self) -> bool:
        if self.locals["dones"][0]:
            self.episodes += 1
            if self.episodes % self.every == 0:
                self.evaluate()
        return True

    def _record(self, value: float, started: float) -> bool:
        """Append an evaluation (begun at process time ``started``) to ``history``; True
        when it beats the best so far."""
        now = time.process_time()
        self.history.append((self.episodes, self.num_timesteps, float(value), now - self._cpu0,
                             now - started))
        better = value > self.best_profit + 1e-9
        self.since_best = 0 if better else self.since_best + 1
        return better

    def evaluate(self) -> float:
        """Profit of the current network's greedy plan; remembers it when it is the best.

        Returns
        -------
        float
            The greedy plan's profit in dollars.
        """
        started = time.process_time()
        acts, profit = greedy_episode(self.model.q_net, self.env)
        if self._record(profit, started):
            self.best_profit, self.best_episode, self.best_actions = profit, self.episodes, acts
            if self.keep_best:
                self.best_state = {k: v.clone() for k, v in self.model.q_net.state_dict().items()}
        return profit

    def restore_best(self) -> None:
        """Load the kept network into the model's online and target networks (keep_best)."""
        if self.keep_best and self.best_state is not None:
            self.model.q_net.load_state_dict(self.best_state)
            self.model.q_net_target.load_state_dict(self.best_state)


class ScoredEvalCallback(GreedyEvalCallback):
    """:class:`~deepdispatch.agents.callbacks.GreedyEvalCallback` whose evaluations rank a
    network by ``score(q_net)`` (higher is better); ``best_actions`` stays the greedy plan
    on the instance of the best-scored network.

    Parameters
    ----------
    inst : Instance
        The instance of the greedy plan kept as ``best_actions``.
    placement : numpy.ndarray
        (N,) initial vertiport ids of that plan.
    hyper : DQNHyper
        The run's hyperparameters, as for :class:`GreedyEvalCallback`.
    score : Callable[[Any], float]
        Called with the online Q-network; its value ranks the network (higher is better).
    """

    def __init__(self, inst: Instance, placement: np.ndarray, hyper: DQNHyper,
                 score: Callable[[Any], float]) -> None:
        super().__init__(inst, placement, hyper)
        self.score = score

    def evaluate(self) -> float:
        """Score of the current network; remembers it (and its greedy plan on the instance)
        when it is the best.

        Returns
        -------
        float
            ``score(q_net)``.
        """
        started = time.process_time()
        value = float(self.score(self.model.q_net))
        if self._record(value, started):
            self.best_profit, self.best_episode = value, self.episodes
            self.best_actions = greedy_actions(self.model.q_net, self.env)
            if self.keep_best:
                self.best_state = {k: v.clone() for k, v in self.model.q_net.state_dict().items()}
        return value


class DemoSearchCallback(BaseCallback):
    """Search-guided demonstrations: ``demo_searches`` local searches
    (:func:`deepdispatch.localsearch.improve_plan`, ``demo_search_evals`` plans each, kicks
    of ``demo_kick`` cells) at fractions ``demo_start + k (1 - demo_start) / K`` of the
    ``total`` timesteps, each from the best of the best greedy plan (``evaluator``), the
    current demonstration and (``demo_rollout`` > 0) a rollout of the current network.
    A better plan becomes the model's demonstration, replayed every ``demo_every`` episodes.

    Parameters
    ----------
    inst : Instance
        The instance searched on.
    placement : numpy.ndarray
        (N,) initial vertiport ids of the plans.
    hyper : DQNHyper
        The run's hyperparameters (the ``demo_*`` fields).
    total : int
        The run's planned timesteps, of which the search times are fractions.
    evaluator : GreedyEvalCallback
        The greedy evaluations whose best plan a search may start from.

    Raises
    ------
    ValueError
        When ``demo_search_evals`` <= 0.
    """

    def __init__(self, inst: Instance, placement: np.ndarray, hyper: DQNHyper, total: int,
                 evaluator: GreedyEvalCallback) -> None:
        super().__init__()
        if hyper.demo_search_evals <= 0:
            raise ValueError("DemoSearchCallback needs demo_search_evals > 0")
        self.inst, self.placement, self.hyper, self.total = inst, placement, hyper, total
        self.evaluator = evaluator
        k, start = hyper.demo_searches, hyper.demo_start
        self.search_at = [start + j * (1.0 - start) / k for j in range(k)]
        self.demo_actions: np.ndarray | None = None
        self.demo_profit = -np.inf
        self.searches = 0
        self.seconds = 0.0
        self.episodes = 0

    def _on_step(self) -> bool:
        if self.locals["dones"][0]:
            self.episodes += 1
            if self.search_at and self.num_timesteps >= self.search_at[0] * self.total:
                self.search_at.pop(0)
                self.search()
        return True

    def search(self) -> None:
        """Run one local search from the best plan known now; a better result becomes the
        model's demonstration. Logs the search."""
        t0 = time.perf_counter()
        ev = self.evaluator
        if ev.best_actions is None:
            ev.evaluate()
        base, base_profit = ev.best_actions, ev.best_profit
        if self.demo_profit > base_profit:
            base, base_profit = self.demo_actions, self.demo_profit
        if self.hyper.demo_rollout > 0:
            ro = rollout_plan(self.model.numpy_q,
                              lambda: make_env(self.inst, self.placement, self.hyper),
                              passes=self.hyper.demo_rollout)
            if ro.profit > base_profit + 1e-9:
                base, base_profit = ro.actions, ro.profit
        res = improve_plan(self.inst, self.placement, base, max_evals=self.hyper.demo_search_evals,
                           kick=self.hyper.demo_kick, seed=[int(self.model.seed), self.searches])
        self.searches += 1
        if res.profit > self.demo_profit + 1e-9:
            episode, term, profit = demo_episode(self.inst, self.placement, res.actions, self.hyper,
                                                 self.model.aircraft_transitions)
            self.model.set_demo(episode, term, self.hyper.demo_every)
            self.demo_actions, self.demo_profit = res.actions, profit
        self.seconds += time.perf_counter() - t0
        log.info("%s %s: search %d at episode %d: $%.2f from $%.2f (%d plans scored, %d kicks, "
                 "%.1f s); demonstration $%.2f", self.hyper.method, self.inst.case, self.searches,
                 self.episodes, res.profit, res.start_profit, res.evals, res.kicks,
                 time.perf_counter() - t0, self.demo_profit)


class EarlyStopCallback(BaseCallback):
    """Ends training at the first evaluation of ``evaluator`` at or past ``start`` x
    ``total`` timesteps after which ``patience`` evaluations in a row have not beaten the
    best (``early_stop_start``, ``early_stop_patience`` of the hyperparameters).

    Keep-best already keeps the best network, so a stop only skips training that has not
    produced a better one for a while. The exploration and team-spirit schedules stay
    fractions of the planned ``total``: a stopped run is the full run cut short, step for
    step (tested), which is what lets ``benchmarks/bench_early_stop.py`` read every rule's
    outcome off full runs. ``stopped_at``: the timesteps at the stop (None: ran to the end).

    Parameters
    ----------
    evaluator : GreedyEvalCallback
        The greedy evaluations watched.
    total : int
        The run's planned timesteps.
    start : float
        No stop before ``start`` x ``total`` timesteps (``early_stop_start``).
    patience : int
        Evaluations in a row without a better one that stop training
        (``early_stop_patience``, >= 1).

    Raises
    ------
    ValueError
        When ``patience`` < 1.
    """

    def __init__(self, evaluator: GreedyEvalCallback, total: int, start: float,
                 patience: int) -> None:
        super().__init__()
        if patience < 1:
            raise ValueError(f"EarlyStopCallback needs patience >= 1, got {patience}")
        self.evaluator, self.total, self.start, self.patience = evaluator, total, start, patience
        self.stopped_at: int | None = None
        self._seen = 0  # evaluations of the evaluator already considered

    def _on_step(self) -> bool:
        seen, self._seen = self._seen, len(self.evaluator.history)
        if self._seen == seen:  # no evaluation since the last check
            return True
        since = self.evaluator.since_best
        if self.num_timesteps >= self.start * self.total and since >= self.patience:
            self.stopped_at = self.num_timesteps
            log.info("early stop at %d of %d steps: no better greedy evaluation in the last %d",
                     self.num_timesteps, self.total, since)
            return False
        return True


class ProgressLogCallback(BaseCallback):
    """A log line at every 10% of the ``total`` timesteps: episodes, epsilon, the mean
    profit of the last 50 training episodes, the best greedy profit, seconds.

    Parameters
    ----------
    inst : Instance
        The instance trained on (its case names the log lines).
    method : str
        The method trained, for the log lines.
    total : int
        The run's planned timesteps.
    curve : CurveCallback
        The training curve the mean profit is read from.
    evaluator : GreedyEvalCallback
        The greedy evaluations the best profit is read from.
    """

    def __init__(self, inst: Instance, method: str, total: int, curve: CurveCallback,
                 evaluator: GreedyEvalCallback) -> None:
        super().__init__()
        self.inst, self.method, self.total = inst, method, total
        self.curve, self.evaluator = curve, evaluator
        self.next_log = 0.1
        self.t0 = time.perf_counter()

    def _on_step(self) -> bool:
        frac = self.num_timesteps / self.total
        if frac >= self.next_log:
            self.next_log += 0.1
            rows = self.curve.rows
            recent = [r[3] for r in rows[-50:]]
            log.info("%s %s: %3.0f%% %d/%d steps, %d episodes, eps %.3f, mean profit (last "
                     "50 ep.) $%.2f, best greedy $%.2f, %.0f s", self.method, self.inst.case,
                     100 * frac, self.num_timesteps, self.total, len(rows),
                     self.model.exploration_rate, np.mean(recent) if recent else float("nan"),
                     self.evaluator.best_profit, time.perf_counter() - self.t0)
        return True
