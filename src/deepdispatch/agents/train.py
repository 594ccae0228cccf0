"""Train a DQN dispatcher on one instance and write its model, curve and greedy plan.

- ``ma_dqn``: one shared Q-network on :class:`~deepdispatch.envs.SequentialDispatchEnv`
  (one decision per aircraft, in aircraft order within each step).
- ``sa_dqn``: one Q-network over the joint action on
  :class:`~deepdispatch.envs.JointDispatchEnv`; refused when (M+1)^N exceeds
  ``sa_max_actions``.

Files written into ``out_dir`` by :func:`train`:

- ``model.zip``: the stable-baselines3 model (the kept network when ``keep_best``)
- ``curve.csv``: one row per training episode: episode, timesteps, episode_reward,
  episode_profit (dollars, from the dynamics), exploration_rate
- ``hyperparameters.json``: everything used (profile, reward, timesteps, seed, threads,
  train_seconds, ...)
- ``plan.csv``: the greedy policy's plan from the given placement
  (:func:`deepdispatch.plans.write_plan`; replays exactly)
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv

from deepdispatch.agents.profiles import DEFAULT_TRAIN, resolve_hyper
from deepdispatch.dynamics import FLIGHT, RECHARGE_KIND, Trajectory, simulate
from deepdispatch.instance import Instance

__all__ = ["TrainResult", "train", "train_cli", "make_env", "greedy_actions", "decisions_per_episode"]

log = logging.getLogger(__name__)

METHODS = ("ma_dqn", "sa_dqn")


@dataclass
class TrainResult:
    """One training run: greedy profit ($), its trajectory, time, files written."""

    method: str
    profit: float
    trajectory: Trajectory
    train_seconds: float
    timesteps: int
    hyper: dict[str, Any]
    out_dir: Path | None
    best_episode: int | None = None


def decisions_per_episode(inst: Instance, method: str) -> int:
    """Env steps per episode: T * N for ma_dqn, T for sa_dqn."""
    return inst.T * inst.N if method == "ma_dqn" else inst.T


def check_sa_size(inst: Instance, sa_max_actions: int) -> None:
    """Raise ValueError when the joint action space exceeds ``sa_max_actions``."""
    n = (inst.M + 1) ** inst.N
    if n > sa_max_actions:
        raise ValueError(
            f"sa_dqn refuses {inst.case}: its joint action space has (M+1)^N = {inst.M + 1}^{inst.N} "
            f"= {n:,} actions, above train.sa_max_actions = {sa_max_actions:,} "
            "(the Q-network's output layer and the action table would not fit); use ma_dqn"
        )


def make_env(inst: Instance, placement: np.ndarray, method: str, hyper: dict[str, Any]):
    """The Gymnasium env of ``method`` configured by ``hyper`` (reward, masking, obs_extra)."""
    from deepdispatch.envs import JointDispatchEnv, SequentialDispatchEnv

    if method == "ma_dqn":
        return SequentialDispatchEnv(inst, placement, hyper["reward"], obs_mask=bool(hyper["masking"]),
                                     obs_extra=bool(hyper["obs_extra"]),
                                     difference=bool(hyper["difference_rewards"]))
    if method == "sa_dqn":
        return JointDispatchEnv(inst, placement, hyper["reward"], obs_mask=bool(hyper["masking"]))
    raise ValueError(f"unknown method {method!r}; expected one of {METHODS}")


def greedy_actions(q_net, env) -> np.ndarray:
    """Roll out the greedy policy of ``q_net`` in ``env`` from its reset; (T, N) codes.

    The policy is deterministic (argmax of the Q-values, masked when the net is masked),
    computed by :class:`~deepdispatch.agents.dqn.NumpyQ` like every greedy action.
    """
    from deepdispatch.agents.dqn import NumpyQ
    from deepdispatch.envs import JointDispatchEnv

    fast = NumpyQ(q_net)
    obs, _ = env.reset()
    done = False
    while not done:
        obs, _, done, _, _ = env.step(fast.act(obs))
    if isinstance(env, JointDispatchEnv):
        return env.actions.copy()
    return env.joint_actions()


def demo_episode(inst: Instance, placement: np.ndarray, actions: np.ndarray, hyper: dict[str, Any],
                 method: str = "ma_dqn", aircraft: bool = True):
    """A plan (T, N codes) as an episode of ``method``'s env, for :meth:`DispatchDQN.set_demo`.

    Returns (episode, terminal obs, profit). ``ma_dqn`` with ``aircraft``: episode =
    {aircraft: [[obs, action, own reward], ...]} (aircraft transitions); otherwise a list
    of the env's decisions [(obs, action, reward, next obs, done), ...] (``sa_dqn``: one
    joint action per step). Each aircraft's code is what the dynamics applied (a flight, a
    recharge or a wait), which the env's mask allows for any plan; a code the mask forbids
    raises ValueError.
    """
    from deepdispatch.envs.joint import encode_joint_action

    traj = simulate(inst, placement, actions)
    kind, nxt = traj.stacked("kind"), traj.stacked("next_location")
    applied = np.where(kind == FLIGHT, nxt, np.where(kind == RECHARGE_KIND, 0, traj.location))
    env = make_env(inst, placement, method, {**hyper, "difference_rewards": False})
    obs, info = env.reset()
    if method == "sa_dqn":
        steps = [encode_joint_action(applied[t], inst.M) for t in range(inst.T)]
    else:
        steps = [int(a) for a in applied.reshape(-1)]
    per_aircraft = aircraft and method == "ma_dqn"
    episode: dict[int, list] | list[tuple] = {} if per_aircraft else []
    profit = 0.0
    for d, a in enumerate(steps):
        if not info["action_mask"][a]:
            raise ValueError(f"{inst.case}: decision {d} of the plan (code {a}) is masked")
        if per_aircraft:
            episode.setdefault(env.agent, []).append([obs, a, 0.0])
        nobs, r, done, _, info = env.step(a)
        if per_aircraft and info["step_closed"]:
            for j, rr in enumerate(info["aircraft_rewards"]):
                episode[j][-1][2] = float(rr)
        elif not per_aircraft:
            episode.append((obs, a, float(r), nobs, bool(done)))
        obs = nobs
        profit += float(info["profit"])
    return episode, obs, profit


class FreshInfoVecEnv(DummyVecEnv):
    """SB3's DummyVecEnv without its per-step deep copies of the infos and observations.

    The dispatch environments build new info dicts (and arrays) at every step, so the
    copy protects nothing; on M5_N20_MDB it took about 6% of the training time. No
    Monitor wrapper either (the training curve is written by the callback)."""

    def step_wait(self):
        for i in range(self.num_envs):
            obs, self.buf_rews[i], terminated, truncated, info = self.envs[i].step(self.actions[i])
            self.buf_dones[i] = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated
            if self.buf_dones[i]:
                info["terminal_observation"] = obs
                obs, self.reset_infos[i] = self.envs[i].reset()
            self.buf_infos[i] = info
            self._save_obs(i, obs)
        return self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones), list(self.buf_infos)

    def _obs_from_buf(self):
        """A copy of the observation buffer (SB3 deep-copies its dict of one array)."""
        if list(self.buf_obs) == [None]:
            return self.buf_obs[None].copy()
        return super()._obs_from_buf()


class _Recorder(BaseCallback):
    """SB3 callback: training curve, progress log, greedy evaluation and keep-best."""

    def __init__(self, inst, placement, method, hyper, total, eval_env):
        super().__init__()
        self.eval_env_placement = placement
        self.inst, self.method, self.hyper, self.total = inst, method, hyper, total
        self.eval_env = eval_env
        self.rows: list[tuple] = []
        self.ep_reward = 0.0
        self.ep_profit = 0.0
        self.best_profit = -np.inf
        self.best_state = None
        self.best_episode = None
        self.eval_every = max(1, int(hyper["eval_every_episodes"]))
        self.next_log = 0.1
        self.t0 = time.perf_counter()
        self.best_actions = None
        # search-guided demonstrations: local searches from the best plan at these fractions
        self.search_evals = int(hyper.get("demo_search_evals", 0))
        k, start = int(hyper.get("demo_searches", 0)), float(hyper.get("demo_start", 0.0))
        self.search_at = [start + j * (1.0 - start) / k for j in range(k)] if self.search_evals > 0 else []
        self.demo_actions, self.demo_profit = None, -np.inf
        self.searches, self.search_seconds = 0, 0.0

    def _on_step(self) -> bool:
        info = self.locals["infos"][0]
        self.ep_reward += float(self.locals["rewards"][0])
        self.ep_profit += info["profit"]
        if self.locals["dones"][0]:
            ep = len(self.rows) + 1
            self.rows.append((ep, self.num_timesteps, self.ep_reward, self.ep_profit,
                              float(self.model.exploration_rate)))
            self.ep_reward = self.ep_profit = 0.0
            if ep % self.eval_every == 0:
                self.evaluate(ep)
            if self.search_at and self.num_timesteps >= self.search_at[0] * self.total:
                self.search_at.pop(0)
                self.search(ep)
        frac = self.num_timesteps / self.total
        if frac >= self.next_log:
            self.next_log += 0.1
            recent = [r[3] for r in self.rows[-50:]]
            log.info("%s %s: %3.0f%% %d/%d steps, %d episodes, eps %.3f, mean profit (last "
                     "50 ep.) $%.2f, best greedy $%.2f, %.0f s", self.method, self.inst.case,
                     100 * frac, self.num_timesteps, self.total, len(self.rows),
                     self.model.exploration_rate, np.mean(recent) if recent else float("nan"),
                     self.best_profit, time.perf_counter() - self.t0)
        return True

    def search(self, ep: int) -> None:
        """Local search (:func:`deepdispatch.localsearch.improve_plan`) from the best of the
        best greedy plan, the current demonstration and (``demo_rollout`` > 0) a rollout of
        the current network; the result becomes the model's demonstration
        (:meth:`DispatchDQN.set_demo`) when it earns more than the old one."""
        from deepdispatch.agents.rollout import rollout_plan
        from deepdispatch.localsearch import improve_plan

        t0 = time.perf_counter()
        if self.best_actions is None:
            self.evaluate(ep)
        base, base_profit = self.best_actions, self.best_profit
        if self.demo_profit > base_profit:
            base, base_profit = self.demo_actions, self.demo_profit
        passes = int(self.hyper.get("demo_rollout", 0))
        if passes > 0:
            ro = rollout_plan(self.model.numpy_q, lambda: make_env(
                self.inst, self.eval_env_placement, self.method, {**self.hyper, "difference_rewards": False}),
                passes=passes)
            if ro.profit > base_profit + 1e-9:
                base, base_profit = ro.actions, ro.profit
        res = improve_plan(self.inst, self.eval_env_placement, base, max_evals=self.search_evals,
                           kick=int(self.hyper.get("demo_kick", 0)), seed=[int(self.model.seed), self.searches])
        self.searches += 1
        if res.profit > self.demo_profit + 1e-9:
            episode, term, profit = demo_episode(self.inst, self.eval_env_placement, res.actions, self.hyper,
                                                 self.method, self.model.aircraft_transitions)
            self.model.set_demo(episode, term, int(self.hyper.get("demo_every", 1)))
            self.demo_actions, self.demo_profit = res.actions, profit
        self.search_seconds += time.perf_counter() - t0
        log.info("%s %s: search %d at episode %d: $%.2f from $%.2f (%d plans scored, %d kicks, "
                 "%.1f s); demonstration $%.2f", self.method, self.inst.case, self.searches, ep,
                 res.profit, res.start_profit, res.evals, res.kicks, time.perf_counter() - t0,
                 self.demo_profit)

    def evaluate(self, ep: int) -> float:
        acts = greedy_actions(self.model.q_net, self.eval_env)
        profit = simulate(self.inst, self.eval_env_placement, acts).total_profit
        if profit > self.best_profit + 1e-9:
            self.best_profit = profit
            self.best_episode = ep
            self.best_actions = acts
            if self.hyper["keep_best"]:
                self.best_state = {k: v.clone() for k, v in self.model.q_net.state_dict().items()}
        return profit


def train(
    inst: Instance,
    method: str,
    seed: int,
    out_dir: str | Path | None,
    hyper: dict[str, Any] | None = None,
    placement: np.ndarray | None = None,
    *,
    threads: int = 1,
    timesteps: int | None = None,
    sa_max_actions: int = DEFAULT_TRAIN["sa_max_actions"],
) -> TrainResult:
    """Train ``method`` on ``inst`` with seed ``seed``; write the run's files to ``out_dir``.

    hyper: hyperparameters (default: the package's default profile for ``method``);
    placement: (N,) initial vertiport ids (default: :func:`deepdispatch.plans.default_placement`);
    timesteps: env steps (default: hyper["episodes"] x decisions per episode, capped at
    hyper["max_timesteps"] when > 0);
    threads: torch threads. Returns the greedy policy's profit and trajectory.
    Same inputs and seed give the same plan.
    """
    import torch as th
    from stable_baselines3.common.utils import set_random_seed

    from deepdispatch.agents.dqn import DispatchDQN, MaskedDQNPolicy
    from deepdispatch.plans import default_placement, write_plan

    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {METHODS}")
    hyper = dict(hyper) if hyper is not None else resolve_hyper(None, method)
    if method == "sa_dqn":
        check_sa_size(inst, sa_max_actions)
    placement = default_placement(inst) if placement is None else np.asarray(placement, dtype=np.int64)
    inst.check_placement(placement)
    per_ep = decisions_per_episode(inst, method)
    if timesteps:
        total = int(timesteps)
    else:
        total = int(hyper["episodes"]) * per_ep
        if int(hyper.get("max_timesteps", 0)) > 0:
            total = min(total, int(hyper["max_timesteps"]))
    th.set_num_threads(int(threads))
    set_random_seed(seed)

    env = make_env(inst, placement, method, hyper)
    env.reset(seed=seed)
    eval_env = make_env(inst, placement, method, hyper)
    masked, dueling = bool(hyper["masking"]), bool(hyper["dueling"])
    policy = MaskedDQNPolicy if masked or dueling else "MlpPolicy"
    # foreach Adam: the same updates bit for bit, fewer Python-level loops per step
    policy_kwargs: dict[str, Any] = {"net_arch": list(hyper["net_arch"]), "optimizer_kwargs": {"foreach": True}}
    if policy is MaskedDQNPolicy:
        policy_kwargs.update(masked=masked, dueling=dueling, mask_features=bool(hyper["mask_features"]))
    transitions = hyper.get("transitions", "decision")
    if transitions not in ("decision", "aircraft"):
        raise ValueError(f"transitions must be 'decision' or 'aircraft', got {transitions!r}")
    per_aircraft = transitions == "aircraft" and method == "ma_dqn"
    model = DispatchDQN(
        policy, FreshInfoVecEnv([lambda: env]),
        learning_rate=hyper["learning_rate"], buffer_size=int(hyper["buffer_size"]),
        learning_starts=int(hyper["learning_starts"]), batch_size=int(hyper["batch_size"]),
        gamma=float(hyper["gamma"]), train_freq=int(hyper["train_freq"]),
        gradient_steps=int(hyper["gradient_steps"]),
        n_steps=1 if per_aircraft else int(hyper["n_steps"]),
        target_update_interval=int(hyper["target_update_interval"]),
        exploration_fraction=float(hyper["exploration_fraction"]),
        exploration_initial_eps=float(hyper["exploration_initial_eps"]),
        exploration_final_eps=float(hyper["exploration_final_eps"]),
        policy_kwargs=policy_kwargs,
        double_q=bool(hyper["double_q"]), aircraft_transitions=per_aircraft,
        team_spirit=float(hyper["team_spirit"]), team_spirit_fraction=float(hyper["team_spirit_fraction"]),
        team_spirit_start=float(hyper["team_spirit_start"]),
        difference_rewards=bool(hyper["difference_rewards"]) and per_aircraft,
        aircraft_n_steps=int(hyper["n_steps"]), seed=seed, device="cpu", verbose=0,
    )
    rec = _Recorder(inst, placement, method, hyper, total, eval_env)
    log.info("%s %s: training %d steps (%d episodes of %d decisions), profile %s, reward %s, "
             "seed %d, %d thread(s)", method, inst.case, total, total // per_ep, per_ep,
             hyper.get("profile"), hyper["reward"], seed, threads)
    t0 = time.perf_counter()
    model.learn(total_timesteps=total, callback=rec, log_interval=10**9)
    final = rec.evaluate(len(rec.rows))
    if hyper["keep_best"] and rec.best_state is not None:
        model.q_net.load_state_dict(rec.best_state)
        model.q_net_target.load_state_dict(rec.best_state)
    train_seconds = time.perf_counter() - t0

    acts = greedy_actions(model.q_net, eval_env)
    traj = simulate(inst, placement, acts)
    log.info("%s %s: greedy profit $%.2f (final network $%.2f, best at episode %s), %.1f s",
             method, inst.case, traj.total_profit, final, rec.best_episode, train_seconds)

    import stable_baselines3

    used = {**hyper, "method": method, "seed": int(seed), "timesteps": total,
            "library": f"stable-baselines3 {stable_baselines3.__version__}, torch {th.__version__}",
            "episodes_trained": len(rec.rows), "decisions_per_episode": per_ep,
            "threads": int(threads), "train_seconds": round(train_seconds, 3),
            "best_episode": rec.best_episode, "demo_searches_run": rec.searches,
            "demo_profit": None if rec.demo_actions is None else round(rec.demo_profit, 6),
            "demo_episodes_added": int(getattr(model, "demo_added", 0)),
            "search_seconds": round(rec.search_seconds, 3), "case": inst.case, "instance": inst.source,
            "placement": [int(x) for x in placement], "profit": round(traj.total_profit, 6)}
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        model.save(out / "model.zip")
        pd.DataFrame(rec.rows, columns=["episode", "timesteps", "episode_reward", "episode_profit",
                                        "exploration_rate"]).to_csv(out / "curve.csv", index=False)
        (out / "hyperparameters.json").write_text(json.dumps(used, indent=1) + "\n")
        write_plan(out / "plan.csv", inst, traj)
    return TrainResult(method=method, profit=traj.total_profit, trajectory=traj,
                       train_seconds=train_seconds, timesteps=total, hyper=used,
                       out_dir=Path(out_dir) if out_dir is not None else None,
                       best_episode=rec.best_episode)


def train_cli(args) -> int:
    """``deepdispatch train INSTANCE --method M --seed S --out DIR [--placement PLAN]
    [--timesteps K] [--config YAML] [--profile P]``."""
    import yaml

    from deepdispatch.instance import load_instance
    from deepdispatch.plans import read_placement

    inst = load_instance(args.instance)
    train_cfg = dict(DEFAULT_TRAIN)
    if getattr(args, "config", None):
        data = yaml.safe_load(Path(args.config).read_text()) or {}
        train_cfg.update(data.get("train", data))
    hyper = resolve_hyper(train_cfg, args.method, getattr(args, "profile", None))
    placement = read_placement(args.placement, inst) if args.placement else None
    res = train(inst, args.method, args.seed, args.out, hyper, placement,
                threads=int(train_cfg.get("threads", 1)), timesteps=args.timesteps,
                sa_max_actions=int(train_cfg.get("sa_max_actions", DEFAULT_TRAIN["sa_max_actions"])))
    print(f"{args.method} seed {args.seed}: greedy profit ${res.profit:,.2f} in {res.train_seconds:.1f} s "
          f"-> {args.out}")
    return 0
