"""Multi-agent environments: aircraft decide in turn within a step (SPEC section 4).

Within step t the N aircraft choose one after another, each observing the provisional
state after the earlier aircraft's choices; after the last one the joint action is applied
by :func:`deepdispatch.dynamics.step`. That turn-by-turn process, its observation (table)
and its action mask are :class:`~deepdispatch.envs.sequential.SequentialCore`
(:mod:`deepdispatch.envs.sequential`).

Two views of the same process:

- :class:`MultiDispatchEnv`, a PettingZoo AEC env (agents ``aircraft_0..``). Rewards are
  given when a step closes: each aircraft gets its own real reward of that step.
- :class:`SequentialDispatchEnv`, a Gymnasium env whose every ``step`` is one aircraft's
  decision, so one shared Q-network can be trained with stable-baselines3. The reward of
  a decision is its provisional reward; the last decision of a step also gets the
  correction (real step reward - sum of provisional rewards), so an episode's return is
  exactly the real return. ``info`` carries the same split in dollars, so the
  ``profit`` entries of an episode sum to its profit.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np
from pettingzoo import AECEnv

from deepdispatch.envs.common import dollar_info, env_instance
from deepdispatch.envs.sequential import SequentialCore
from deepdispatch.instance import Instance

__all__ = ["MultiDispatchEnv", "SequentialDispatchEnv"]


class SequentialDispatchEnv(gym.Env):
    """Single-model Gymnasium view: each ``step`` is one aircraft's decision.

    An episode has T * N decisions. ``info``: ``agent`` (who acted), ``t``, dollar
    components of the decision (see module docstring), ``step_closed`` (when it is,
    ``aircraft_rewards``: (N,) every aircraft's real reward of the closed step) and
    ``action_mask`` (int8 (M+1,)) of the next aircraft to decide. The StepOutcome of the last closed
    step is ``env.core.last_outcome``.

    Parameters
    ----------
    instance : Instance or str or os.PathLike
        As :class:`~deepdispatch.envs.joint.JointDispatchEnv`.
    placement : numpy.ndarray, optional
        As :class:`~deepdispatch.envs.joint.JointDispatchEnv`.
    reward : str, default "paper"
        As :class:`~deepdispatch.envs.joint.JointDispatchEnv`.
    obs_mask : bool, default False
        The optional mask block of the observation (:mod:`deepdispatch.envs.sequential`).
    obs_extra : bool, default False
        The optional extra block of the observation (:mod:`deepdispatch.envs.sequential`).
    """

    metadata = {"render_modes": []}

    def __init__(self, instance: Instance | str | os.PathLike, placement=None,
                 reward: str = "paper", *, obs_mask: bool = False, obs_extra: bool = False):
        super().__init__()
        self.inst = inst = env_instance(instance)
        self.core = SequentialCore(inst, placement, reward, obs_mask=obs_mask, obs_extra=obs_extra)
        self.reward_type = reward
        self.observation_space = self.core.observation_space
        self.action_space = gym.spaces.Discrete(inst.M + 1)

    @property
    def agent(self) -> int:
        """The aircraft that decides next."""
        return self.core.i

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode.

        Parameters
        ----------
        seed : int, optional
            Gymnasium's seed (the env itself draws nothing).
        options : dict, optional
            ``{"demand": (T, M+1, M+1) array}`` plays the episode on those requests instead
            of the instance's
            (:meth:`~deepdispatch.envs.sequential.SequentialCore.set_demand`); without it,
            on the instance's.

        Returns
        -------
        tuple
            (observation of aircraft 0, info with ``t``, ``agent`` and ``action_mask``).
        """
        super().reset(seed=seed)
        demand = (options or {}).get("demand")
        if demand is not None or self.core.demand is not self.inst.demand:
            self.core.set_demand(demand)
        self.core.reset()
        mask = self.core.mask(0)
        return self.core.observe(0, mask), {"t": 0, "agent": 0, "action_mask": mask}

    def start_step(self, t: int, location: np.ndarray, battery_kwh: np.ndarray,
                   demand_t: np.ndarray | None = None):
        """Begin step ``t`` from a given state, as if the episode had reached it
        (:meth:`~deepdispatch.envs.sequential.SequentialCore.start_step`).

        Parameters
        ----------
        t : int
            The step, 0 <= t < T.
        location : numpy.ndarray
            (N,) vertiport ids.
        battery_kwh : numpy.ndarray
            (N,) battery levels in kWh.
        demand_t : numpy.ndarray, optional
            Step t's requests (None: the episode's).

        Returns
        -------
        tuple
            ``(observation, info)`` of aircraft 0, who decides next, as :meth:`reset`
            returns them.
        """
        self.core.start_step(t, location, battery_kwh, demand_t)
        mask = self.core.mask(0)
        return self.core.observe(0, mask), {"t": self.core.t, "agent": 0, "action_mask": mask}

    def step(self, action):
        """One aircraft's decision (:meth:`~deepdispatch.envs.sequential.SequentialCore.decide`).

        Parameters
        ----------
        action : int
            The paper action code of the aircraft that decides, 0..M.

        Returns
        -------
        tuple
            (observation of the next aircraft, reward, terminated, False, info); the class
            docstring lists the info.
        """
        core = self.core
        t = core.t
        i, reward, dollars, closed = core.decide(action)
        terminated = core.done
        next_agent = core.i
        mask = core.mask(next_agent)
        info: dict[str, Any] = dollars
        info["agent"] = i
        info["t"] = t
        info["step_closed"] = closed
        if closed:
            info["aircraft_rewards"] = core.last_rewards.copy()
        info["action_mask"] = mask
        return core.observe(next_agent, mask), reward, terminated, False, info

    def joint_actions(self) -> np.ndarray:
        """(T, N) paper action codes chosen so far in this episode.

        Returns
        -------
        numpy.ndarray
            A copy.
        """
        return self.core.actions.copy()


class MultiDispatchEnv(AECEnv):
    """PettingZoo AEC env: agents ``aircraft_0..aircraft_{N-1}`` act in aircraft order.

    Rewards: when a step closes, every aircraft gets its real reward of that step
    (zero at other decisions). ``infos[agent]``: ``action_mask`` (int8 (M+1,)) and, at
    a step's close, the step's dollar components. All agents terminate after step T-1.

    Parameters
    ----------
    instance : Instance or str or os.PathLike
        As :class:`SequentialDispatchEnv`.
    placement : numpy.ndarray, optional
        As :class:`SequentialDispatchEnv`.
    reward : str, default "paper"
        As :class:`SequentialDispatchEnv`.
    obs_mask : bool, default False
        As :class:`SequentialDispatchEnv`.
    obs_extra : bool, default False
        As :class:`SequentialDispatchEnv`.
    """

    metadata = {"render_modes": [], "name": "deepdispatch_multi_v0", "is_parallelizable": False}

    def __init__(self, instance: Instance | str | os.PathLike, placement=None,
                 reward: str = "paper", *, obs_mask: bool = False, obs_extra: bool = False):
        super().__init__()
        self.inst = inst = env_instance(instance)
        self.core = SequentialCore(inst, placement, reward, obs_mask=obs_mask, obs_extra=obs_extra)
        self.possible_agents = [f"aircraft_{i}" for i in range(inst.N)]
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._act_space = gym.spaces.Discrete(inst.M + 1)
        self.observation_spaces = {a: self.core.observation_space for a in self.possible_agents}
        self.action_spaces = {a: self._act_space for a in self.possible_agents}
        self.agents = []

    def observation_space(self, agent):
        """The observation space of ``agent`` (the same for all).

        Parameters
        ----------
        agent : str
            The agent's name.

        Returns
        -------
        gymnasium.spaces.Box
            The space.
        """
        return self.core.observation_space

    def action_space(self, agent):
        """The action space of ``agent`` (the same for all: M+1 paper action codes).

        Parameters
        ----------
        agent : str
            The agent's name.

        Returns
        -------
        gymnasium.spaces.Discrete
            The space.
        """
        return self._act_space

    def observe(self, agent):
        """The observation of ``agent`` in the current provisional state.

        Parameters
        ----------
        agent : str
            The agent's name.

        Returns
        -------
        numpy.ndarray
            (n_obs,) float32.
        """
        return self.core.observe(self._index[agent])

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode: every agent back, ``aircraft_0`` to act.

        Parameters
        ----------
        seed : int, optional
            Seeds the action space's sampling.
        options : dict, optional
            Unused.
        """
        if seed is not None:
            self._act_space.seed(seed)
        self.core.reset()
        self.agents = self.possible_agents[:]
        self.rewards = {a: 0.0 for a in self.agents}
        self._cumulative_rewards = {a: 0.0 for a in self.agents}
        self.terminations = {a: False for a in self.agents}
        self.truncations = {a: False for a in self.agents}
        self.infos = {a: {} for a in self.agents}
        self.agent_selection = self.agents[0]
        self.infos[self.agent_selection] = {"action_mask": self.core.mask(0)}

    def step(self, action):
        """The selected agent's decision; at a step's close every agent's reward.

        Parameters
        ----------
        action : int
            The paper action code, 0..M (ignored for a terminated agent).
        """
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        self._cumulative_rewards[agent] = 0.0
        core = self.core
        _, _, dollars, closed = core.decide(action)
        self.rewards = {a: 0.0 for a in self.agents}
        self.infos = {a: {} for a in self.agents}
        if closed:
            step_dollars = dollar_info(core.last_outcome)
            for j, a in enumerate(self.agents):
                self.rewards[a] = float(core.last_rewards[j])
                self.infos[a] = dict(step_dollars)
        if core.done:
            self.terminations = {a: True for a in self.agents}
        self.agent_selection = self.possible_agents[core.i]
        self.infos[self.agent_selection]["action_mask"] = core.mask(core.i)
        self._accumulate_rewards()
