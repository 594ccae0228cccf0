"""A trained Q-network's greedy policy in numpy, without torch.

:class:`NumpyQ` computes the Q-values of one observation with the network's weights as
numpy arrays: during training over zero-copy views of the torch parameters
(:meth:`NumpyQ.from_network`, so they follow every optimiser step and
``load_state_dict``), and after it from the run's ``q_network.npz``
(:meth:`NumpyQ.save` / :meth:`NumpyQ.load`), which :func:`deepdispatch.agents.train.train`
writes beside ``model.zip``. Acting with a trained network (the greedy plan, the rollout,
online dispatch on sampled days) then imports neither torch nor stable-baselines3, which
cost a job about 1.5 s before it computes anything.

This module imports numpy only; :meth:`NumpyQ.from_network` imports torch when called.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["MASKED_Q", "Q_FILE", "NumpyQ"]

MASKED_Q = -1e8  # Q-value given to masked actions
Q_FILE = "q_network.npz"  # of a training run: the kept network's weights (NumpyQ.save)
_FORMAT = 1  # version of the npz layout below


class NumpyQ:
    """The Q-values of one observation of an MLP Q-network with ReLU activations.

    One observation at a time (``W @ x``, the same arithmetic for every caller, so greedy
    plans agree wherever they are computed). About 16 us against about 80 us for a torch
    forward of one observation on one thread; greedy actions are where training and
    evaluation spend their forward passes.

    Parameters
    ----------
    W : list[numpy.ndarray]
        The weights (out, in) of the hidden layers in order, then the output layer
        (dueling: the value layer, then the advantage layer).
    b : list[numpy.ndarray]
        The biases of the same layers.
    n : int
        Actions.
    masked : bool
        The last n observation entries are the action mask and masked actions get
        :data:`MASKED_Q`.
    dueling : bool
        Q = V + A - mean(A).
    source : optional
        The torch network the weights are views of (:meth:`from_network`).

    Raises
    ------
    ValueError
        When the weights and biases do not match, are too few layers, or the output layer
        is not of ``n`` rows.
    """

    def __init__(self, W: list[np.ndarray], b: list[np.ndarray], *, n: int, masked: bool,
                 dueling: bool, source=None) -> None:
        if len(W) != len(b) or len(W) < (3 if dueling else 2):
            raise ValueError(f"NumpyQ needs matching weights and biases of at least "
                             f"{3 if dueling else 2} layers, got {len(W)} and {len(b)}")
        self.W, self.b = list(W), list(b)
        self.n, self.masked, self.dueling = int(n), bool(masked), bool(dueling)
        self.source = source  # the torch network the weights are views of (from_network)
        self.n_inputs = int(self.W[0].shape[1])
        self.hidden = len(self.W) - (2 if self.dueling else 1)
        if int(self.W[-1].shape[0]) != self.n:
            raise ValueError(f"NumpyQ: the output layer has {self.W[-1].shape[0]} rows for "
                             f"{self.n} actions")

    @classmethod
    def from_network(cls, q_net) -> NumpyQ:
        """Over views of the parameters of SB3's QNetwork or
        :class:`~deepdispatch.agents.networks.MaskedQNetwork` (masked, dueling, mask_features).
        A dueling head (:class:`~deepdispatch.agents.networks.DuelingHead`) is told by its parts:
        a ``trunk`` and the ``value`` and ``advantage`` layers.

        Parameters
        ----------
        q_net : QNetwork
            The torch network, on the CPU, with ReLU activations.

        Returns
        -------
        NumpyQ
            Its Q-values over views of its parameters (they follow its updates).

        Raises
        ------
        ValueError
            When the network is not of ReLU activations or not on the CPU.
        """
        # torch only here: a NumpyQ loaded from q_network.npz acts with numpy alone
        # (deepdispatch.agents.common.load_trained_policy)
        from torch import nn

        head = q_net.q_net
        if getattr(q_net, "activation_fn", nn.ReLU) is not nn.ReLU:
            raise ValueError("NumpyQ supports ReLU networks only")
        dueling = all(isinstance(getattr(head, part, None), nn.Module)
                      for part in ("trunk", "value", "advantage"))
        trunk = head.trunk if dueling else head
        layers = [m for m in trunk if isinstance(m, nn.Linear)]
        if dueling:
            layers += [head.value, head.advantage]
        if any(p.device.type != "cpu" for p in q_net.parameters()):
            raise ValueError("NumpyQ needs a network on the CPU")
        return cls([m.weight.detach().numpy() for m in layers],
                   [m.bias.detach().numpy() for m in layers],
                   n=int(q_net.action_space.n), masked=bool(getattr(q_net, "masked", False)),
                   dueling=dueling, source=q_net)

    def save(self, path: str | Path) -> None:
        """Write the weights and the layout to ``path`` (npz).

        Parameters
        ----------
        path : str or Path
            The file, written as named (no ``.npz`` appended).
        """
        arrays = ({f"W{i}": w for i, w in enumerate(self.W)}
                  | {f"b{i}": v for i, v in enumerate(self.b)})
        with open(path, "wb") as fh:  # np.savez would append ".npz" to a name without it
            np.savez(fh, format=np.int64(_FORMAT), layers=np.int64(len(self.W)), n=np.int64(self.n),
                     masked=np.bool_(self.masked), dueling=np.bool_(self.dueling), **arrays)

    @classmethod
    def load(cls, path: str | Path) -> NumpyQ:
        """The network :meth:`save` wrote.

        Parameters
        ----------
        path : str or Path
            The file.

        Returns
        -------
        NumpyQ
            The network.

        Raises
        ------
        ValueError
            Naming the file and the key when the file is not one.
        """
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (OSError, ValueError) as exc:
            raise ValueError(f"{path}: not a Q-network file ({exc})") from None
        for key in ("format", "layers", "n", "masked", "dueling"):
            if key not in data:
                raise ValueError(f"{path}: key {key!r} missing (expected the {Q_FILE} "
                                 "written by train)")
        if int(data["format"]) != _FORMAT:
            raise ValueError(f"{path}: format {int(data['format'])}, expected {_FORMAT}")
        n_layers = int(data["layers"])
        missing = [k for i in range(n_layers) for k in (f"W{i}", f"b{i}") if k not in data]
        if missing:
            raise ValueError(f"{path}: layer arrays {missing} missing")
        return cls([data[f"W{i}"] for i in range(n_layers)],
                   [data[f"b{i}"] for i in range(n_layers)],
                   n=int(data["n"]), masked=bool(data["masked"]), dueling=bool(data["dueling"]))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """(n_actions,) float32 Q-values of one observation (n_obs,)."""
        x = obs[:self.n_inputs]  # all of it unless the mask entries are left out
        for i in range(self.hidden):
            x = np.maximum(self.W[i] @ x + self.b[i], 0.0)
        if self.dueling:
            a = self.W[-1] @ x + self.b[-1]
            q = (self.W[-2] @ x + self.b[-2]) + a - a.mean()
        else:
            q = self.W[-1] @ x + self.b[-1]
        if self.masked:
            q = np.where(obs[-self.n:] < 0.5, np.float32(MASKED_Q), q)
        return q

    def act(self, obs: np.ndarray) -> int:
        """Greedy action of one observation.

        Parameters
        ----------
        obs : numpy.ndarray
            (n_obs,) observation.

        Returns
        -------
        int
            The action of the largest Q-value.
        """
        return int(np.argmax(self(obs)))
