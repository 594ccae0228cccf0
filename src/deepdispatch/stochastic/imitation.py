"""A dispatcher that learns from the optimiser: imitation of hindsight with DAgger (``ma_dagger``).

**The expert**

The expert labels a state at step t with its step-t actions from that state; the setting
``expert`` picks which one:

- ``hindsight`` (the default): on a training day whose requests are all known, the exact
  flow model re-solved from the state (:class:`~deepdispatch.optimize.resolve.FlowResolver`,
  the engine of ``mpc``) gives the best continuation of the day. This expert is
  clairvoyant: it knows the day's later requests, which the network never sees.
- ``mpc``: the rolling horizon of ``mpc`` (step t's realized demand, the mean after it),
  an expert that knows no more than the network.
- ``mpc_saa``: the sample-average lookahead of ``mpc_saa`` over ``futures`` training days,
  drawn once per run after the held-out days and never labelled or evaluated on. Also
  non-clairvoyant, and ahead of ``mpc`` where it was measured.

Whatever the expert, the network that imitates it sees only what an operator sees.

**The learner**

One network shared by all aircraft, on the observation of the sequential view of the
case's mean instance (:class:`~deepdispatch.envs.multi.SequentialDispatchEnv` with the
action mask and the extra features, what MA-DQN sees): aircraft decide in turn within a
step, each seeing the provisional state of the earlier ones. It outputs one score per
action (recharge, fly to or stay at vertiport k) and acts greedily over the actions its
mask allows; trained by cross-entropy against the expert's action of each aircraft, the
earlier aircraft of the step taking the expert's actions (teacher forcing within a step).

**DAgger (Ross, Gordon & Bagnell 2011)**

Round 0 follows the expert through ``days`` training days (behaviour cloning: one solve per
step of each day). Each later round plays the current network on ``days`` new training
days and labels every state it reaches with the expert's continuation from there, so that
the network learns to recover from its own mistakes; the network is trained again on all
the labelled states so far. After each round the network is scored by its mean profit
online on ``eval_days`` held-out training days, and the best round's is kept.

Training days come from the training stream of the run's seed as ``ma_dqn_stoch``'s do
(:func:`~deepdispatch.stochastic.trained.stochastic_days`), none equal to a possible test
day; the held-out days are the first of them, the ``mpc_saa`` expert's futures the next.
The network acts online as every trained dispatcher does
(:class:`deepdispatch.envs.AgentPolicy`): non-anticipative by construction.

Files of a run (``results/stochastic/train/ma_dagger/seed{seed}/{case}/``):
``q_network.npz`` (:class:`~deepdispatch.agents.numpy_q.NumpyQ`: the scores, masked) and
``hyperparameters.json`` (the settings, the seed, the placement, and per round the states
labelled, the held-out profit, the seconds of solving and of training).
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from deepdispatch.agents.common import RECORD_FILE
from deepdispatch.agents.numpy_q import Q_FILE, NumpyQ
from deepdispatch.dynamics import step as dynamics_step
from deepdispatch.envs.agent import AgentPolicy
from deepdispatch.envs.multi import SequentialDispatchEnv
from deepdispatch.instance import Instance
from deepdispatch.policy import run_online
from deepdispatch.registry import names
from deepdispatch.stochastic.defaults import DEFAULTS
from deepdispatch.stochastic.scenario_files import scenario_instance
from deepdispatch.stochastic.scenarios import DemandModel
from deepdispatch.stochastic.trained import read_run_record, stochastic_days

__all__ = ["METHOD", "EXPERTS", "ImitationSettings", "ImitationRun", "train_imitation",
           "load_imitation", "imitation_policy"]

log = logging.getLogger(__name__)

METHOD = "ma_dagger"
# who labels the states (module docstring): hindsight, and the stage's untrained re-optimisers
EXPERTS = ("hindsight", *names("stochastic", family="online_optimiser", trained=False))


@dataclass(frozen=True)
class ImitationSettings:
    """How ``ma_dagger`` is trained (module docstring)."""

    # training days per round
    days: int = DEFAULTS["ma_dagger"]["days"]
    # DAgger rounds after round 0 (behaviour cloning)
    rounds: int = DEFAULTS["ma_dagger"]["rounds"]
    # held-out training days ranking the rounds' networks
    eval_days: int = DEFAULTS["ma_dagger"]["eval_days"]
    hidden: tuple[int, ...] = (256,)
    epochs: int = 20               # passes over the labelled states after each round
    batch_size: int = 256
    learning_rate: float = 1e-3
    time_limit_s: float = DEFAULTS["time_limit_s"]  # HiGHS limit of each expert solve
    expert: str = "hindsight"      # one of EXPERTS
    futures: int = DEFAULTS["mpc_saa"]["futures"]  # the mpc_saa expert's lookahead days

    def __post_init__(self) -> None:
        if self.expert not in EXPERTS:
            raise ValueError(f"{METHOD}: expert must be one of {list(EXPERTS)}, got "
                             f"{self.expert!r}")
        for name in ("days", "eval_days", "epochs", "batch_size", "futures"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{METHOD}: {name} must be >= 1, got {getattr(self, name)}")
        if int(self.rounds) < 0:
            raise ValueError(f"{METHOD}: rounds must be >= 0, got {self.rounds}")
        if not self.hidden or any(int(h) < 1 for h in self.hidden):
            raise ValueError(f"{METHOD}: hidden must be layer widths >= 1, got {self.hidden}")
        if not self.learning_rate > 0 or not self.time_limit_s > 0:
            raise ValueError(f"{METHOD}: learning_rate and time_limit_s must be > 0")

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ImitationSettings:
        """The settings of a mapping (a run's record, the config's ``ma_dagger``).

        Parameters
        ----------
        d : dict[str, Any]
            Some of the settings' fields; the others take their defaults.

        Returns
        -------
        ImitationSettings
            The settings (``hidden`` as a tuple of ints).

        Raises
        ------
        ValueError
            When ``d`` has a key that is not a setting, or a setting is out of range.
        """
        known = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"{METHOD}: unknown setting(s) {unknown}; expected some of "
                             f"{sorted(known)}")
        d = dict(d)
        if "hidden" in d:
            d["hidden"] = tuple(int(h) for h in d["hidden"])
        return cls(**d)


@dataclass
class ImitationRun:
    """A trained ``ma_dagger``.

    Attributes
    ----------
    q : NumpyQ
        Its network (the best round's).
    settings : ImitationSettings
        How it was trained.
    seed : int
        The run's seed.
    placement : numpy.ndarray
        (N,) the placement it was trained from.
    rounds : list[dict[str, Any]]
        The per-round log (states labelled, profits, loss, seconds).
    best_round : int
        The round whose network is kept.
    """

    q: NumpyQ
    settings: ImitationSettings
    seed: int
    placement: np.ndarray
    rounds: list[dict[str, Any]] = field(default_factory=list)
    best_round: int = 0

    @property
    def train_seconds(self) -> float:
        """CPU seconds of all rounds: solving, fitting and evaluating."""
        return float(sum(r["solve_seconds"] + r["fit_seconds"] + r["eval_seconds"]
                         for r in self.rounds))


def _view(mean: Instance, placement: np.ndarray) -> SequentialDispatchEnv:
    """The sequential view the network observes (mask and extra features, dollar reward)."""
    return SequentialDispatchEnv(mean, placement, "dollar", obs_mask=True, obs_extra=True)


def imitation_policy(mean: Instance, q, placement: np.ndarray) -> AgentPolicy:
    """The network ``q`` acting online on the case of ``mean``.

    Parameters
    ----------
    mean : Instance
        The case's mean instance (the view's observations are built on it).
    q : NumpyQ
        The network (anything with ``act(obs) -> code``).
    placement : numpy.ndarray
        (N,) a valid placement (the view needs one).

    Returns
    -------
    AgentPolicy
        The policy.
    """
    return AgentPolicy(q.act, _view(mean, placement))


class _Expert:
    """The labeller of the states (module docstring): ``hindsight`` is the rolling horizon of
    ``mpc`` with the day's own requests as its one future, ``mpc`` the rolling horizon itself,
    ``mpc_saa`` the sample-average lookahead over ``futures`` (K, T, M+1, M+1)."""

    def __init__(self, mean: Instance, settings: ImitationSettings,
                 futures: np.ndarray | None = None):
        self.clairvoyant = settings.expert == "hindsight"
        if self.clairvoyant:
            from deepdispatch.stochastic.mpc import MPCPolicy  # local: linopy, about 1.2 s

            self.policy = MPCPolicy(mean, time_limit_s=settings.time_limit_s)
        else:
            # the stage's own policy of that method; local: methods imports this module
            from deepdispatch.stochastic.methods import make_policy

            self.policy = make_policy(settings.expert, mean, futures=futures,
                                      time_limit_s=settings.time_limit_s)

    def start(self, day: np.ndarray, placement: np.ndarray) -> None:
        if self.clairvoyant:
            self.policy.futures = np.asarray(day, dtype=np.int64)[None]
        self.policy.reset(placement)

    def act(self, t: int, location: np.ndarray, battery_kwh: np.ndarray,
            demand_t: np.ndarray) -> np.ndarray:
        a = self.policy.act(t, location, battery_kwh, demand_t)
        if self.policy.status != "ok":
            raise RuntimeError(f"{METHOD}: the expert's solve at step {t} ended "
                               f"{self.policy.status}")
        return a


def _label_day(mean: Instance, view: SequentialDispatchEnv, expert: _Expert, day: np.ndarray,
               placement: np.ndarray,
               learner: AgentPolicy | None) -> tuple[list[np.ndarray], list[int], float]:
    """Play ``day`` (the learner's actions, or the expert's when ``learner`` is None) and
    label every aircraft's decision of every step with the expert's action from the state
    reached. Returns (observations, labels, the day's profit)."""
    core = view.core
    loc = np.asarray(placement, dtype=np.int64).copy()
    bat = np.full(mean.N, mean.battery_kwh)
    expert.start(day, loc)
    if learner is not None:
        learner.reset(loc)
    obs: list[np.ndarray] = []
    labels: list[int] = []
    profit = 0.0
    for t in range(mean.T):
        d_t = day[t]
        target = expert.act(t, loc, bat, d_t)
        core.start_step(t, loc, bat, d_t)
        for i in range(mean.N):
            mask = core.mask(i)
            a = int(target[i])
            if not mask[a]:
                raise RuntimeError(f"{METHOD}: the expert's action {a} of aircraft {i} at step "
                                   f"{t} is masked")
            obs.append(core.observe(i, mask))
            labels.append(a)
            core.decide(a)
        acts = target if learner is None else learner.act(t, loc, bat, d_t)
        out = dynamics_step(mean, t, loc, bat, acts, demand=d_t)
        profit += float(out.profit.sum())
        loc, bat = out.next_location, out.next_battery_kwh
    return obs, labels, profit


class _Net:
    """The scoring network (torch) and its fit; :meth:`numpy` for acting."""

    def __init__(self, n_obs: int, n_actions: int, settings: ImitationSettings, seed: int):
        # local: torch, about 3 s to import, only where a network is trained
        import torch
        from torch import nn

        self.torch = torch
        torch.manual_seed(int(seed))
        layers: list[nn.Module] = []
        width = n_obs
        for h in settings.hidden:
            layers += [nn.Linear(width, int(h)), nn.ReLU()]
            width = int(h)
        layers.append(nn.Linear(width, n_actions))
        self.model = nn.Sequential(*layers)
        self.opt = torch.optim.Adam(self.model.parameters(), lr=settings.learning_rate)
        self.n_actions = n_actions
        self.settings = settings
        self.rng = np.random.default_rng(int(seed))

    def fit(self, X: np.ndarray, y: np.ndarray) -> float:
        """Epochs of minibatch cross-entropy over the masked scores; the last epoch's loss."""
        torch = self.torch
        s = self.settings
        Xt = torch.from_numpy(X)
        yt = torch.from_numpy(y)
        masked = Xt[:, -self.n_actions:] < 0.5
        loss_value = float("nan")
        for _ in range(s.epochs):
            order = torch.from_numpy(self.rng.permutation(len(y)))
            total = 0.0
            for start in range(0, len(y), s.batch_size):
                idx = order[start:start + s.batch_size]
                logits = self.model(Xt[idx]).masked_fill(masked[idx], -1e9)
                loss = torch.nn.functional.cross_entropy(logits, yt[idx])
                self.opt.zero_grad()
                loss.backward()
                self.opt.step()
                total += float(loss.detach()) * len(idx)
            loss_value = total / len(y)
        return loss_value

    def numpy(self) -> NumpyQ:
        from torch import nn  # local: torch, about 3 s (see _Net.__init__)

        lin = [m for m in self.model if isinstance(m, nn.Linear)]
        return NumpyQ([m.weight.detach().numpy().copy() for m in lin],
                      [m.bias.detach().numpy().copy() for m in lin],
                      n=self.n_actions, masked=True, dueling=False)


def _mean_online(mean: Instance, q: NumpyQ, placement: np.ndarray, days: list[Instance]) -> float:
    policy = imitation_policy(mean, q, placement)
    return float(np.mean([run_online(day, policy, placement).profit for day in days]))


def train_imitation(mean: Instance, seed: int, placement: np.ndarray,
                    out_dir: str | Path | None = None, *, settings: ImitationSettings | None = None,
                    demand: DemandModel | None = None, scenario_seed: int = 0,
                    exclude: np.ndarray | None = None, threads: int = 1) -> ImitationRun:
    """Train ``ma_dagger`` on the case whose mean instance is ``mean`` (module docstring).

    Parameters
    ----------
    mean : Instance
        The case's mean instance.
    seed : int
        The run's seed (the network's initialisation and its training days).
    placement : numpy.ndarray
        (N,) vertiport ids every day starts from.
    out_dir : str or Path, optional
        Where the run's files are written when given.
    settings : ImitationSettings, optional
        How it is trained (None: the defaults).
    demand : DemandModel, optional
        The days' demand model (None: the Poisson default).
    scenario_seed : int
        The seed of the days' streams.
    exclude : numpy.ndarray, optional
        The possible test days (S, T, M+1, M+1), never trained on.
    threads : int
        Torch's threads.

    Returns
    -------
    ImitationRun
        The run, with the best round's network.

    Raises
    ------
    RuntimeError
        When an expert's solve does not end ``ok``.
    """
    import torch  # local: about 3 s to import, only where a network is trained

    torch.set_num_threads(int(threads))
    settings = settings or ImitationSettings()
    demand = demand or DemandModel()
    placement = np.asarray(placement, dtype=np.int64)
    mean.check_placement(placement)
    held_out, stream = stochastic_days(mean, demand, scenario_seed, seed, settings.eval_days,
                                       exclude)
    eval_insts = [scenario_instance(mean, d, k) for k, d in enumerate(held_out)]
    futures = (np.stack([next(stream) for _ in range(settings.futures)])
               if settings.expert == "mpc_saa" else None)
    view = _view(mean, placement)
    expert = _Expert(mean, settings, futures)
    net = _Net(view.observation_space.shape[0], mean.M + 1, settings, seed)
    X: list[np.ndarray] = []
    y: list[int] = []
    run = ImitationRun(q=net.numpy(), settings=settings, seed=int(seed), placement=placement.copy())
    best = -np.inf
    learner: AgentPolicy | None = None
    for r in range(settings.rounds + 1):
        t0 = time.process_time()
        profits = []
        for _ in range(settings.days):
            obs, labels, profit = _label_day(mean, view, expert, next(stream), placement, learner)
            X += obs
            y += labels
            profits.append(profit)
        t1 = time.process_time()
        loss = net.fit(np.asarray(X, dtype=np.float32), np.asarray(y, dtype=np.int64))
        t2 = time.process_time()
        q = net.numpy()
        score = _mean_online(mean, q, placement, eval_insts)
        t3 = time.process_time()
        run.rounds.append({"round": r, "states": len(y),
                           "played_by": "expert" if learner is None else "network",
                           "played_profit": float(np.mean(profits)), "loss": loss,
                           "eval_profit": score, "solve_seconds": t1 - t0, "fit_seconds": t2 - t1,
                           "eval_seconds": t3 - t2})
        log.info("%s %s round %d: %d labelled states, played $%.2f, held-out $%.2f, loss %.4f "
                 "(%.1f s solving, %.1f s fitting)", METHOD, mean.case, r, len(y), np.mean(profits),
                 score, loss, t1 - t0, t2 - t1)
        if score > best:
            best, run.q, run.best_round = score, q, r
        learner = imitation_policy(mean, q, placement)
    if out_dir is not None:
        _write(run, mean, out_dir, demand, scenario_seed)
    return run


def _write(run: ImitationRun, mean: Instance, out_dir: str | Path, demand: DemandModel,
           scenario_seed: int) -> None:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    run.q.save(out / Q_FILE)
    record = {"method": METHOD, "case": mean.case, "seed": run.seed,
              "settings": asdict(run.settings), "demand": asdict(demand),
              "scenario_seed": int(scenario_seed), "placement": run.placement.tolist(),
              "best_round": run.best_round, "train_seconds": round(run.train_seconds, 3),
              "rounds": run.rounds}
    (out / RECORD_FILE).write_text(json.dumps(record, indent=1) + "\n")


def load_imitation(run_dir: str | Path, mean: Instance) -> ImitationRun:
    """The ``ma_dagger`` run in ``run_dir`` for the case of ``mean``.

    Parameters
    ----------
    run_dir : str or Path
        The run's directory (``q_network.npz``, ``hyperparameters.json``).
    mean : Instance
        The case's mean instance.

    Returns
    -------
    ImitationRun
        The run.

    Raises
    ------
    ValueError
        Naming the file when it holds another method's or case's run, or a network that
        does not fit.
    """
    run_dir = Path(run_dir)
    record, placement = read_run_record(run_dir, METHOD, mean, ("settings",))
    q = NumpyQ.load(run_dir / Q_FILE)
    n_obs = _view(mean, placement).observation_space.shape[0]
    if q.n_inputs != n_obs or q.n != mean.M + 1 or not q.masked:
        raise ValueError(f"{run_dir / Q_FILE}: a network of {q.n_inputs} inputs and {q.n} actions "
                         f"does not fit {mean.case} ({n_obs} inputs, {mean.M + 1} actions, masked)")
    return ImitationRun(q=q, settings=ImitationSettings.from_dict(record["settings"]),
                        seed=int(record["seed"]), placement=placement,
                        rounds=list(record.get("rounds", [])),
                        best_round=int(record.get("best_round", 0)))
