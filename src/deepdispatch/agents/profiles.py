"""Hyperparameter profiles of the DQN dispatchers (package defaults of ``train.profiles``).

``paper`` is the study's Table 7 (SPEC section 6); the study gives no training length,
replay warm-up, update frequency or annealing length, so those are our choices (the
same in both profiles where possible). ``improved`` is measured against it
(see docs/developer.md and benchmarks/bench_train.py). The pipeline's values live in
``config/config.yaml`` (``train.profiles``) with these as the shape and defaults.

Keys (per method):

===================== ====================================================================
reward                ``paper`` (study Eq. 7, 10) or ``dollar`` (profit / (C * l_max))
learning_rate         Adam step size
gamma                 discount per *decision* (MA: N decisions per step)
exploration_*         linear epsilon schedule: initial, final, fraction of training
buffer_size           replay memory (transitions)
batch_size            minibatch
target_update_interval env decisions between target-network copies
net_arch              hidden layer sizes (ReLU MLP)
learning_starts       decisions before the first gradient step
train_freq            decisions between gradient steps
gradient_steps        gradient steps each time
n_steps               n-step returns (1 = plain DQN); decisions, or the aircraft's own
                      steps with ``transitions: aircraft``
masking               action mask in the observation, masked Q in acting and in the target
mask_features         (with masking) the mask entries are inputs of the network too; false:
                      they only mask its output (SA: 1,024 mask entries beside 28 of state)
double_q              double-DQN target
dueling               dueling Q head (value + advantage streams over the same hidden layers)
obs_extra             extra observation features (free pads per vertiport; MA only)
episodes              training episodes (timesteps = episodes x decisions per episode)
max_timesteps         cap on the timesteps (0 = none): bounds the large cases' time
keep_best             keep the network whose greedy plan had the best profit so far
eval_every_episodes   greedy evaluation period (episodes) for keep_best and the log
transitions           ``decision`` (each decision -> the next one, whoever makes it; the
                      team's rewards) or ``aircraft`` (MA only: each aircraft's decision ->
                      its own next decision, n steps later, with its own real rewards;
                      see :mod:`deepdispatch.agents.dqn`)
team_spirit           tau (``transitions: aircraft``): the reward of an aircraft's step is
                      (1 - tau) x its own + tau x the fleet's over its window / N
team_spirit_start     fraction of training before which tau = 0
difference_rewards    (``transitions: aircraft``) an aircraft's reward of a step is the
                      fleet's reward minus the fleet's had it waited, instead of its own
team_spirit_fraction  fraction of training (after team_spirit_start) over which tau rises
                      linearly from 0 to team_spirit (0 = a step to team_spirit)
demo_search_evals     search-guided demonstrations: plans scored
                      by each local search (:mod:`deepdispatch.localsearch`) from the best
                      greedy plan so far; 0 = none
demo_searches         how many searches, at fractions demo_start + k (1 - demo_start) / K
demo_start            fraction of training of the first search
demo_every            the best plan the searches found (the demonstration) is replayed into
                      the buffer as an episode after every demo_every-th training episode
demo_kick             cells changed at random per kick of an iterated local search that
                      spends what is left of demo_search_evals after each search's first
                      local optimum (0: one descent per search)
demo_rollout          passes of a rollout of the current network
                      (:mod:`deepdispatch.agents.rollout`) that start each search, which then
                      starts from the best of its plan, the best greedy plan and the
                      demonstration (0: no rollout)
===================== ====================================================================
"""

from __future__ import annotations

import copy
from typing import Any

__all__ = ["HYPER_KEYS", "DEFAULT_PROFILES", "DEFAULT_TRAIN", "resolve_hyper"]

_PAPER_COMMON = {
    "reward": "paper",
    "gamma": 0.99,
    "exploration_initial_eps": 1.0,
    "exploration_final_eps": 0.02,
    "exploration_fraction": 0.5,
    "buffer_size": 50000,
    "batch_size": 32,
    "target_update_interval": 500,
    "learning_starts": 1000,
    "train_freq": 4,
    "gradient_steps": 1,
    "n_steps": 1,
    "masking": False,
    "mask_features": True,
    "double_q": False,
    "dueling": False,
    "obs_extra": False,
    "keep_best": False,
    "eval_every_episodes": 100,
    "max_timesteps": 150000,
    "transitions": "decision",
    "team_spirit": 0.0,
    "team_spirit_fraction": 0.0,
    "team_spirit_start": 0.0,
    "difference_rewards": False,
    "demo_search_evals": 0,
    "demo_searches": 0,
    "demo_start": 0.0,
    "demo_every": 1,
    "demo_rollout": 0,
    "demo_kick": 0,
}

DEFAULT_PROFILES: dict[str, dict[str, dict[str, Any]]] = {
    "paper": {
        "ma_dqn": {**_PAPER_COMMON, "learning_rate": 5e-4, "net_arch": [256], "episodes": 2000},
        "sa_dqn": {**_PAPER_COMMON, "learning_rate": 1e-5, "net_arch": [128, 128, 128], "episodes": 5000},
    },
    "improved": {
        "ma_dqn": {**_PAPER_COMMON, "reward": "dollar", "learning_rate": 1e-3, "net_arch": [256],
                   "gamma": 1.0, "batch_size": 128, "n_steps": 1, "masking": True,
                   "double_q": True, "obs_extra": True, "keep_best": True, "episodes": 2000,
                   "eval_every_episodes": 1, "transitions": "aircraft", "team_spirit": 1.0,
                   "team_spirit_start": 0.3, "team_spirit_fraction": 0.3, "max_timesteps": 150000},
        "sa_dqn": {**_PAPER_COMMON, "reward": "dollar", "learning_rate": 1e-3,
                   "net_arch": [128, 128, 128], "gamma": 1.0, "batch_size": 128, "n_steps": 3,
                   "masking": True, "mask_features": False, "double_q": True, "dueling": True,
                   "keep_best": True, "episodes": 15000,
                   "eval_every_episodes": 1, "demo_search_evals": 30000, "demo_searches": 3,
                   "demo_start": 0.5, "demo_every": 5, "demo_rollout": 1,
                   "demo_kick": 2},
    },
}

HYPER_KEYS = tuple(DEFAULT_PROFILES["paper"]["ma_dqn"])

DEFAULT_TRAIN: dict[str, Any] = {
    "methods": ["ma_dqn", "sa_dqn"],
    "sa_dqn_cases": ["M3_N5_HDB", "M3_N5_MDB", "M3_N5_LDB"],
    "sa_max_actions": 5000,
    "threads": 1,
    "rollout": {"methods": ["ma_dqn", "sa_dqn"], "passes": 3, "beam": 1, "local_search_evals": 60000,
                "local_search_kick": 0},
    "profile": "improved",
    "profiles": DEFAULT_PROFILES,
}


def resolve_hyper(train_cfg: dict[str, Any] | None, method: str, profile: str | None = None) -> dict[str, Any]:
    """The hyperparameters of ``method`` under ``profile`` (default: ``train.profile``).

    Keys missing from the configured profile fall back to the package defaults of the
    same profile (or of ``paper`` for a new profile name). Adds ``profile`` and ``method``.
    """
    cfg = train_cfg or DEFAULT_TRAIN
    profile = profile or cfg.get("profile", DEFAULT_TRAIN["profile"])
    profiles = cfg.get("profiles", DEFAULT_PROFILES)
    if profile not in profiles and profile not in DEFAULT_PROFILES:
        raise ValueError(f"unknown training profile {profile!r}; expected one of {sorted(profiles)}")
    base = DEFAULT_PROFILES.get(profile, DEFAULT_PROFILES["paper"]).get(method)
    if base is None:
        raise ValueError(f"unknown method {method!r}; expected ma_dqn or sa_dqn")
    hyper = copy.deepcopy(base)
    hyper.update(copy.deepcopy(profiles.get(profile, {}).get(method, {})))
    unknown = sorted(set(hyper) - set(HYPER_KEYS))
    if unknown:
        raise ValueError(f"profile {profile!r}, method {method!r}: unknown hyperparameters {unknown}")
    hyper["profile"] = profile
    hyper["method"] = method
    return hyper
