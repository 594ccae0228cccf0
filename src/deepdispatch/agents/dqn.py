"""stable-baselines3 DQN with optional action masking and double Q-learning.

Masking works through the observation: the environments can append the agent's 0/1
action mask as the observation's last ``n_actions`` entries (``obs_mask=True``).
:class:`MaskedQNetwork` sets the Q-value of every masked action to :data:`MASKED_Q`, and
since both ``q_net`` and ``q_net_target`` are masked networks the mask is respected when
acting greedily *and* in the bootstrap target (max over valid next actions).
:class:`DispatchDQN` also draws its epsilon-greedy random actions among the valid ones,
and can use the double-DQN target (online net picks, target net evaluates).

Aircraft transitions (``aircraft_transitions=True``, multi-agent env only): instead of
storing each decision -> the next decision (whoever makes it) with the decision's share
of the team reward, the replay buffer gets, per aircraft i and step t, the transition
from i's observation at its decision in step t to i's observation at its decision in
step t+n, with i's own real rewards of steps t..t+n-1 (``info["aircraft_rewards"]`` of
:class:`~deepdispatch.envs.SequentialDispatchEnv`). The shared Q-network then values an
aircraft's action by its own future profit over T steps (the study's per-agent rewards)
rather than the whole fleet's over T*N decisions. The transitions of an episode are added
when it ends. n-step sums need gamma = 1 (the plain buffer bootstraps with gamma).
"""

from __future__ import annotations

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3 import DQN
from stable_baselines3.dqn.policies import DQNPolicy, QNetwork

__all__ = ["MASKED_Q", "MaskedQNetwork", "MaskedDQNPolicy", "DispatchDQN"]

MASKED_Q = -1e8  # Q-value given to masked actions


class MaskedQNetwork(QNetwork):
    """QNetwork whose output (batch, n_actions) is MASKED_Q where obs[:, -n_actions:] < 0.5."""

    def forward(self, obs: th.Tensor) -> th.Tensor:
        q = super().forward(obs)
        n = q.shape[1]
        return q.masked_fill(obs[:, -n:] < 0.5, MASKED_Q)


class MaskedDQNPolicy(DQNPolicy):
    """DQNPolicy with masked online and target Q-networks (MLP features)."""

    def make_q_net(self) -> QNetwork:
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        return MaskedQNetwork(**net_args).to(self.device)


class DispatchDQN(DQN):
    """DQN with masked exploration (when the policy is masked) and optional double Q.

    double_q: use the double-DQN target r + gamma * Q_target(s', argmax_a Q(s', a)).
    """

    def __init__(self, *args, double_q: bool = False, aircraft_transitions: bool = False,
                 aircraft_n_steps: int = 1, **kwargs):
        self.double_q = double_q
        self.aircraft_transitions = aircraft_transitions
        self.aircraft_n_steps = int(aircraft_n_steps)
        self._episode: dict[int, list] = {}
        super().__init__(*args, **kwargs)
        if aircraft_transitions and (kwargs.get("n_steps", 1) != 1):
            raise ValueError("aircraft_transitions computes its own n-step sums; pass n_steps=1")
        if aircraft_transitions and self.aircraft_n_steps > 1 and self.gamma != 1.0:
            raise ValueError("aircraft n-step returns need gamma = 1")

    def _store_transition(self, replay_buffer, buffer_action, new_obs, reward, dones, infos) -> None:
        if not self.aircraft_transitions:
            return super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        info = infos[0]
        i = int(info["agent"])
        ep = self._episode.setdefault(i, [])
        ep.append([np.array(self._last_obs[0], copy=True), int(np.asarray(buffer_action).ravel()[0]), 0.0])
        if info.get("step_closed"):
            for j, r in enumerate(info["aircraft_rewards"]):
                self._episode[j][-1][2] = float(r)
        if dones[0]:
            self.add_aircraft_episode(replay_buffer, self._episode, info["terminal_observation"])
            self._episode = {}
        self._last_obs = new_obs

    def add_aircraft_episode(self, replay_buffer, episode: dict[int, list], terminal_obs) -> None:
        """Add one episode's per-aircraft n-step transitions: episode[i] = [[obs, action, reward], ...]."""
        n = self.aircraft_n_steps
        term = np.asarray(terminal_obs)[None, :]
        for i in sorted(episode):
            seq = episode[i]
            T = len(seq)
            for t in range(T):
                end = min(t + n, T)
                ret = sum(seq[k][2] for k in range(t, end))
                done = end >= T
                nxt = term if done else seq[end][0][None, :]
                replay_buffer.add(seq[t][0][None, :], nxt, np.array([[seq[t][1]]]), np.array([ret]),
                                  np.array([done]), [{}])

    @property
    def masked(self) -> bool:
        return isinstance(self.policy, MaskedDQNPolicy)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = False):
        if deterministic or not self.masked:
            return super().predict(observation, state, episode_start, deterministic)
        if np.random.rand() < self.exploration_rate:
            n = int(self.action_space.n)
            obs = np.asarray(observation)
            if obs.ndim == 1:
                return np.array(self.action_space.sample(mask=(obs[-n:] > 0.5).astype(np.int8))), state
            acts = [self.action_space.sample(mask=(o[-n:] > 0.5).astype(np.int8)) for o in obs]
            return np.array(acts), state
        return self.policy.predict(observation, state, episode_start, deterministic)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        if not self.double_q:
            return super().train(gradient_steps, batch_size)
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        losses = []
        for _ in range(gradient_steps):
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            discounts = data.discounts if data.discounts is not None else self.gamma
            with th.no_grad():
                best = self.q_net(data.next_observations).argmax(dim=1, keepdim=True)
                next_q = th.gather(self.q_net_target(data.next_observations), 1, best)
                target = data.rewards + (1 - data.dones) * discounts * next_q
            current = th.gather(self.q_net(data.observations), 1, data.actions.long())
            loss = F.smooth_l1_loss(current, target)
            losses.append(loss.item())
            self.policy.optimizer.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            self.policy.optimizer.step()
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/loss", np.mean(losses))
