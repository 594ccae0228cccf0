"""The Q-networks of the DQN agents: the masked (optionally dueling) Q-network, and the
batched forward pass the gradient step uses.

:class:`MaskedQNetwork` is SB3's ``QNetwork`` with its output set to :data:`MASKED_Q` on
the actions masked by the observation's last ``n_actions`` entries, optionally with a
:class:`DuelingHead` and with the mask kept out of the MLP's input. :class:`TorchQ` is the
same forward pass as a function of the modules' parameters (the same values and gradients
bit for bit, cheaper per call). The policies and the DQN that build and use them are in
:mod:`deepdispatch.agents.dqn`.
"""

from __future__ import annotations

import torch as th
import torch.nn.functional as F
from stable_baselines3.common.torch_layers import FlattenExtractor, create_mlp
from stable_baselines3.dqn.policies import QNetwork
from torch import nn

from deepdispatch.agents.numpy_q import MASKED_Q

__all__ = ["DuelingHead", "MaskedQNetwork", "TorchQ"]


class DuelingHead(nn.Module):
    """Dueling Q head (Wang et al. 2016): Q = V + A - mean_a A over a shared ReLU MLP trunk.

    Parameters
    ----------
    features_dim : int
        Input size.
    n_actions : int
        Output size, one Q-value per action.
    net_arch : list[int]
        Hidden layer sizes of the trunk.
    activation_fn : type[torch.nn.Module]
        The trunk's activation.
    """

    def __init__(self, features_dim: int, n_actions: int, net_arch: list[int],
                 activation_fn) -> None:
        super().__init__()
        self.trunk = nn.Sequential(*create_mlp(features_dim, -1, net_arch, activation_fn))
        last = net_arch[-1] if net_arch else features_dim
        self.value = nn.Linear(last, 1)
        self.advantage = nn.Linear(last, n_actions)

    def forward(self, x: th.Tensor) -> th.Tensor:
        """Q-values of a batch of features.

        Parameters
        ----------
        x : torch.Tensor
            (batch, features_dim) features.

        Returns
        -------
        torch.Tensor
            (batch, n_actions) Q-values.
        """
        h = self.trunk(x)
        a = self.advantage(h)
        return self.value(h) + a - a.mean(dim=1, keepdim=True)


class MaskedQNetwork(QNetwork):
    """QNetwork whose output (batch, n_actions) is MASKED_Q where obs[:, -n_actions:] < 0.5.

    masked=False gives the plain QNetwork; dueling=True replaces the MLP by a
    :class:`DuelingHead` with the same hidden layers; mask_features=False keeps the mask
    entries out of the MLP's input (they still mask the output): the mask is a function
    of the state, and for the joint action (1,024 entries against 28 of state) it would
    otherwise make most of the input.

    Parameters
    ----------
    *args
        SB3's ``QNetwork`` arguments.
    masked : bool, default True
        Mask the output by the observation's last n_actions entries.
    dueling : bool, default False
        A :class:`DuelingHead` instead of the MLP.
    mask_features : bool, default True
        Feed the mask entries to the MLP too.
    **kwargs
        SB3's ``QNetwork`` keyword arguments.
    """

    def __init__(self, *args, masked: bool = True, dueling: bool = False,
                 mask_features: bool = True, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.masked, self.dueling = bool(masked), bool(dueling)
        self.mask_features = bool(mask_features) or not self.masked
        n = int(self.action_space.n)
        self.n_inputs = self.features_dim - (0 if self.mask_features else n)
        if self.dueling:
            self.q_net = DuelingHead(self.n_inputs, n, list(self.net_arch), self.activation_fn)
        elif not self.mask_features:
            self.q_net = nn.Sequential(*create_mlp(self.n_inputs, n, list(self.net_arch),
                                                   self.activation_fn))

    def forward(self, obs: th.Tensor) -> th.Tensor:
        """Q-values of a batch of observations, masked ones set to :data:`MASKED_Q`.

        Parameters
        ----------
        obs : torch.Tensor
            (batch, n_obs) observations, the mask as their last n_actions entries.

        Returns
        -------
        torch.Tensor
            (batch, n_actions) Q-values.
        """
        features = self.extract_features(obs, self.features_extractor)
        q = self.q_net(features if self.mask_features else features[:, :self.n_inputs])
        if not self.masked:
            return q
        n = q.shape[1]
        return q.masked_fill(obs[:, -n:] < 0.5, MASKED_Q)

    def _get_constructor_parameters(self) -> dict:
        data = super()._get_constructor_parameters()
        data.update(masked=self.masked, dueling=self.dueling, mask_features=self.mask_features)
        return data


class TorchQ:
    """The batched forward pass of a Q-network (SB3's QNetwork or :class:`MaskedQNetwork`
    over MLP features) as a function of its modules' current parameters: the same
    ``F.linear`` / ``F.relu`` / mask operations in the same order as the modules (so the
    same values and gradients bit for bit), without ``nn.Module.__call__`` around each of
    them (about a third of a gradient step of the MA network). :meth:`of` falls back to
    the network itself for anything else (another features extractor or activation).

    Parameters
    ----------
    q_net : QNetwork
        The network whose modules' parameters the forward pass reads.
    """

    def __init__(self, q_net) -> None:
        head = q_net.q_net
        self.dueling = isinstance(head, DuelingHead)
        trunk = head.trunk if self.dueling else head
        self.layers = list(trunk)
        self.value, self.advantage = (head.value, head.advantage) if self.dueling else (None, None)
        self.n = int(q_net.action_space.n)
        self.masked = bool(getattr(q_net, "masked", False))
        self.n_inputs = (getattr(q_net, "n_inputs", None)
                         if not getattr(q_net, "mask_features", True) else None)
        self.source = q_net

    @staticmethod
    def supports(q_net) -> bool:
        """Whether :class:`TorchQ` reproduces ``q_net``: an SB3 QNetwork with flattened
        features and a trunk of Linear and ReLU modules only.

        Parameters
        ----------
        q_net : QNetwork
            The network.

        Returns
        -------
        bool
            True when it is supported.
        """
        head = getattr(q_net, "q_net", None)
        trunk = head.trunk if isinstance(head, DuelingHead) else head
        return (isinstance(q_net, QNetwork) and isinstance(trunk, nn.Sequential)
                and type(q_net.features_extractor) is FlattenExtractor
                and all(type(m) in (nn.Linear, nn.ReLU) for m in trunk))

    @classmethod
    def of(cls, q_net):
        """The :class:`TorchQ` of ``q_net``, or ``q_net`` itself when it is not supported.

        Parameters
        ----------
        q_net : QNetwork
            The network.

        Returns
        -------
        TorchQ or QNetwork
            A callable from (batch, n_obs) observations to (batch, n_actions) Q-values.
        """
        return cls(q_net) if cls.supports(q_net) else q_net

    def __call__(self, obs: th.Tensor) -> th.Tensor:
        # SB3: preprocess_obs (float() of a Box observation) and flatten, both no-ops on a
        # float32 (batch, n_obs) tensor
        x = obs.float().flatten(1) if obs.dtype != th.float32 or obs.dim() != 2 else obs
        if self.n_inputs is not None:
            x = x[:, :self.n_inputs]
        for m in self.layers:
            x = F.linear(x, m.weight, m.bias) if type(m) is nn.Linear else F.relu(x)
        if self.dueling:
            a = F.linear(x, self.advantage.weight, self.advantage.bias)
            q = F.linear(x, self.value.weight, self.value.bias) + a - a.mean(dim=1, keepdim=True)
        else:
            q = x
        if self.masked:
            q = q.masked_fill(obs[:, -self.n:] < 0.5, MASKED_Q)
        return q
