"""Environments over the SPEC section 4 dynamics (:mod:`deepdispatch.dynamics`).

- :class:`JointDispatchEnv` (Gymnasium): one decision per step, the joint action index
  in ``[0, (M+1)**N)`` (study Table 1 order); for the single-agent DQN.
- :class:`MultiDispatchEnv` (PettingZoo AEC): the N aircraft decide in turn within a
  step, each seeing the provisional state after the earlier aircraft's choices.
- :class:`SequentialDispatchEnv` (Gymnasium): the single-model view of the AEC env,
  one aircraft's decision per ``step``; for the multi-agent DQN with a shared Q-network.

Every real transition goes through :func:`deepdispatch.dynamics.step`; action masks are
offered to agents but never change the dynamics.

Importing this package registers the two Gymnasium environments (docs/rl.md)::

    import gymnasium as gym
    import deepdispatch.envs

    env = gym.make("deepdispatch/JointDispatch-v0", instance="results/instances/M3_N5_HDB.json")
    env = gym.make("deepdispatch/SequentialDispatch-v0", instance=..., reward="dollar")

The keyword arguments are those of the classes (``placement`` defaults to a deterministic
fill). The PettingZoo environment is the class itself: ``MultiDispatchEnv(instance)``.
:class:`AgentPolicy` turns an agent trained on either Gymnasium view into a dispatcher that
``deepdispatch evaluate`` scores.
"""

import gymnasium as gym

from deepdispatch.envs.agent import AgentPolicy
from deepdispatch.envs.common import REWARD_TYPES, env_instance, reward_scales
from deepdispatch.envs.joint import JointDispatchEnv, decode_joint_action, encode_joint_action
from deepdispatch.envs.multi import MultiDispatchEnv, SequentialDispatchEnv

__all__ = [
    "REWARD_TYPES",
    "reward_scales",
    "env_instance",
    "JointDispatchEnv",
    "decode_joint_action",
    "encode_joint_action",
    "MultiDispatchEnv",
    "SequentialDispatchEnv",
    "AgentPolicy",
    "JOINT_ENV_ID",
    "SEQUENTIAL_ENV_ID",
]

JOINT_ENV_ID = "deepdispatch/JointDispatch-v0"
SEQUENTIAL_ENV_ID = "deepdispatch/SequentialDispatch-v0"

# An episode ends by itself after T steps (T * N decisions): no time limit on top.
for _id, _entry in ((JOINT_ENV_ID, "deepdispatch.envs.joint:JointDispatchEnv"),
                    (SEQUENTIAL_ENV_ID, "deepdispatch.envs.multi:SequentialDispatchEnv")):
    if _id not in gym.registry:
        gym.register(id=_id, entry_point=_entry)
