"""An agent trained on a Gymnasium view of the problem, as a dispatcher like any other.

:class:`AgentPolicy` puts an agent that maps an observation of
:class:`~deepdispatch.envs.joint.JointDispatchEnv` or
:class:`~deepdispatch.envs.multi.SequentialDispatchEnv` to an action (a stable-baselines3
model, whose ``predict`` it calls greedily, or any callable ``obs -> action``) behind the
:class:`~deepdispatch.policy.Policy` interface, so that ``deepdispatch evaluate`` and config
``custom_methods`` score it on a case or on sampled days as they score every method
(``docs/rl.md``).

At step t it begins the environment's step t from the real state and step t's requests
(``start_step``) and asks the agent: once in the joint view; once per aircraft, in aircraft
order, in the sequential view, each aircraft seeing the provisional state the earlier
ones left, exactly as in training. The joint action goes back to the runner
(:func:`deepdispatch.policy.run_online`), which applies it to the day through the dynamics.
The agent sees what its environment shows at step t: step t's requests and, in the
sequential view's extra block, the forecast (the environment's instance) of step t+1;
nothing of a later step's requests. The pipeline's own MA-DQN networks act online through
the same class (:class:`deepdispatch.stochastic.trained.QNetworkPolicy`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from deepdispatch.envs.joint import JointDispatchEnv
from deepdispatch.envs.multi import SequentialDispatchEnv

__all__ = ["AgentPolicy"]


class AgentPolicy:
    """The greedy policy of ``agent`` on ``env`` (module docstring).

    Parameters
    ----------
    agent : object
        An object with ``predict(obs, deterministic=True) -> (action, state)`` (a
        stable-baselines3 model) or a callable ``obs -> action``.
    env : JointDispatchEnv or SequentialDispatchEnv
        The view it was trained on (a ``gymnasium.make`` result or the class itself),
        built on the case's instance (on sampled days, the mean day).

    Raises
    ------
    TypeError
        When either is not one of those.
    """

    def __init__(self, agent, env):
        env = getattr(env, "unwrapped", env)
        if not isinstance(env, (JointDispatchEnv, SequentialDispatchEnv)):
            raise TypeError(f"AgentPolicy needs a JointDispatchEnv or a SequentialDispatchEnv, got "
                            f"{type(env).__name__}")
        predict = getattr(agent, "predict", None)
        if callable(predict):
            self._choose: Callable[[np.ndarray], object] = (
                lambda obs: predict(obs, deterministic=True)[0])
        elif callable(agent):
            self._choose = agent
        else:
            raise TypeError("AgentPolicy needs an agent with predict(obs, deterministic=True) or "
                            f"a callable obs -> action, got {type(agent).__name__}")
        self.env = env
        self.status = "ok"

    def reset(self, placement: np.ndarray) -> None:
        """Begin a day (:class:`~deepdispatch.policy.Policy`); the agent keeps no state.

        Parameters
        ----------
        placement : numpy.ndarray
            (N,) initial vertiport ids (unused: each step starts from the real state).
        """
        self.status = "ok"

    def _action(self, obs: np.ndarray) -> int:
        a = np.asarray(self._choose(obs))
        if a.size != 1 or not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"the agent returned {a!r}; expected one integer action")
        a = int(a.reshape(-1)[0])
        n = int(self.env.action_space.n)
        if not 0 <= a < n:
            raise ValueError(f"the agent returned action {a}, outside 0..{n - 1}")
        return a

    def act(self, t: int, location: np.ndarray, battery_kwh: np.ndarray,
            demand_t: np.ndarray) -> np.ndarray:
        """The agent's joint action of step ``t`` from the real state (module docstring).

        Parameters
        ----------
        t : int
            The step.
        location : numpy.ndarray
            (N,) vertiport ids of the aircraft at the step's start.
        battery_kwh : numpy.ndarray
            (N,) battery levels in kWh.
        demand_t : numpy.ndarray
            (M+1, M+1) requests of step ``t``.

        Returns
        -------
        numpy.ndarray
            (N,) action codes.

        Raises
        ------
        ValueError
            When the agent returns anything but one integer action in the action space.
        """
        env = self.env
        if isinstance(env, JointDispatchEnv):
            obs, _ = env.start_step(t, location, battery_kwh, demand_t)
            return env.table[self._action(obs)].copy()
        core = env.core
        core.start_step(t, location, battery_kwh, demand_t)
        for i in range(core.arrays.N):
            mask = core.mask(i)
            core.decide(self._action(core.observe(i, mask)))  # the last one closes the core's step
        return core.actions[t].copy()
