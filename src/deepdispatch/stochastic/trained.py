"""Trained dispatchers online (SPEC section 9): ``ma_dqn`` and ``ma_dqn_stoch``.

**Acting online**

:class:`QNetworkPolicy` is the greedy policy of a trained MA-DQN network behind the
:class:`~deepdispatch.policy.Policy` interface: a :class:`deepdispatch.envs.AgentPolicy`
of the network on the sequential view of the case's *mean* instance. At step t it begins
that view's step t from the real state and step t's realized requests
(:meth:`~deepdispatch.envs.sequential.SequentialCore.start_step`); the aircraft then decide in
aircraft order exactly as in training (the same observations, provisional state and
masks), and the joint action is returned to the runner, which applies it to the day
through the dynamics. The view's observation reads step t's remaining demand from the
realized requests and its next-step features (outbound demand of step t+1, E(t+1)) from
the mean instance, so the policy is non-anticipative by construction. On the mean day it
is the run's own greedy plan (tested).

**Methods**

- ``ma_dqn``: the networks the pipeline trains on the mean day
  (``results/train/ma_dqn/seed{seed}/{case}/``), one run per trained seed.
- ``ma_dqn_stoch``: :func:`train_stochastic`, MA-DQN with the same profile trained on
  sampled training days: every training episode is played on a fresh day of the
  ``train`` stream (:func:`~deepdispatch.stochastic.scenarios.training_days`), never a
  test day, through :func:`deepdispatch.agents.train.train`'s ``demand_sampler``; the
  environment's observations are the online ones (realized requests of step t, the
  mean's next step), so the network learns on what it will see. Keep-best ranks the
  greedy evaluations by the network's mean online profit on ``eval_days`` fixed
  training days held out from the training episodes (``score``): run seed r uses the
  training-stream days from r x :data:`SEED_BLOCK` on, the first ``eval_days`` of them for
  the evaluations and the rest, in order, one per episode (test days skipped). Its
  ``hyperparameters.json`` records that under :data:`STOCH_KEY`.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from deepdispatch.agents.common import RECORD_FILE, load_trained_policy
from deepdispatch.agents.numpy_q import NumpyQ
from deepdispatch.agents.profiles import MAHyper
from deepdispatch.envs.agent import AgentPolicy
from deepdispatch.envs.multi import SequentialDispatchEnv
from deepdispatch.instance import Instance, load_instance
from deepdispatch.plans import read_placement
from deepdispatch.policy import run_online
from deepdispatch.stochastic.scenario_files import scenario_instance
from deepdispatch.stochastic.scenarios import DemandModel, possible_test_days, training_days

__all__ = ["SEED_BLOCK", "STOCH_KEY", "TrainedRun", "load_run", "read_run_record", "training_case",
           "QNetworkPolicy", "online_profit", "stochastic_days", "train_stochastic"]

log = logging.getLogger(__name__)

SEED_BLOCK = 1_000_000  # training-stream days reserved for each run seed of ma_dqn_stoch
STOCH_KEY = "training_demand"  # hyperparameters.json: how an ma_dqn_stoch run's days were drawn


@dataclass(frozen=True)
class TrainedRun:
    """A trained MA-DQN run.

    Attributes
    ----------
    path : Path
        The run's directory.
    q : NumpyQ
        Its greedy Q-values.
    hyper : MAHyper
        Its hyperparameters.
    record : dict[str, Any]
        The record of ``hyperparameters.json``.
    placement : numpy.ndarray
        The placement (N,) it was trained from.
    """

    path: Path
    q: NumpyQ
    hyper: MAHyper
    record: dict[str, Any]
    placement: np.ndarray

    @property
    def seed(self) -> int:
        """The run's seed (its record's)."""
        return int(self.record["seed"])

    @property
    def stochastic(self) -> bool:
        """Trained on sampled days (ma_dqn_stoch)?"""
        return STOCH_KEY in self.record


def load_run(run_dir: str | Path, inst: Instance) -> TrainedRun:
    """Load the run written by :func:`deepdispatch.agents.train.train` into ``run_dir``
    (no torch).

    Parameters
    ----------
    run_dir : str or Path
        The run's directory (``q_network.npz``, ``hyperparameters.json``).
    inst : Instance
        The case's instance.

    Returns
    -------
    TrainedRun
        The run.

    Raises
    ------
    ValueError
        When it is not an ma_dqn run of that case.
    FileNotFoundError
        When a file is missing.
    """
    q, hyper, record, placement = load_trained_policy(run_dir, inst, method="ma_dqn")
    return TrainedRun(path=Path(run_dir), q=q, hyper=hyper, record=record, placement=placement)


def training_case(instance_file: str | Path, plan_file: str | Path, demand: dict[str, Any],
                  scenario_seed: int, max_days: int
                  ) -> tuple[Instance, np.ndarray, DemandModel, np.ndarray]:
    """What every training rule of the stage starts from.

    Parameters
    ----------
    instance_file : str or Path
        The case's instance file (the mean).
    plan_file : str or Path
        The optimiser's plan; its t = 0 locations are the placement.
    demand : dict[str, Any]
        The days' demand model: {distribution, dispersion, sigma}.
    scenario_seed : int
        The seed of the days' streams.
    max_days : int
        How many of the test stream's first days are possible test days.

    Returns
    -------
    tuple[Instance, numpy.ndarray, DemandModel, numpy.ndarray]
        The case's instance (the mean), the placement (N,), the days' demand model and
        the possible test days of ``scenario_seed`` (the test stream's first ``max_days``:
        never trained on).
    """
    inst = load_instance(instance_file)
    model = DemandModel.from_dict(dict(demand))
    return (inst, read_placement(plan_file, inst), model,
            possible_test_days(inst, model, int(scenario_seed), int(max_days)))


def read_run_record(run_dir: str | Path, method: str, mean: Instance, keys: tuple[str, ...] = ()
                    ) -> tuple[dict[str, Any], np.ndarray]:
    """The record and placement of the stage's training run of ``method`` in ``run_dir``.

    Parameters
    ----------
    run_dir : str or Path
        The run's directory.
    method : str
        The method the run must be of.
    mean : Instance
        The case's mean instance; the run must be of its case.
    keys : tuple[str, ...]
        The record's keys the method needs besides method, case, seed and placement.

    Returns
    -------
    tuple[dict[str, Any], numpy.ndarray]
        The run's ``hyperparameters.json`` (with keys method, case, seed, placement and
        ``keys``) and its placement (N,).

    Raises
    ------
    ValueError
        Naming the file when a key is missing or the run is another method's or case's, or
        its placement does not fit the case.
    """
    path = Path(run_dir) / RECORD_FILE
    record = json.loads(path.read_text())
    for key in ("method", "case", "seed", "placement", *keys):
        if key not in record:
            raise ValueError(f"{path}: key {key!r} missing (expected an {method} run)")
    if record["method"] != method or record["case"] != mean.case:
        raise ValueError(f"{path}: a run of {record['method']} on {record['case']}, expected "
                         f"{method} on {mean.case}")
    placement = np.asarray(record["placement"], dtype=np.int64)
    mean.check_placement(placement)
    return record, placement


class QNetworkPolicy(AgentPolicy):
    """The greedy policy of an MA-DQN network acting online (module docstring): an
    :class:`~deepdispatch.envs.AgentPolicy` of the network on the sequential view of the
    case's mean instance, with the run's observation options.

    Parameters
    ----------
    mean : Instance
        The case's mean instance (the one the network's observations are built on).
    q : NumpyQ
        :class:`~deepdispatch.agents.numpy_q.NumpyQ` (or anything with
        ``act(obs) -> code``).
    hyper : MAHyper
        The run's hyperparameters (reward, observation options).
    placement : numpy.ndarray
        Any valid placement (N,) (the view needs one to exist; each step begins from the
        given state).

    Raises
    ------
    ValueError
        When ``hyper`` is not MA-DQN hyperparameters.
    """

    def __init__(self, mean: Instance, q, hyper: MAHyper, placement: np.ndarray):
        if not isinstance(hyper, MAHyper):
            raise ValueError("QNetworkPolicy needs MA-DQN hyperparameters, got "
                             f"{type(hyper).__name__}")
        self.q = q
        env = SequentialDispatchEnv(mean, placement, hyper.reward, obs_mask=hyper.masking,
                                    obs_extra=hyper.obs_extra)
        super().__init__(q.act, env)


def online_profit(q, hyper: MAHyper, mean: Instance, placement: np.ndarray,
                  days: Sequence[Instance]) -> float:
    """Mean profit of the network's online policy over ``days``: what ``ma_dqn_stoch``'s
    keep-best ranks networks by.

    Parameters
    ----------
    q : NumpyQ
        The network (anything with ``act(obs) -> code``).
    hyper : MAHyper
        The run's hyperparameters.
    mean : Instance
        The case's mean instance.
    placement : numpy.ndarray
        (N,) vertiport ids every day starts from.
    days : Sequence[Instance]
        Day instances.

    Returns
    -------
    float
        The mean profit in $.
    """
    policy = QNetworkPolicy(mean, q, hyper, placement)
    return float(np.mean([run_online(day, policy, placement).profit for day in days]))


def stochastic_days(mean: Instance, demand: DemandModel, scenario_seed: int, run_seed: int,
                    eval_days: int,
                    exclude: np.ndarray | None = None) -> tuple[np.ndarray, Iterator[np.ndarray]]:
    """The evaluation days and the training episodes' days of run seed ``run_seed`` (module
    docstring).

    Both are training-stream days of ``scenario_seed`` from ``run_seed * SEED_BLOCK`` on,
    none equal to a day of ``exclude``.

    Parameters
    ----------
    mean : Instance
        The case's mean instance.
    demand : DemandModel
        How the days are drawn.
    scenario_seed : int
        The seed of the days' streams.
    run_seed : int
        The run's seed.
    eval_days : int
        K, the evaluation days held out (>= 1).
    exclude : numpy.ndarray, optional
        The test days.

    Returns
    -------
    tuple[numpy.ndarray, Iterator[numpy.ndarray]]
        (evaluation days (K, T, M+1, M+1), the training episodes' days, endless, in order
        after them).

    Raises
    ------
    ValueError
        When ``eval_days`` < 1.
    """
    if int(eval_days) < 1:
        raise ValueError(f"ma_dqn_stoch needs at least one evaluation day, got {eval_days}")
    it = training_days(mean, demand, scenario_seed, exclude=exclude,
                       first=int(run_seed) * SEED_BLOCK)
    held_out = np.stack([next(it) for _ in range(int(eval_days))])
    return held_out, it


def train_stochastic(mean: Instance, seed: int, out_dir: str | Path | None, hyper: MAHyper,
                     placement: np.ndarray, *, profile: str, demand: DemandModel | None = None,
                     scenario_seed: int = 0, eval_days: int = 10, exclude: np.ndarray | None = None,
                     threads: int = 1):
    """Train ``ma_dqn_stoch`` (module docstring) on the case whose mean instance is ``mean``.

    Writes the run's files like :func:`deepdispatch.agents.train.train` (``plan.csv``: its
    greedy plan on the mean day) and records the days in ``hyperparameters.json`` under
    :data:`STOCH_KEY`.

    Parameters
    ----------
    mean : Instance
        The case's mean instance.
    seed : int
        The run's seed (its training days too, :func:`stochastic_days`).
    out_dir : str or Path or None
        Where the run's files are written; None writes none.
    hyper : MAHyper
        The MA-DQN hyperparameters.
    placement : numpy.ndarray
        (N,) vertiport ids the episodes start from.
    profile : str
        The training profile (:func:`deepdispatch.agents.train.train`).
    demand : DemandModel, optional
        The days' demand model (None: the Poisson default).
    scenario_seed : int
        The seed of the days' streams.
    eval_days : int
        The training days held out for keep-best's evaluations.
    exclude : numpy.ndarray, optional
        Its test days (S, T, M+1, M+1).
    threads : int
        Torch's threads.

    Returns
    -------
    TrainResult
        The :class:`~deepdispatch.agents.train.TrainResult`, its ``hyper`` holding the
        days' record under :data:`STOCH_KEY`.
    """
    from deepdispatch.agents.train import train  # local: torch and stable-baselines3, about 4 s

    demand = demand or DemandModel()
    held_out, days = stochastic_days(mean, demand, scenario_seed, seed, eval_days, exclude)
    eval_insts = [scenario_instance(mean, d, k) for k, d in enumerate(held_out)]
    drawn, scores = [0], [-np.inf]

    def sampler() -> np.ndarray:
        """The next training episode's day, counted.

        Returns
        -------
        numpy.ndarray
            A day (T, M+1, M+1).
        """
        drawn[0] += 1
        return next(days)

    def score(q_net) -> float:
        """Keep-best's score of a network: its mean online profit on the evaluation days.

        Parameters
        ----------
        q_net : torch.nn.Module
            The network being trained (SB3's QNetwork or a
            :class:`~deepdispatch.agents.networks.MaskedQNetwork`).

        Returns
        -------
        float
            The mean profit in $ (the best so far is recorded).
        """
        value = online_profit(NumpyQ.from_network(q_net), hyper, mean, placement, eval_insts)
        scores[0] = max(scores[0], value)
        return value

    res = train(mean, "ma_dqn", seed, out_dir, hyper, placement, profile=profile, threads=threads,
                demand_sampler=sampler, score=score)
    record = {"demand": {"distribution": demand.distribution, "dispersion": demand.dispersion,
                         "sigma": demand.sigma}, "label": demand.label(),
              "scenario_seed": int(scenario_seed), "stream": "train",
              "first_day": int(seed) * SEED_BLOCK, "eval_days": int(eval_days),
              "episode_days_drawn": drawn[0],
              "test_days_excluded": 0 if exclude is None else len(exclude),
              "best_eval_profit": round(scores[0], 6)}
    res.hyper[STOCH_KEY] = record
    if out_dir is not None:
        (Path(out_dir) / "hyperparameters.json").write_text(json.dumps(res.hyper, indent=1) + "\n")
    log.info("ma_dqn_stoch %s seed %d: %d training days drawn, kept network from episode %s",
             mean.case, seed, drawn[0], res.best_episode)
    return res
