"""stable-baselines3 DQN with optional action masking and double Q-learning.

Masking works through the observation: the environments can append the agent's 0/1
action mask as the observation's last ``n_actions`` entries (``obs_mask=True``).
:class:`~deepdispatch.agents.networks.MaskedQNetwork` sets the Q-value of every masked
action to :data:`~deepdispatch.agents.numpy_q.MASKED_Q`, and since both ``q_net`` and
``q_net_target`` are masked networks the mask is respected when acting greedily *and* in
the bootstrap target (max over valid next actions).
:class:`DispatchDQN` also draws its epsilon-greedy random actions among the valid ones,
and can use the double-DQN target (online net picks, target net evaluates).

Aircraft transitions (``aircraft_transitions=True``, multi-agent env only): instead of
storing each decision -> the next decision (whoever makes it) with the decision's share
of the team reward, the replay buffer gets, per aircraft i and step t, the transition
from i's observation at its decision in step t to i's observation at its decision in
step t+n, with i's own real rewards of steps t..t+n-1 (``info["aircraft_rewards"]`` of
:class:`~deepdispatch.envs.SequentialDispatchEnv`), optionally mixed with the fleet's
reward (``team_spirit``, see :meth:`DispatchDQN.add_aircraft_episode`). The shared Q-network
then values an aircraft's action by its future reward over T steps (its own: the study's
per-agent rewards; or the fleet's, with team spirit) rather than by the fleet's over
T*N decisions. The transitions of an episode are added when it ends. n-step sums need gamma = 1 (the
plain buffer bootstraps with gamma).

This module holds the policies (:class:`MlpDQNPolicy`, :class:`MaskedDQNPolicy`: saved
models record their module path, so they stay here), their mode switch
(:func:`set_training_mode`) and :class:`DispatchDQN`; the networks they build and the
gradient step's forward pass are in :mod:`deepdispatch.agents.networks`.
"""

from __future__ import annotations

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3 import DQN
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.dqn.policies import DQNPolicy, QNetwork
from torch import nn

from deepdispatch.agents.networks import MaskedQNetwork, TorchQ
from deepdispatch.agents.numpy_q import NumpyQ

__all__ = ["MaskedDQNPolicy", "MlpDQNPolicy", "DispatchDQN", "set_training_mode"]


def set_training_mode(policy, mode: bool) -> None:
    """``policy.set_training_mode(mode)`` of an SB3 DQN policy, cheaper where it can be.

    SB3 switches the policy between training and evaluation mode around every rollout,
    every greedy action and every gradient step (``nn.Module.train`` over every submodule:
    about 3% of MA training, more of the study's recipe, which acts through the policy).
    When no module behaves differently in the two modes (no dropout, no batch norm: our
    MLPs) only the flags of the policy and its networks change; every output is the same.

    Parameters
    ----------
    policy : DQNPolicy
        The policy.
    mode : bool
        True for training mode, False for evaluation mode.

    Returns
    -------
    None
        What SB3's ``set_training_mode`` returns (nothing).
    """
    free = getattr(policy, "_mode_free", None)
    if free is None:
        free = policy._mode_free = not any(isinstance(m, _MODE_DEPENDENT) for m in policy.modules())
    if not free:
        return DQNPolicy.set_training_mode(policy, mode)
    policy.training = policy.q_net.training = policy.q_net_target.training = bool(mode)


class MlpDQNPolicy(DQNPolicy):
    """SB3's ``MlpPolicy`` for DQN (the same networks, built from the same random draws),
    with the cheap mode switch of :func:`set_training_mode`."""

    def set_training_mode(self, mode: bool) -> None:
        """Switch between training and evaluation mode (:func:`set_training_mode`).

        Parameters
        ----------
        mode : bool
            True for training mode, False for evaluation mode.
        """
        set_training_mode(self, mode)


class MaskedDQNPolicy(DQNPolicy):
    """DQNPolicy with :class:`MaskedQNetwork` online and target networks (MLP features).

    Parameters
    ----------
    *args
        SB3's ``DQNPolicy`` arguments.
    masked : bool, default True
        Mask from the observation's last n_actions entries (the env's ``obs_mask``).
    dueling : bool, default False
        Dueling head.
    mask_features : bool, default True
        Feed the mask entries to the MLP too.
    **kwargs
        SB3's ``DQNPolicy`` keyword arguments.
    """

    def __init__(self, *args, masked: bool = True, dueling: bool = False,
                 mask_features: bool = True, **kwargs) -> None:
        self.masked, self.dueling, self.mask_features = (bool(masked), bool(dueling),
                                                         bool(mask_features))
        super().__init__(*args, **kwargs)

    def make_q_net(self) -> QNetwork:
        """A :class:`MaskedQNetwork` with this policy's settings (SB3 calls it for the
        online and the target network).

        Returns
        -------
        QNetwork
            The new network, on the policy's device.
        """
        net_args = self._update_features_extractor(self.net_args, features_extractor=None)
        return MaskedQNetwork(**net_args, masked=self.masked, dueling=self.dueling,
                              mask_features=self.mask_features).to(self.device)

    def _get_constructor_parameters(self) -> dict:
        data = super()._get_constructor_parameters()
        data.update(masked=self.masked, dueling=self.dueling, mask_features=self.mask_features)
        return data

    def set_training_mode(self, mode: bool) -> None:
        """Switch between training and evaluation mode (:func:`set_training_mode`).

        Parameters
        ----------
        mode : bool
            True for training mode, False for evaluation mode.
        """
        set_training_mode(self, mode)


@th.no_grad()
def _clip_grad_norm(params: list, max_norm: float) -> None:
    """``torch.nn.utils.clip_grad_norm_(params, max_norm)`` for parameters on one device
    with one dtype: the same operations (foreach norms, the 2-norm of their stack, the
    clamped coefficient, foreach multiply), so the same gradients bit for bit, without its
    grouping of the tensors by device and dtype at every call (about 10% of a gradient
    step of the MA networks)."""
    grads = [p.grad for p in params if p.grad is not None]
    if not grads:
        return
    if len({(g.device, g.dtype) for g in grads}) > 1:
        th.nn.utils.clip_grad_norm_(params, max_norm)
        return
    total = th.linalg.vector_norm(th.stack(th._foreach_norm(grads, 2.0)), 2.0)
    th._foreach_mul_(grads, th.clamp(float(max_norm) / (total + 1e-6), max=1.0))


# modules whose forward depends on training mode
_MODE_DEPENDENT = (nn.modules.dropout._DropoutNd, nn.modules.batchnorm._NormBase,
                   nn.MultiheadAttention)


class DispatchDQN(DQN):
    """DQN with masked exploration (when the policy is masked) and optional double Q.

    Parameters
    ----------
    *args
        SB3's ``DQN`` arguments.
    double_q : bool, default False
        Use the double-DQN target r + gamma * Q_target(s', argmax_a Q(s', a)).
    aircraft_transitions : bool, default False
        Per-aircraft n-step transitions (module docstring); needs ``n_steps=1``.
    aircraft_n_steps : int, default 1
        The n of those transitions; above 1 it needs gamma = 1.
    team_spirit : float, default 0.0
        The fleet's share of each aircraft's reward, in [0, 1]
        (:attr:`current_team_spirit`).
    team_spirit_fraction : float, default 0.0
        The fraction of training its linear ramp lasts, in [0, 1].
    team_spirit_start : float, default 0.0
        The fraction of training the ramp starts at, in [0, 1].
    **kwargs
        SB3's ``DQN`` keyword arguments.

    Raises
    ------
    ValueError
        When a team-spirit value is outside [0, 1], or, with aircraft transitions, when
        ``n_steps`` is not 1 or ``aircraft_n_steps`` > 1 comes with gamma other than 1.
    """

    def __init__(self, *args, double_q: bool = False, aircraft_transitions: bool = False,
                 aircraft_n_steps: int = 1, team_spirit: float = 0.0,
                 team_spirit_fraction: float = 0.0, team_spirit_start: float = 0.0, **kwargs):
        for name, v in (("team_spirit", team_spirit),
                        ("team_spirit_fraction", team_spirit_fraction),
                        ("team_spirit_start", team_spirit_start)):
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {v}")
        self.double_q = double_q
        self.aircraft_transitions = aircraft_transitions
        self.team_spirit = float(team_spirit)
        self.team_spirit_start = float(team_spirit_start)
        self.team_spirit_fraction = float(team_spirit_fraction)
        self.aircraft_n_steps = int(aircraft_n_steps)
        self._episode: dict[int, list] = {}
        # search-guided demonstration (see set_demo): an episode replayed into the buffer
        self.demo_episode: dict[int, list] | list[tuple] | None = None
        self.demo_terminal = None
        self.demo_every = 0
        self.demo_added = 0
        self._episodes_stored = 0
        super().__init__(*args, **kwargs)
        if aircraft_transitions and (kwargs.get("n_steps", 1) != 1):
            raise ValueError("aircraft_transitions computes its own n-step sums; pass n_steps=1")
        if aircraft_transitions and self.aircraft_n_steps > 1 and self.gamma != 1.0:
            raise ValueError("aircraft n-step returns need gamma = 1")

    def _store_transition(self, replay_buffer, buffer_action, new_obs, reward, dones,
                          infos) -> None:
        if not self.aircraft_transitions:
            super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
            if dones[0]:
                self._episode_stored(replay_buffer)
            return
        info = infos[0]
        i = int(info["agent"])
        ep = self._episode.setdefault(i, [])
        ep.append([np.array(self._last_obs[0], copy=True),
                   int(np.asarray(buffer_action).ravel()[0]), 0.0])
        if info.get("step_closed"):
            for j, r in enumerate(info["aircraft_rewards"]):
                self._episode[j][-1][2] = float(r)
        if dones[0]:
            self.add_aircraft_episode(replay_buffer, self._episode, info["terminal_observation"])
            self._episode = {}
            self._episode_stored(replay_buffer)
        self._last_obs = new_obs

    def _episode_stored(self, replay_buffer) -> None:
        """After a training episode's transitions: add the demonstration when it is due."""
        self._episodes_stored += 1
        if self.demo_episode is None or self._episodes_stored % self.demo_every:
            return
        if self.aircraft_transitions:
            self.add_aircraft_episode(replay_buffer, self.demo_episode, self.demo_terminal)
        else:
            for obs, a, r, nobs, done in self.demo_episode:  # in order: n-step sums run along it
                replay_buffer.add(obs[None, :], nobs[None, :], np.array([[a]]), np.array([r]),
                                  np.array([done]), [{}])
        self.demo_added += 1

    def set_demo(self, episode, terminal_obs, every: int) -> None:
        """Replay ``episode`` into the replay buffer after every ``every``-th episode of
        training (:func:`deepdispatch.agents.common.demo_episode`): with aircraft transitions
        per aircraft [[obs, action, own reward], ...] with the team-spirit mix of the
        moment; otherwise the env's decisions [(obs, action, reward, next obs, done), ...],
        added in order so that n-step returns run along the demonstration.

        Off-policy Q-learning learns from any behaviour, so a better plan found by a search
        over the network's own plans (:mod:`deepdispatch.localsearch`) joins its experience
        as if exploration had met it; the network's greedy plan stays the result.

        Parameters
        ----------
        episode : dict[int, list] or list[tuple]
            The demonstration, as above.
        terminal_obs : numpy.ndarray
            The observation after its last decision.
        every : int
            Replay it after every ``every``-th training episode (>= 1).

        Raises
        ------
        ValueError
            When ``every`` < 1.
        """
        if every < 1:
            raise ValueError(f"demo_every must be >= 1, got {every}")
        self.demo_episode, self.demo_terminal, self.demo_every = episode, terminal_obs, int(every)

    @property
    def current_team_spirit(self) -> float:
        """tau now: 0 until team_spirit_start of training, then linear to team_spirit over the
        next team_spirit_fraction of training."""
        done = 1.0 - self._current_progress_remaining - self.team_spirit_start
        if done < 0.0:
            return 0.0
        if self.team_spirit_fraction <= 0.0:
            return self.team_spirit
        return self.team_spirit * min(1.0, done / self.team_spirit_fraction)

    def add_aircraft_episode(self, replay_buffer, episode: dict[int, list], terminal_obs) -> None:
        """Add one episode's per-aircraft n-step transitions:
        episode[i] = [[obs, action, reward], ...].

        Reward of aircraft i's step t: (1 - tau) r_i(t) + tau W_i(t) / N, tau =
        :attr:`current_team_spirit` (OpenAI Five's "team spirit"). W_i(t) is the fleet's
        reward earned from i's decision in step t up to its decision in step t+1,
        sum_{j>=i} r_j(t) + sum_{j<i} r_j(t+1); dividing by N keeps the Q-values at the
        scale of one aircraft's (with tau = 1 and gamma = 1 the argmax is unchanged).

        Parameters
        ----------
        replay_buffer : ReplayBuffer
            The buffer added to.
        episode : dict[int, list]
            episode[i] = [[obs, action, reward], ...] of aircraft i, one entry per step.
        terminal_obs : numpy.ndarray
            The observation after the episode's last decision, the next observation of
            each aircraft's last transitions.
        """
        n = self.aircraft_n_steps
        term = np.asarray(terminal_obs)[None, :]
        agents = sorted(episode)
        own = np.array([[step[2] for step in episode[i]] for i in agents])  # (N, T)
        tau = self.current_team_spirit
        if tau > 0.0:
            N, T = own.shape
            R = own.T  # (T, N)
            later = np.cumsum(R[:, ::-1], axis=1)[:, ::-1]  # later[t, i] = sum_{j>=i} R[t, j]
            earlier = np.concatenate([np.zeros((T, 1)), np.cumsum(R, axis=1)[:, :-1]], axis=1)
            nxt = np.vstack([earlier[1:], np.zeros((1, N))])  # sum_{j<i} R[t+1, j]
            rewards = (1.0 - tau) * own + tau * ((later + nxt) / N).T  # (N, T)
        else:
            rewards = own
        for row, i in enumerate(agents):
            seq = episode[i]
            T = len(seq)
            for t in range(T):
                end = min(t + n, T)
                ret = float(rewards[row, t:end].sum())
                done = end >= T
                nxt_obs = term if done else seq[end][0][None, :]
                replay_buffer.add(seq[t][0][None, :], nxt_obs, np.array([[seq[t][1]]]),
                                  np.array([ret]), np.array([done]), [{}])

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_numpy_q", "_torch_q", "_torch_q_act",
                "_episode", "demo_episode", "demo_terminal"]

    @property
    def masked(self) -> bool:
        """Whether the policy masks its Q-values (a masked :class:`MaskedDQNPolicy`)."""
        return isinstance(self.policy, MaskedDQNPolicy) and self.policy.masked

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = False):
        """Epsilon-greedy actions, the random ones drawn among the valid actions when the
        policy is masked; unmasked or deterministic, SB3's (:meth:`_predict_as_sb3`).

        Parameters
        ----------
        observation : numpy.ndarray
            One observation or a batch of them.
        state : optional
            SB3's recurrent state, passed through.
        episode_start : optional
            SB3's episode starts, passed through.
        deterministic : bool, default False
            Greedy actions only.

        Returns
        -------
        tuple
            (actions, state).
        """
        if deterministic or not self.masked:
            return self._predict_as_sb3(observation, state, episode_start, deterministic)
        if np.random.rand() < self.exploration_rate:
            n = int(self.action_space.n)
            obs = np.asarray(observation)
            if obs.ndim == 1:
                return (np.array(self.action_space.sample(mask=(obs[-n:] > 0.5).astype(np.int8))),
                        state)
            acts = [self.action_space.sample(mask=(o[-n:] > 0.5).astype(np.int8)) for o in obs]
            return np.array(acts), state
        # greedy: the masked Q-network in numpy (SB3's policy.predict adds ~100 us per call)
        obs = np.asarray(observation, dtype=np.float32)
        fast = self.numpy_q
        acts = np.array([fast.act(o) for o in obs.reshape(-1, obs.shape[-1])])
        return (acts if obs.ndim > 1 else acts[0]), state

    def _predict_as_sb3(self, observation, state, episode_start, deterministic: bool):
        """SB3's ``DQN.predict`` (epsilon-greedy with uniform random actions, then the
        policy's argmax), the same random draws and actions, with the greedy action from
        the network's :class:`TorchQ` forward on the observation array: without the
        policy's per-call mode switch, checks and tensor conversion (about 100 us a call,
        a third of a training run of the study's recipe, which acts through it)."""
        if not deterministic and np.random.rand() < self.exploration_rate:
            obs = np.asarray(observation)
            if self.policy.is_vectorized_observation(obs):
                return np.array([self.action_space.sample() for _ in range(obs.shape[0])]), state
            return np.array(self.action_space.sample()), state
        cached = getattr(self, "_torch_q_act", None)
        if cached is None or cached[0] is not self.q_net:
            cached = self._torch_q_act = (self.q_net, TorchQ.of(self.q_net))
        forward = cached[1]
        space = self.observation_space
        if (not isinstance(forward, TorchQ) or not isinstance(observation, np.ndarray)
                or observation.dtype != np.float32 or not isinstance(space, spaces.Box)):
            return self.policy.predict(observation, state, episode_start, deterministic)
        vectorized = self.policy.is_vectorized_observation(observation)
        with th.no_grad():
            acts = forward(th.as_tensor(observation.reshape(-1, *space.shape))).argmax(dim=1)
        acts = acts.numpy().reshape(-1)
        return (acts if vectorized else acts.squeeze(axis=0)), state

    @property
    def numpy_q(self) -> NumpyQ:
        """:class:`NumpyQ` of the online network (built once per network object; its views
        follow the optimiser's in-place updates and ``load_state_dict``)."""
        fast = getattr(self, "_numpy_q", None)
        if fast is None or fast.source is not self.q_net:
            fast = self._numpy_q = NumpyQ.from_network(self.q_net)
        return fast

    def _sampler(self):
        """``replay_buffer.sample``, or for a plain :class:`ReplayBuffer` (no n-step
        returns, no memory optimisation, no VecNormalize) the same draws (the same two
        ``np.random.randint`` calls, so the same minibatches) as zero-copy tensors of the
        gathered rows instead of SB3's copies (about a third of its time)."""
        buf = self.replay_buffer
        if (type(buf) is not ReplayBuffer or buf.optimize_memory_usage
                or self._vec_normalize_env is not None):
            return lambda n: buf.sample(n, env=self._vec_normalize_env)

        def sample(n: int) -> ReplayBufferSamples:
            upper = buf.buffer_size if buf.full else buf.pos
            rows = np.random.randint(0, upper, size=n)
            envs = np.random.randint(0, high=buf.n_envs, size=(len(rows),))
            done = buf.dones[rows, envs] * (1 - buf.timeouts[rows, envs])
            return ReplayBufferSamples(
                th.from_numpy(buf.observations[rows, envs, :]),
                th.from_numpy(buf.actions[rows, envs, :]),
                th.from_numpy(buf.next_observations[rows, envs, :]),
                th.from_numpy(done.reshape(-1, 1)),
                th.from_numpy(buf.rewards[rows, envs].reshape(-1, 1)))

        return sample

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """SB3's DQN update (Huber loss on the TD error, gradient-norm clipping, the
        policy's optimiser), with the double-DQN target when ``double_q``.

        The same arithmetic as ``DQN.train`` (the same minibatches, operations and order,
        so the same network bit for bit; tested), cheaper per step: the networks' forward
        passes are :class:`TorchQ` functions over their modules' parameters, gradients are
        reset by dropping them (``zero_grad(set_to_none=True)`` without its per-call
        bookkeeping) and clipped by :func:`_clip_grad_norm`.

        Parameters
        ----------
        gradient_steps : int
            Gradient steps to take.
        batch_size : int, default 100
            Minibatch size of each step.
        """
        if self.replay_buffer.size() == 0:
            # nothing stored yet: with `transitions: aircraft` an episode's transitions enter
            # the buffer when it ends, and a full day's episode (3,600 decisions at N = 100,
            # T = 36) can outlast learning_starts; no update until then
            return
        set_training_mode(self.policy, True)
        self._update_learning_rate(self.policy.optimizer)
        fast = getattr(self, "_torch_q", None)
        if fast is None or fast[0] is not self.q_net or fast[1] is not self.q_net_target:
            fast = self._torch_q = (self.q_net, self.q_net_target, TorchQ.of(self.q_net),
                                    TorchQ.of(self.q_net_target))
        online, target_net = fast[2], fast[3]
        params = list(self.q_net.parameters())
        optimizer = self.policy.optimizer
        losses = []
        sample = self._sampler()
        for _ in range(gradient_steps):
            data = sample(batch_size)
            discounts = data.discounts if data.discounts is not None else self.gamma
            # the next observations only give the target: forwards without autograd, so the
            # backward pass covers the batch's own rows only (a joint forward of both
            # halves made SA-DQN's backward through its 1,024-wide head twice as long)
            with th.no_grad():
                if self.double_q:  # online network picks, target network evaluates
                    best = online(data.next_observations).argmax(dim=1, keepdim=True)
                    next_q = th.gather(target_net(data.next_observations), 1, best)
                else:  # SB3's target: the target network's max
                    next_q, _ = target_net(data.next_observations).max(dim=1)
                    next_q = next_q.reshape(-1, 1)
                target = data.rewards + (1 - data.dones) * discounts * next_q
            current = th.gather(online(data.observations), 1, data.actions.long())
            loss = F.smooth_l1_loss(current, target)
            losses.append(loss.item())
            for p in params:
                p.grad = None
            loss.backward()
            _clip_grad_norm(params, self.max_grad_norm)
            optimizer.step()
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/loss", np.mean(losses))
