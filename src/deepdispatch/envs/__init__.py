"""Environments over the SPEC section 4 dynamics (:mod:`deepdispatch.dynamics`).

- :class:`JointDispatchEnv` (Gymnasium): one decision per step, the joint action index
  in ``[0, (M+1)**N)`` (study Table 1 order); for the single-agent DQN.
- :class:`MultiDispatchEnv` (PettingZoo AEC): the N aircraft decide in turn within a
  step, each seeing the provisional state after the earlier aircraft's choices.
- :class:`SequentialDispatchEnv` (Gymnasium): the single-model view of the AEC env,
  one aircraft's decision per ``step``; for the multi-agent DQN with a shared Q-network.

Every real transition goes through :func:`deepdispatch.dynamics.step`; action masks are
offered to agents but never change the dynamics.
"""

from deepdispatch.envs.common import REWARD_TYPES, reward_scales
from deepdispatch.envs.joint import JointDispatchEnv, decode_joint_action, encode_joint_action
from deepdispatch.envs.multi import MultiDispatchEnv, SequentialDispatchEnv

__all__ = [
    "REWARD_TYPES",
    "reward_scales",
    "JointDispatchEnv",
    "decode_joint_action",
    "encode_joint_action",
    "MultiDispatchEnv",
    "SequentialDispatchEnv",
]
