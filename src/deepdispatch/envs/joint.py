"""Single-agent (joint-action) Gymnasium environment of the study (SPEC section 6, SA-DQN).

Action: one index in ``[0, (M+1)**N)``; its base-(M+1) digits are the paper action codes
of aircraft 0..N-1 with aircraft 0 the *most* significant digit (study Table 1: for
M = 2, N = 2, index 0 = (0, 0), 1 = (0, 1), 2 = (0, 2), 3 = (1, 0), ...).

Observation (float32, shape (1 + N + N*M + 1 + R [+ A],), normalised):

- ``t / T``
- batteries B_i / B_max, i = 0..N-1
- locations, one-hot per aircraft (N blocks of M)
- E(t) / E_max (clipped at -1)
- D(t) / d_max over the R feasible routes (sorted (j, k)); d_max = largest demand
- optionally (``obs_mask=True``) the joint action mask (A = (M+1)**N entries, 0/1)

After the last step the observation has t / T = 1 and zero price and demand.
``info`` carries the step's dollar components (revenue, operating_cost, charging_cost,
profit) and ``action_mask`` (int8, (A,)) of the new state: an
action is masked when it requests an invalid flight (rule 1) or its end-of-step
occupancy would exceed some vertiport's pads (rule 2 would alter it). Masks never
change the dynamics: every action is applied by :func:`deepdispatch.dynamics.step`
(its StepOutcome is kept in ``env.last_outcome``). :meth:`JointDispatchEnv.start_step`
begins a step from any state and requests (a trained agent acting online,
:class:`deepdispatch.envs.AgentPolicy`).
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np

from deepdispatch.dynamics import step as dynamics_step
from deepdispatch.envs.common import (
    FastArrays,
    dollar_info,
    env_instance,
    outcome_reward,
    reward_scales,
    step_start,
)
from deepdispatch.instance import Instance
from deepdispatch.plans import initial_placement

__all__ = ["decode_joint_action", "encode_joint_action", "joint_action_table", "JointDispatchEnv"]

_MASK_CACHE = 4096  # most masks kept per env (a mask of 1,024 actions is 1 KB)


def decode_joint_action(index: int, M: int, N: int) -> np.ndarray:
    """Joint index -> paper action codes, shape (N,), aircraft 0 most significant.

    Parameters
    ----------
    index : int
        The joint action, in [0, (M+1)**N).
    M : int
        Vertiports.
    N : int
        Aircraft.

    Returns
    -------
    numpy.ndarray
        (N,) int64 paper action codes.

    Raises
    ------
    ValueError
        When ``index`` is outside [0, (M+1)**N).
    """
    base = M + 1
    index = int(index)
    if not 0 <= index < base**N:
        raise ValueError(f"joint action {index} outside [0, {base**N})")
    codes = np.zeros(N, dtype=np.int64)
    for i in range(N - 1, -1, -1):
        index, codes[i] = divmod(index, base)
    return codes


def encode_joint_action(actions, M: int) -> int:
    """Paper action codes (N,) -> joint index (inverse of :func:`decode_joint_action`).

    Parameters
    ----------
    actions : numpy.ndarray
        (N,) paper action codes, each in 0..M.
    M : int
        Vertiports.

    Returns
    -------
    int
        The joint index.

    Raises
    ------
    ValueError
        When a code is outside 0..M.
    """
    index = 0
    for a in np.asarray(actions, dtype=np.int64):
        if not 0 <= a <= M:
            raise ValueError(f"action code {a} outside 0..{M}")
        index = index * (M + 1) + int(a)
    return index


def joint_action_table(M: int, N: int) -> np.ndarray:
    """All joint actions decoded, shape ((M+1)**N, N), int64, row = joint index.

    Parameters
    ----------
    M : int
        Vertiports.
    N : int
        Aircraft.

    Returns
    -------
    numpy.ndarray
        The table.
    """
    base = M + 1
    indices = np.arange(base**N, dtype=np.int64)
    powers = base ** np.arange(N - 1, -1, -1, dtype=np.int64)
    return (indices[:, None] // powers[None, :]) % base


class JointDispatchEnv(gym.Env):
    """Gymnasium env: one joint action per step, T steps per episode.

    Parameters
    ----------
    instance : Instance or str or os.PathLike
        The instance, or the path of its file
        (:func:`~deepdispatch.envs.common.env_instance`).
    placement : numpy.ndarray, optional
        (N,) initial vertiport ids (batteries start full), None for the deterministic fill
        (:func:`~deepdispatch.plans.initial_placement`).
    reward : str, default "paper"
        "paper" or "dollar" (see :mod:`deepdispatch.envs.common`).
    obs_mask : bool, default False
        Append the action mask to the observation.
    max_actions : int, default 100_000
        Refuse instances whose (M+1)**N is larger (the decoded action table needs A x N
        ints).

    Raises
    ------
    ValueError
        When (M+1)**N exceeds ``max_actions``.
    """

    metadata = {"render_modes": []}

    def __init__(self, instance: Instance | str | os.PathLike, placement=None,
                 reward: str = "paper", *, obs_mask: bool = False, max_actions: int = 100_000):
        super().__init__()
        self.inst = inst = env_instance(instance)
        self.arrays = FastArrays.of(inst)  # the instance's arrays, cached
        self.reward_type = reward
        self.scales = reward_scales(inst, reward)
        self.placement = initial_placement(inst, placement)
        M, N = inst.M, inst.N
        self.n_actions = (M + 1) ** N
        if self.n_actions > max_actions:
            raise ValueError(
                f"{inst.case}: the joint action space has (M+1)^N = {M + 1}^{N} = {self.n_actions} "
                f"actions, more than the limit {max_actions}; use the multi-agent env instead"
            )
        self.table = joint_action_table(M, N)
        self._masks: dict[bytes, np.ndarray] = {}  # action_mask's by (locations, valid codes)
        self.obs_mask = obs_mask
        R = self.arrays.routes_j.size
        self._n_state = 1 + N + N * M + 1 + R  # the observation without the mask block
        size = self._n_state + (self.n_actions if obs_mask else 0)
        low = np.zeros(size, dtype=np.float32)
        high = np.ones(size, dtype=np.float32)
        low[1 + N + N * M] = -1.0  # price (a negative price is clipped at -E_max)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self.action_space = gym.spaces.Discrete(self.n_actions)
        self._reset_state()

    # --- state ------------------------------------------------------------------
    def _reset_state(self) -> None:
        self.t = 0
        self.location = self.placement.copy()
        self.battery = np.full(self.inst.N, self.inst.battery_kwh)
        self.actions = np.zeros((self.inst.T, self.inst.N), dtype=np.int64)
        self.last_outcome = None
        self.step_demand: np.ndarray | None = None  # step t's requests when not the instance's

    def start_step(self, t: int, location: np.ndarray, battery_kwh: np.ndarray,
                   demand_t: np.ndarray | None = None):
        """Begin step ``t`` from a given state, as if the episode had reached it.

        The observation's demand features and the next :meth:`step`'s transition use
        ``demand_t``; the actions of other steps are left as they are.

        Parameters
        ----------
        t : int
            The step, 0 <= t < T.
        location : numpy.ndarray
            (N,) vertiport ids.
        battery_kwh : numpy.ndarray
            (N,) battery levels in kWh.
        demand_t : numpy.ndarray, optional
            Step t's requests (M+1, M+1) (None: the instance's).

        Returns
        -------
        tuple
            ``(observation, info)`` as :meth:`reset` returns them.

        Raises
        ------
        ValueError
            When the step or the arrays are not of the instance
            (:func:`~deepdispatch.envs.common.step_start`).
        """
        self.t, self.location, self.battery = step_start(self.inst, t, location, battery_kwh,
                                                         demand_t)
        self.step_demand = None if demand_t is None else np.array(demand_t, dtype=np.int64)
        mask = self.action_mask()
        return self._obs(mask), {"t": self.t, "action_mask": mask}

    def action_mask(self) -> np.ndarray:
        """int8 (A,): 1 where the joint action is applied unaltered by rules 1 and 2.

        The mask is a function of the locations and of which flights each battery allows;
        masks already computed for those are looked up (an episode revisits few states).

        Returns
        -------
        numpy.ndarray
            The mask of the current state (all ones after the last step).
        """
        if self.t >= self.inst.T:
            return np.ones(self.n_actions, dtype=np.int8)
        arrays, loc, table = self.arrays, self.location, self.table
        M, N = arrays.M, arrays.N
        valid_codes = np.ones((N, M + 1), dtype=bool)  # (N, M+1): codes rule 1 leaves as they are
        valid_codes[:, 1:] = self.battery[:, None] >= arrays.need[loc, 1:]
        valid_codes[np.arange(N), loc] = True  # wait
        key = loc.tobytes() + valid_codes.tobytes()
        cached = self._masks.get(key)
        if cached is not None:
            return cached.copy()
        unaltered = valid_codes[np.arange(N)[None, :], table].all(axis=1)  # (A,) by rule 1
        flying = (table != 0) & (table != loc[None, :])
        ends = np.where(flying, table, loc[None, :])  # (A, N) end-of-step vertiports
        for k in range(1, M + 1):
            unaltered &= (ends == k).sum(axis=1) <= arrays.pads[k]
        mask = unaltered.astype(np.int8)
        if len(self._masks) >= _MASK_CACHE:
            self._masks.clear()
        self._masks[key] = mask
        return mask.copy()

    def _obs(self, mask: np.ndarray) -> np.ndarray:
        arrays, inst = self.arrays, self.inst
        N, M = arrays.N, arrays.M
        obs = np.zeros(self.observation_space.shape[0], dtype=np.float32)
        obs[0] = self.t / inst.T
        obs[1:1 + N] = self.battery / arrays.b_max
        obs[1 + N + np.arange(N) * M + (self.location - 1)] = 1.0
        price = 1 + N + N * M  # index of the price entry; the demand block follows
        if self.t < inst.T:
            obs[price] = max(-1.0, inst.price_per_kwh[self.t] / arrays.e_max)
            demand_t = inst.demand[self.t] if self.step_demand is None else self.step_demand
            obs[price + 1:self._n_state] = (demand_t[arrays.routes_j, arrays.routes_k]
                                            / arrays.d_scale)
        if self.obs_mask:
            obs[self._n_state:] = mask
        return obs

    # --- gym API ------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode at step 0 from the placement, batteries full.

        Parameters
        ----------
        seed : int, optional
            Gymnasium's seed (the env itself draws nothing).
        options : dict, optional
            Unused.

        Returns
        -------
        tuple
            (observation, info with ``t`` and ``action_mask``).
        """
        super().reset(seed=seed)
        self._reset_state()
        mask = self.action_mask()
        return self._obs(mask), {"t": 0, "action_mask": mask}

    def step(self, action):
        """Apply one joint action through the dynamics and move to the next step.

        Parameters
        ----------
        action : int
            The joint index.

        Returns
        -------
        tuple
            (observation, reward summed over aircraft, terminated, False, info): info holds
            the step's dollar components, ``t`` and the new state's ``action_mask``.

        Raises
        ------
        RuntimeError
            When the episode is over.
        """
        if self.t >= self.inst.T:
            raise RuntimeError("episode is over; call reset()")
        codes = self.table[int(action)]
        t = self.t
        outcome = dynamics_step(self.inst, t, self.location, self.battery, codes,
                                demand=self.step_demand)
        self.step_demand = None
        self.actions[t] = codes
        reward = float(outcome_reward(outcome, self.scales).sum())
        self.location, self.battery = outcome.next_location, outcome.next_battery_kwh
        self.t = t + 1
        mask = self.action_mask()
        info: dict[str, Any] = dollar_info(outcome)
        info.update(t=t, action_mask=mask)
        self.last_outcome = outcome
        terminated = self.t >= self.inst.T
        return self._obs(mask), reward, terminated, False, info
