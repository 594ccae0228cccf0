"""Train a DQN dispatcher on one instance and write its model, curve and greedy plan.

- ``ma_dqn``: one shared Q-network on :class:`~deepdispatch.envs.SequentialDispatchEnv`
  (one decision per aircraft, in aircraft order within each step).
- ``sa_dqn``: one Q-network over the joint action on
  :class:`~deepdispatch.envs.JointDispatchEnv`; refused when (M+1)^N exceeds
  ``sa_max_actions``.

Files written into ``out_dir`` by :func:`train`:

- ``model.zip``: the stable-baselines3 model (the kept network when ``keep_best``)
- ``q_network.npz``: that network's weights, read by everything that acts with it
  (:func:`deepdispatch.agents.common.load_trained_policy`, without torch)
- ``curve.csv``: one row per training episode: episode, timesteps, episode_reward,
  episode_profit (dollars, from the dynamics), exploration_rate
- ``evaluations.csv``: one row per greedy evaluation (the last one after training):
  episode, timesteps, value (the greedy plan's profit, or the score), cpu_seconds (of the
  run so far), eval_seconds (of the evaluation)
- ``hyperparameters.json``: everything used (profile, reward, timesteps, seed, threads,
  train_seconds, ...), and what the run gave: ``profit`` (of plan.csv), ``final_profit``
  (of the final network's greedy plan; the same as ``profit`` without keep_best)
- ``plan.csv``: the greedy policy's plan from the given placement
  (:func:`deepdispatch.plans.write_plan`; replays exactly)
- ``final_plan.csv`` (:data:`~deepdispatch.agents.common.FINAL_PLAN_FILE`, with
  ``keep_best`` only): the final network's greedy plan from the same placement, the plan
  the run would have given without keep-best (greedy evaluations never change training)

Uncertain demand (``ma_dqn`` only, :mod:`deepdispatch.stochastic`): with a
``demand_sampler``, every training episode is played on a fresh day of requests drawn
from it (the env's ``reset`` option ``demand``; the instance stays the forecast the
observations read), and with a ``score``, the greedy evaluations rank networks by it
(e.g. their mean profit online on fixed days) instead of the greedy plan's profit on the
instance. Without them training is unchanged.

Hyperparameters: :mod:`deepdispatch.agents.profiles` (one typed definition per method);
the environments and greedy plans: :mod:`deepdispatch.agents.common`; what happens during
training besides SB3's own loop (curve, greedy evaluation and keep-best, demonstrations,
progress log): the callbacks of :mod:`deepdispatch.agents.callbacks`.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd
import stable_baselines3
import torch as th
import yaml
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import DummyVecEnv

from deepdispatch.agents.callbacks import (
    CURVE_COLUMNS,
    EVAL_COLUMNS,
    EVALS_FILE,
    CurveCallback,
    DemoSearchCallback,
    EarlyStopCallback,
    GreedyEvalCallback,
    ProgressLogCallback,
    ScoredEvalCallback,
)
from deepdispatch.agents.common import (
    FINAL_PLAN_FILE,
    MODEL_FILE,
    check_method,
    check_sa_size,
    decisions_per_episode,
    greedy_actions,
    make_env,
)
from deepdispatch.agents.dqn import DispatchDQN, MaskedDQNPolicy, MlpDQNPolicy
from deepdispatch.agents.numpy_q import Q_FILE, NumpyQ
from deepdispatch.agents.profiles import DEFAULT_TRAIN, DQNHyper, MAHyper, resolve_hyper
from deepdispatch.dynamics import Trajectory, simulate
from deepdispatch.instance import Instance, load_instance
from deepdispatch.plans import initial_placement, read_placement, write_plan

__all__ = ["TrainResult", "SampledDemand", "train", "train_cli", "total_timesteps"]

log = logging.getLogger(__name__)


@dataclass
class TrainResult:
    """One training run: greedy profit ($), its trajectory, time, what was used
    (``hyper``: the hyperparameters.json record), files written; ``evaluations``: one row
    per greedy evaluation (:data:`~deepdispatch.agents.callbacks.EVAL_COLUMNS`)."""

    method: str
    profit: float
    trajectory: Trajectory
    train_seconds: float
    timesteps: int
    hyper: dict[str, Any]
    out_dir: Path | None
    best_episode: int | None = None
    evaluations: list[tuple[int, int, float, float, float]] = field(default_factory=list)


def total_timesteps(inst: Instance, hyper: DQNHyper) -> int:
    """Env steps of a run: episodes x decisions per episode, capped at max_timesteps (> 0).

    Parameters
    ----------
    inst : Instance
        The instance trained on.
    hyper : DQNHyper
        The run's hyperparameters (``episodes``, ``method``, ``max_timesteps``).

    Returns
    -------
    int
        The env steps to train.
    """
    total = hyper.episodes * decisions_per_episode(inst, hyper.method)
    return min(total, hyper.max_timesteps) if hyper.max_timesteps > 0 else total


class FreshInfoVecEnv(DummyVecEnv):
    """SB3's DummyVecEnv without its per-step deep copies of the infos and observations.

    The dispatch environments build new info dicts (and arrays) at every step, so the
    copy protects nothing; on M5_N20_MDB it took about 6% of the training time. No
    Monitor wrapper either (the training curve is written by the callback)."""

    def step_wait(self):
        """Step every env with its action, resetting the finished ones, as SB3's does.

        Returns
        -------
        tuple
            (observations, rewards, dones, infos) of SB3's ``VecEnv.step_wait``; the
            infos are the environments' own dicts, not copies.
        """
        for i in range(self.num_envs):
            obs, self.buf_rews[i], terminated, truncated, info = self.envs[i].step(self.actions[i])
            self.buf_dones[i] = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated
            if self.buf_dones[i]:
                info["terminal_observation"] = obs
                obs, self.reset_infos[i] = self.envs[i].reset()
            self.buf_infos[i] = info
            self._save_obs(i, obs)
        return (self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones),
                list(self.buf_infos))

    def _obs_from_buf(self):
        """A copy of the observation buffer (SB3 deep-copies its dict of one array)."""
        if list(self.buf_obs) == [None]:
            return self.buf_obs[None].copy()
        return super()._obs_from_buf()


class SampledDemand(gym.Wrapper):
    """Each episode of the wrapped :class:`~deepdispatch.envs.SequentialDispatchEnv` on a
    fresh day: ``reset`` passes ``options={"demand": sampler()}`` ((T, M+1, M+1) requests).

    Parameters
    ----------
    env : gymnasium.Env
        The wrapped :class:`~deepdispatch.envs.SequentialDispatchEnv`.
    sampler : Callable[[], numpy.ndarray]
        Called at every reset for that episode's (T, M+1, M+1) requests.
    """

    def __init__(self, env: gym.Env, sampler: Callable[[], np.ndarray]):
        super().__init__(env)
        self.sampler = sampler

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Reset the wrapped env on a fresh day drawn from the sampler.

        Parameters
        ----------
        seed : int, optional
            Passed on to the wrapped env's ``reset``.
        options : dict, optional
            Passed on, with ``demand`` set to the sampler's draw.

        Returns
        -------
        tuple
            The wrapped env's (observation, info).
        """
        return self.env.reset(seed=seed, options={**(options or {}), "demand": self.sampler()})


def train(
    inst: Instance,
    method: str,
    seed: int,
    out_dir: str | Path | None,
    hyper: DQNHyper | None = None,
    placement: np.ndarray | None = None,
    *,
    profile: str | None = None,
    threads: int = 1,
    timesteps: int | None = None,
    sa_max_actions: int = DEFAULT_TRAIN["sa_max_actions"],
    demand_sampler: Callable[[], np.ndarray] | None = None,
    score: Callable[[Any], float] | None = None,
) -> TrainResult:
    """Train ``method`` on ``inst`` with seed ``seed``; write the run's files to ``out_dir``.

    Same inputs and seed give the same plan.

    Parameters
    ----------
    inst : Instance
        The instance to train on.
    method : str
        ``ma_dqn`` or ``sa_dqn``.
    seed : int
        The run's seed (Python's, numpy's and torch's generators, the environment, the DQN).
    out_dir : str or Path, optional
        Where the run's files go (the module docstring's list); None writes nothing.
    hyper : DQNHyper, optional
        :class:`~deepdispatch.agents.profiles.MAHyper` / ``SAHyper`` of ``method``
        (default: the package's default profile).
    placement : numpy.ndarray, optional
        (N,) initial vertiport ids (default: :func:`deepdispatch.plans.default_placement`).
    profile : str, optional
        The profile's name, recorded in ``hyperparameters.json`` (default: the default
        profile's name when ``hyper`` is None, else ``custom``).
    threads : int, default 1
        Torch threads.
    timesteps : int, optional
        Env steps (default: :func:`total_timesteps`).
    sa_max_actions : int, default ``DEFAULT_TRAIN["sa_max_actions"]``
        ``sa_dqn`` is refused when its joint action count (M+1)^N exceeds this.
    demand_sampler : Callable[[], numpy.ndarray], optional
        ``ma_dqn`` only: called at every episode's start for that episode's (T, M+1, M+1)
        requests (:class:`SampledDemand`).
    score : Callable[[Any], float], optional
        Ranks the networks of the greedy evaluations and keep-best
        (:class:`~deepdispatch.agents.callbacks.ScoredEvalCallback`; not with
        demonstrations).

    Returns
    -------
    TrainResult
        The greedy policy's profit and trajectory on ``inst``, with the run's record.

    Raises
    ------
    ValueError
        When ``method`` is unknown or ``hyper`` is not its class, when ``demand_sampler``
        is given for ``sa_dqn``, when ``score`` is given with demonstrations
        (``demo_search_evals > 0`` search plans on the instance), or when ``sa_dqn``'s
        (M+1)^N exceeds ``sa_max_actions``.
    """
    hyper, profile = _checked_hyper(inst, method, hyper, profile, sa_max_actions,
                                    demand_sampler, score)
    placement = initial_placement(inst, placement)
    per_ep = decisions_per_episode(inst, method)
    total = int(timesteps) if timesteps else total_timesteps(inst, hyper)
    run = _RunSetup(inst=inst, method=method, seed=seed, profile=profile, hyper=hyper,
                    placement=placement, per_ep=per_ep, total=total, threads=threads)
    th.set_num_threads(int(threads))
    set_random_seed(seed)

    model = _build_model(run, demand_sampler)
    cbs = _build_callbacks(run, score)
    log.info("%s %s: training %d steps (%d episodes of %d decisions), profile %s, reward %s, "
             "seed %d, %d thread(s)", method, inst.case, total, total // per_ep, per_ep,
             profile, hyper.reward, seed, threads)
    t0 = time.perf_counter()
    model.learn(total_timesteps=total, callback=CallbackList(cbs.callbacks), log_interval=10**9)
    final = cbs.evaluator.evaluate()
    # the final network's own plan, before keep-best swaps the kept one in: what the run
    # would report without keep-best (the evaluations never change training)
    final_acts = greedy_actions(model.q_net, cbs.evaluator.env) if hyper.keep_best else None
    cbs.evaluator.restore_best()
    train_seconds = time.perf_counter() - t0

    acts = greedy_actions(model.q_net, cbs.evaluator.env)
    traj = simulate(inst, placement, acts)
    log.info("%s %s: greedy profit $%.2f (final network $%.2f, best at episode %s), %.1f s",
             method, inst.case, traj.total_profit, final, cbs.evaluator.best_episode,
             train_seconds)

    final_traj = traj if final_acts is None else simulate(inst, placement, final_acts)
    used = _run_record(run, model, cbs, train_seconds, traj)
    used["final_profit"] = round(final_traj.total_profit, 6)
    if out_dir is not None:
        _write_files(Path(out_dir), inst, model, cbs, used, traj)
        if final_acts is not None:
            write_plan(Path(out_dir) / FINAL_PLAN_FILE, inst, final_traj)
    return TrainResult(method=method, profit=traj.total_profit, trajectory=traj,
                       train_seconds=train_seconds, timesteps=total, hyper=used,
                       out_dir=Path(out_dir) if out_dir is not None else None,
                       best_episode=cbs.evaluator.best_episode,
                       evaluations=list(cbs.evaluator.history))


@dataclass(frozen=True)
class _RunSetup:
    """What one run of :func:`train` was set to, resolved before it starts: the inputs the
    helpers below share (``seed`` and ``threads`` as given; ``per_ep``: decisions per
    episode; ``total``: env steps to train)."""

    inst: Instance
    method: str
    seed: int
    profile: str
    hyper: DQNHyper
    placement: np.ndarray
    per_ep: int
    total: int
    threads: int


@dataclass(frozen=True)
class _RunCallbacks:
    """The callbacks of one run of :func:`train`; ``demos`` and ``stopper`` are None when
    the hyperparameters turn them off."""

    curve: CurveCallback
    evaluator: GreedyEvalCallback
    demos: DemoSearchCallback | None
    stopper: EarlyStopCallback | None
    progress: ProgressLogCallback

    @property
    def callbacks(self) -> list:
        """The callbacks in the order SB3 calls them: curve, evaluator, demonstrations,
        early stop, progress log (the turned-off ones left out)."""
        return [self.curve, self.evaluator, *([self.demos] if self.demos else []),
                *([self.stopper] if self.stopper else []), self.progress]


def _checked_hyper(
    inst: Instance,
    method: str,
    hyper: DQNHyper | None,
    profile: str | None,
    sa_max_actions: int,
    demand_sampler: Callable[[], np.ndarray] | None,
    score: Callable[[Any], float] | None,
) -> tuple[DQNHyper, str]:
    """The hyperparameters and the profile name :func:`train` records, after refusing the
    inputs it cannot train with (the arguments are :func:`train`'s)."""
    if hyper is None:
        hyper = resolve_hyper(None, method)
        profile = profile or DEFAULT_TRAIN["profile"]
    check_method(method, hyper)
    if demand_sampler is not None and method != "ma_dqn":
        raise ValueError(f"{method}: a demand sampler needs ma_dqn's environment")
    if score is not None and hyper.demo_search_evals > 0:
        raise ValueError(f"{method}: a score for the greedy evaluations excludes demonstrations "
                         "(demo_search_evals > 0 search plans on the instance)")
    profile = profile or "custom"
    if method == "sa_dqn":
        check_sa_size(inst, sa_max_actions)
    return hyper, profile


def _build_model(
    run: _RunSetup, demand_sampler: Callable[[], np.ndarray] | None
) -> DispatchDQN:
    """The DQN of ``run`` on its environment (reset with the run's seed), with SB3's
    logger silenced."""
    inst, hyper, seed = run.inst, run.hyper, run.seed
    env = make_env(inst, run.placement, hyper)
    if demand_sampler is not None:
        env = SampledDemand(env, demand_sampler)
    env.reset(seed=seed)
    policy = MaskedDQNPolicy if hyper.masking or hyper.dueling else MlpDQNPolicy
    # fused Adam: one kernel per step instead of ~10 foreach ops (78 vs 184 us a step on the MA
    # network); the same update up to float rounding
    policy_kwargs: dict[str, Any] = {"net_arch": list(hyper.net_arch),
                                     "optimizer_kwargs": {"fused": True}}
    if policy is MaskedDQNPolicy:
        policy_kwargs.update(masked=hyper.masking, dueling=hyper.dueling,
                             mask_features=hyper.mask_features)
    multi = isinstance(hyper, MAHyper)
    per_aircraft = multi and hyper.transitions == "aircraft"
    team = {"team_spirit": hyper.team_spirit, "team_spirit_fraction": hyper.team_spirit_fraction,
            "team_spirit_start": hyper.team_spirit_start} if multi else {}
    model = DispatchDQN(
        policy, FreshInfoVecEnv([lambda: env]),
        learning_rate=hyper.learning_rate, buffer_size=hyper.buffer_size,
        learning_starts=hyper.learning_starts, batch_size=hyper.batch_size,
        gamma=hyper.gamma, train_freq=hyper.train_freq, gradient_steps=hyper.gradient_steps,
        n_steps=1 if per_aircraft else hyper.n_steps,
        target_update_interval=hyper.target_update_interval,
        exploration_fraction=hyper.exploration_fraction,
        exploration_initial_eps=hyper.exploration_initial_eps,
        exploration_final_eps=hyper.exploration_final_eps,
        policy_kwargs=policy_kwargs, double_q=hyper.double_q, aircraft_transitions=per_aircraft,
        aircraft_n_steps=hyper.n_steps, seed=seed, device="cpu", verbose=0, **team,
    )
    # Training is logged by the callbacks; SB3's default logger would leave an empty
    # SB3-<time> directory in the system's temporary folder on every run.
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def _build_callbacks(run: _RunSetup, score: Callable[[Any], float] | None) -> _RunCallbacks:
    """The callbacks of ``run``: curve, greedy evaluation (ranked by ``score`` when given),
    demonstrations and early stop when the hyperparameters ask for them, progress log."""
    inst, placement, hyper, total = run.inst, run.placement, run.hyper, run.total
    curve = CurveCallback()
    evaluator = (GreedyEvalCallback(inst, placement, hyper) if score is None
                 else ScoredEvalCallback(inst, placement, hyper, score))
    demos = (DemoSearchCallback(inst, placement, hyper, total, evaluator)
             if hyper.demo_search_evals > 0 else None)
    stopper = (EarlyStopCallback(evaluator, total, hyper.early_stop_start,
                                 hyper.early_stop_patience)
               if hyper.early_stop_patience > 0 else None)
    progress = ProgressLogCallback(inst, run.method, total, curve, evaluator)
    return _RunCallbacks(curve=curve, evaluator=evaluator, demos=demos, stopper=stopper,
                         progress=progress)


def _run_record(
    run: _RunSetup, model: DispatchDQN, cbs: _RunCallbacks, train_seconds: float,
    traj: Trajectory,
) -> dict[str, Any]:
    """Everything ``run`` used and what it gave, in the key order of hyperparameters.json."""
    inst, hyper, placement, demos = run.inst, run.hyper, run.placement, cbs.demos
    used = {"profile": run.profile, "method": run.method, **asdict(hyper),
            "seed": int(run.seed), "timesteps": run.total,
            "library": f"stable-baselines3 {stable_baselines3.__version__}, torch {th.__version__}",
            "episodes_trained": len(cbs.curve.rows), "decisions_per_episode": run.per_ep,
            "timesteps_trained": int(model.num_timesteps),
            "early_stopped_at": None if cbs.stopper is None else cbs.stopper.stopped_at,
            "threads": int(run.threads), "train_seconds": round(train_seconds, 3),
            "best_episode": cbs.evaluator.best_episode,
            "demo_searches_run": demos.searches if demos else 0,
            "demo_profit": (None if demos is None or demos.demo_actions is None
                            else round(demos.demo_profit, 6)),
            "demo_episodes_added": int(model.demo_added),
            "search_seconds": round(demos.seconds, 3) if demos else 0.0, "case": inst.case,
            "instance": inst.source, "placement": [int(x) for x in placement],
            "profit": round(traj.total_profit, 6)}
    used["net_arch"] = list(hyper.net_arch)
    return used


def _write_files(
    out: Path, inst: Instance, model: DispatchDQN, cbs: _RunCallbacks, used: dict[str, Any],
    traj: Trajectory,
) -> None:
    """Write the run's files (the module docstring's list) into ``out``, created if missing."""
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / MODEL_FILE)
    NumpyQ.from_network(model.q_net).save(out / Q_FILE)
    pd.DataFrame(cbs.curve.rows, columns=CURVE_COLUMNS).to_csv(out / "curve.csv", index=False)
    pd.DataFrame(cbs.evaluator.history, columns=EVAL_COLUMNS).to_csv(out / EVALS_FILE,
                                                                     index=False)
    (out / "hyperparameters.json").write_text(json.dumps(used, indent=1) + "\n")
    write_plan(out / "plan.csv", inst, traj)


def train_cli(args) -> int:
    """``deepdispatch train INSTANCE --method M --seed S --out DIR [--placement PLAN]
    [--timesteps K] [--config YAML] [--profile P]``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line; ``--config`` is a YAML file whose ``train`` mapping (or
        the whole file) overrides :data:`~deepdispatch.agents.profiles.DEFAULT_TRAIN`.

    Returns
    -------
    int
        The exit status, 0.
    """
    inst = load_instance(args.instance)
    train_cfg = dict(DEFAULT_TRAIN)
    if getattr(args, "config", None):
        data = yaml.safe_load(Path(args.config).read_text()) or {}
        train_cfg.update(data.get("train", data))
    profile = getattr(args, "profile", None) or train_cfg["profile"]
    hyper = resolve_hyper(train_cfg, args.method, profile)
    placement = read_placement(args.placement, inst) if args.placement else None
    res = train(inst, args.method, args.seed, args.out, hyper, placement, profile=profile,
                threads=int(train_cfg["threads"]), timesteps=args.timesteps,
                sa_max_actions=int(train_cfg["sa_max_actions"]))
    print(f"{args.method} seed {args.seed}: greedy profit ${res.profit:,.2f} in "
          f"{res.train_seconds:.1f} s -> {args.out}")
    return 0
