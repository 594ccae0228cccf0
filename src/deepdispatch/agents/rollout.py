"""Rollout plan improvement with a trained Q-network as the base policy.

The rollout algorithm (Bertsekas, Tsitsiklis & Wu 1997; Bertsekas, *Rollout,
Policy Iteration, and Distributed Reinforcement Learning*, 2020) turns a base policy
into a better one by one-step lookahead with simulation: at each decision, every
allowed action is tried, the base policy (here the greedy policy of the trained
Q-network, :func:`deepdispatch.agents.common.greedy_actions`) completes the episode from
there in the environment (so the dynamics of :mod:`deepdispatch.dynamics` score it), and
the action whose completed episode earns the most is kept.

This module uses the *fortified* variant: the best complete plan found so far (the
incumbent; at first the base policy's own plan) is kept, and the search moves along
the incumbent, replacing it whenever a tried action's completion earns more. The
plan it returns therefore never earns less than the greedy plan, and with several
``passes`` the search restarts along the improved plan until a pass finds nothing better.

The environment is deterministic (demand and prices are given), so each tried action
costs one greedy completion (Q-values by :class:`~deepdispatch.agents.numpy_q.NumpyQ`, as
for every greedy plan). Cost per pass: D decisions x
(allowed actions) completions of at most D decisions (D = T N for ``ma_dqn``, T for
``sa_dqn``).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from deepdispatch.agents.common import load_trained_policy, make_env
from deepdispatch.agents.numpy_q import NumpyQ
from deepdispatch.dynamics import Trajectory, simulate
from deepdispatch.localsearch import improve_plan

__all__ = ["RolloutResult", "rollout_plan", "rollout_run"]

log = logging.getLogger(__name__)


@dataclass
class RolloutResult:
    """The improved plan: env actions per decision, (T, N) paper codes, its profit ($),
    the greedy (base) plan's profit, passes run, completions simulated, seconds, and
    (from :func:`rollout_run`) the placement it starts from, the plan's trajectory and,
    with a local search after the rollout, the rollout's own profit and the search's
    plans scored and moves applied (``seconds`` then covers both)."""

    decisions: list[int]
    actions: np.ndarray
    profit: float
    base_profit: float
    passes: int
    completions: int
    seconds: float
    placement: np.ndarray | None = None
    trajectory: Trajectory | None = None
    rollout_profit: float | None = None
    search_evals: int = 0
    search_moves: int = 0


def _replay(env, decisions) -> tuple[np.ndarray, float, dict, bool]:
    """Reset ``env`` and apply ``decisions``; returns (obs, dollars so far, info, done)."""
    obs, info = env.reset()
    profit, done = 0.0, False
    for a in decisions:
        obs, _, done, _, info = env.step(int(a))
        profit += float(info["profit"])
    return obs, profit, info, done


def _complete(policy, envs, starts: list[list[int]]) -> list[tuple[list[int], float]]:
    """Greedy completions (``policy.act``) of every prefix in ``starts`` (all of the same
    length), one env per prefix; returns (decisions, profit) for each."""
    k = len(starts)
    seqs = [list(s) for s in starts]
    obs, profit, done = [], np.zeros(k), False
    for j in range(k):
        o, p, _, done = _replay(envs[j], seqs[j])
        obs.append(o)
        profit[j] = p
    while not done:
        for j in range(k):
            a = policy.act(obs[j])
            obs[j], _, done, _, info = envs[j].step(a)
            seqs[j].append(a)
            profit[j] += float(info["profit"])
    return list(zip(seqs, profit.tolist(), strict=True))


def rollout_plan(q_net, make_env: Callable[[], object], *, passes: int = 1, beam: int = 1,
                 chunk: int = 64) -> RolloutResult:
    """Fortified rollout with the greedy policy of ``q_net`` as base (module docstring).

    Deterministic.

    Parameters
    ----------
    q_net : QNetwork or NumpyQ
        A Q-network, or anything with ``act(obs) -> action``.
    make_env : Callable[[], object]
        Builds a fresh environment of the trained method (same instance, placement and
        observation options as in training); its ``info["action_mask"]`` gives the actions
        tried at each decision and ``info["profit"]`` the dollars.
    passes : int, default 1
        Searches along the incumbent (>= 1; stops early when a pass improves nothing).
    beam : int, default 1
        Complete plans kept at each decision (1: the rollout algorithm; B > 1: a beam
        search whose members are ranked by their greedy completions' profit).
    chunk : int, default 64
        Most environments kept at once.

    Returns
    -------
    RolloutResult
        The improved plan (without placement and trajectory).

    Raises
    ------
    ValueError
        When ``passes`` or ``beam`` < 1.
    """
    if passes < 1:
        raise ValueError(f"rollout passes must be >= 1, got {passes}")
    if beam < 1:
        raise ValueError(f"rollout beam must be >= 1, got {beam}")
    if not callable(getattr(q_net, "act", None)):
        q_net = NumpyQ.from_network(q_net)
    t0 = time.perf_counter()
    envs = [make_env()]
    (base, base_val), = _complete(q_net, envs, [[]])
    best, best_val = base, base_val
    n_dec = len(base)
    completions = 1
    done_passes = 0
    for _ in range(passes):
        done_passes += 1
        start_val = best_val
        members = [(best, best_val)]
        for d in range(n_dec):
            pool = {tuple(s): v for s, v in members}
            for seq, _ in members:
                prefix = seq[:d]
                _, _, info, _ = _replay(envs[0], prefix)
                allowed = np.flatnonzero(np.asarray(info["action_mask"]) > 0)
                cands = [int(a) for a in allowed if int(a) != seq[d]]
                for lo in range(0, len(cands), chunk):
                    part = cands[lo:lo + chunk]
                    while len(envs) < len(part):
                        envs.append(make_env())
                    for s, v in _complete(q_net, envs[:len(part)], [prefix + [a] for a in part]):
                        pool[tuple(s)] = v
                    completions += len(part)
            ranked = sorted(pool.items(), key=lambda kv: -kv[1])[:beam]
            members = [(list(s), v) for s, v in ranked]
            if members[0][1] > best_val + 1e-6:
                best, best_val = members[0]
        log.info("rollout pass %d: $%.2f (greedy $%.2f), %d completions, %.1f s", done_passes,
                 best_val, base_val, completions, time.perf_counter() - t0)
        if best_val <= start_val + 1e-6:
            break
    env = envs[0]
    _replay(env, best)
    actions = env.joint_actions() if hasattr(env, "joint_actions") else env.actions.copy()
    return RolloutResult(decisions=best, actions=actions, profit=best_val, base_profit=base_val,
                         passes=done_passes, completions=completions,
                         seconds=time.perf_counter() - t0)


def rollout_run(run_dir, inst, placement=None, *, passes: int = 1, beam: int = 1,
                local_search_evals: int = 0, local_search_kick: int = 0) -> RolloutResult:
    """Rollout plan of a trained run: ``run_dir`` holds the ``q_network.npz`` and
    ``hyperparameters.json`` written by :func:`deepdispatch.agents.train.train` (read
    without torch: :func:`deepdispatch.agents.common.load_trained_policy`).

    Parameters
    ----------
    run_dir : str or Path
        The training run's folder.
    inst : Instance
        The instance it was trained on (its case must match the run's).
    placement : numpy.ndarray, optional
        (N,) initial vertiport ids (default: the run's own placement).
    passes : int, default 1
        As :func:`rollout_plan`.
    beam : int, default 1
        As :func:`rollout_plan`.
    local_search_evals : int, default 0
        When > 0, the rollout plan is then improved by
        :func:`deepdispatch.localsearch.improve_plan` with at most this many plans scored
        (open-loop moves the greedy completions undo).
    local_search_kick : int, default 0
        > 0 makes it an iterated local search with kicks of this many cells, seeded by the
        run's seed.

    Returns
    -------
    RolloutResult
        The plan, with its placement and trajectory (and the search's counts).

    Raises
    ------
    ValueError
        When ``local_search_evals`` < 0, or as
        :func:`~deepdispatch.agents.common.load_trained_policy`.
    """
    if local_search_evals < 0:
        raise ValueError(f"local_search_evals must be >= 0, got {local_search_evals}")
    q_net, hyper, used, own = load_trained_policy(run_dir, inst)
    placement = own if placement is None else np.asarray(placement, dtype=np.int64)
    inst.check_placement(placement)
    res = rollout_plan(q_net, lambda: make_env(inst, placement, hyper), passes=passes, beam=beam)
    res.placement = placement
    if local_search_evals > 0:
        ls = improve_plan(inst, placement, res.actions, max_evals=int(local_search_evals),
                          kick=int(local_search_kick), seed=int(used["seed"]))
        log.info("local search: $%.2f (rollout $%.2f), %d plans scored, %d moves, "
                 "%d kicks, %.1f s%s",
                 ls.profit, res.profit, ls.evals, ls.moves, ls.kicks, ls.seconds,
                 " (budget reached)" if ls.exhausted else "")
        res.rollout_profit = res.profit
        res.actions, res.profit = ls.actions, ls.profit
        res.search_evals, res.search_moves = ls.evals, ls.moves
        res.seconds += ls.seconds
    res.trajectory = simulate(inst, placement, res.actions)
    return res
