"""What training, rollout and evaluation of the DQN dispatchers share: the environment of
each method, its greedy plan, and a plan turned into an episode of that environment.

- ``ma_dqn``: :class:`~deepdispatch.envs.SequentialDispatchEnv` (one decision per aircraft,
  in aircraft order within each step), one shared Q-network.
- ``sa_dqn``: :class:`~deepdispatch.envs.JointDispatchEnv` (one joint action per step);
  refused when (M+1)^N exceeds ``sa_max_actions``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from deepdispatch.agents.numpy_q import Q_FILE, NumpyQ
from deepdispatch.agents.profiles import HYPER_CLASSES, DQNHyper, MAHyper, hyper_from_dict
from deepdispatch.dynamics import FLIGHT, RECHARGE_KIND, simulate
from deepdispatch.envs import JointDispatchEnv, SequentialDispatchEnv, encode_joint_action
from deepdispatch.instance import Instance

__all__ = ["METHODS", "check_method", "check_sa_size", "decisions_per_episode", "make_env",
           "greedy_actions", "greedy_episode", "demo_episode", "RUN_FILES", "load_trained_run",
           "load_trained_policy", "load_q_network", "FINAL_PLAN_FILE"]

if TYPE_CHECKING:  # torch and stable-baselines3 are imported only where a torch network is used
    from stable_baselines3.dqn.policies import QNetwork

METHODS = tuple(HYPER_CLASSES)

# what :func:`deepdispatch.agents.train.train` writes that a trained network is loaded from:
# the SB3 model (to train on, or to read as a torch network) and the kept network's weights
# (to act with, without torch: NumpyQ), with the run's record
MODEL_FILE, RECORD_FILE = "model.zip", "hyperparameters.json"
# With keep_best, the final network's greedy plan beside plan.csv (the kept network's)
FINAL_PLAN_FILE = "final_plan.csv"
RUN_FILES = (MODEL_FILE, RECORD_FILE, Q_FILE)
_RUN_KEYS = ("method", "case", "placement", "seed")


def _run_record(run: Path, inst: Instance, method: str | None, network: Path,
                ) -> tuple[DQNHyper, dict[str, Any], np.ndarray]:
    """(hyperparameters, record, placement) of the training run in ``run``, checked."""
    record_file = run / RECORD_FILE
    missing = [str(p) for p in (network, record_file) if not p.exists()]
    if missing:
        raise FileNotFoundError("a trained network needs its training run; missing "
                                f"{', '.join(missing)}")
    record = json.loads(record_file.read_text())
    for key in _RUN_KEYS:
        if key not in record:
            raise ValueError(f"{record_file}: key {key!r} missing (expected the file "
                             "written by train)")
    if method is not None and record["method"] != method:
        raise ValueError(f"{record_file}: a {record['method']} run; expected an {method} network")
    if record["case"] != inst.case:
        raise ValueError(f"{record_file}: the run was trained on {record['case']}, not "
                         f"on {inst.case}")
    hyper = hyper_from_dict(record["method"], record, source=str(record_file))
    placement = np.asarray(record["placement"], dtype=np.int64)
    inst.check_placement(placement, what=f"placement of {record_file}")
    return hyper, record, placement


def load_trained_run(run_dir: str | Path, inst: Instance, method: str | None = None,
                     ) -> tuple[QNetwork, DQNHyper, dict[str, Any], np.ndarray]:
    """Load the run that :func:`~deepdispatch.agents.train.train` wrote into ``run_dir``.

    The network is the saved model's online torch network (:func:`load_q_network`); to
    act with it, :func:`load_trained_policy` reads the same network without torch.

    Parameters
    ----------
    run_dir : str or Path
        The run's folder.
    inst : Instance
        The instance of the run's case.
    method : str, optional
        The method the run must be of (default: any).

    Returns
    -------
    tuple[QNetwork, DQNHyper, dict[str, Any], numpy.ndarray]
        (Q-network, hyperparameters, record, placement): ``record`` is the run's
        ``hyperparameters.json``; ``placement`` the run's own.

    Raises
    ------
    FileNotFoundError
        Naming a missing file.
    ValueError
        Naming the file when a key is missing, the run is of another case or, with
        ``method``, of another method.
    """
    run = Path(run_dir)
    hyper, record, placement = _run_record(run, inst, method, run / MODEL_FILE)
    return load_q_network(run / MODEL_FILE), hyper, record, placement


def load_trained_policy(run_dir: str | Path, inst: Instance, method: str | None = None,
                        ) -> tuple[NumpyQ, DQNHyper, dict[str, Any], np.ndarray]:
    """As :func:`load_trained_run`, with the kept network as a :class:`NumpyQ` read from
    the run's ``q_network.npz`` (the same Q-values as the saved model's network; no torch
    import).

    Parameters
    ----------
    run_dir : str or Path
        The run's folder.
    inst : Instance
        The instance of the run's case.
    method : str, optional
        The method the run must be of (default: any).

    Returns
    -------
    tuple[NumpyQ, DQNHyper, dict[str, Any], numpy.ndarray]
        (network, hyperparameters, record, placement), as :func:`load_trained_run`.

    Raises
    ------
    FileNotFoundError
        Naming a missing file.
    ValueError
        As :func:`load_trained_run`, and naming the file when its input size or actions
        are not those of the run's environment on ``inst``.
    """
    run = Path(run_dir)
    hyper, record, placement = _run_record(run, inst, method, run / Q_FILE)
    q = NumpyQ.load(run / Q_FILE)
    space = make_env(inst, placement, hyper)
    n_obs, n_act = int(space.observation_space.shape[0]), int(space.action_space.n)
    expected_inputs = n_obs - (n_act if hyper.masking and not hyper.mask_features else 0)
    if q.n != n_act or q.n_inputs != expected_inputs or q.masked != bool(hyper.masking):
        raise ValueError(f"{run / Q_FILE}: a network of {q.n_inputs} inputs and {q.n} actions "
                         f"(masked {q.masked}); the run's environment on {inst.case} has "
                         f"{expected_inputs} inputs and {n_act} actions (masked "
                         f"{bool(hyper.masking)})")
    return q, hyper, record, placement


class _NoOptimizer:
    """The optimizer of a policy that is loaded to act only: the first torch optimizer of a
    process imports torch._dynamo (about 1.4 s), and a loaded network takes no step."""

    def __init__(self, params, lr=None, **kwargs) -> None:
        pass


def load_q_network(model_file: str | Path) -> QNetwork:
    """The online Q-network of a saved :class:`~deepdispatch.agents.dqn.DispatchDQN`
    (``model.zip``), in evaluation mode, without the model around it (no replay buffer,
    no optimizer): the policy is rebuilt from the saved class, spaces and keyword
    arguments and loaded with the saved parameters.

    Parameters
    ----------
    model_file : str or Path
        The saved model (``model.zip``).

    Returns
    -------
    QNetwork
        The online Q-network, in evaluation mode.
    """
    # local (the TYPE_CHECKING note above): stable-baselines3 and torch, about 3.5 s
    from stable_baselines3.common.save_util import load_from_zip_file

    data, params, _ = load_from_zip_file(model_file, device="cpu")
    kwargs = {**data["policy_kwargs"], "optimizer_class": _NoOptimizer}
    kwargs.pop("optimizer_kwargs", None)
    policy = data["policy_class"](data["observation_space"], data["action_space"], lambda _: 0.0,
                                  **kwargs)
    policy.load_state_dict(params["policy"])
    policy.set_training_mode(False)
    return policy.q_net


def check_method(method: str, hyper: DQNHyper | None = None) -> None:
    """ValueError unless ``method`` is a DQN method (and ``hyper`` its hyperparameters).

    Parameters
    ----------
    method : str
        The method's name, one of :data:`METHODS`.
    hyper : DQNHyper, optional
        Hyperparameters that must be of ``method``'s class (default: not checked).

    Raises
    ------
    ValueError
        When ``method`` is unknown or ``hyper`` is of another class.
    """
    if method not in HYPER_CLASSES:
        raise ValueError(f"unknown method {method!r}; expected one of {METHODS}")
    if hyper is not None and not isinstance(hyper, HYPER_CLASSES[method]):
        raise ValueError(f"{method} needs {HYPER_CLASSES[method].__name__} hyperparameters, "
                         f"got {type(hyper).__name__}")


def decisions_per_episode(inst: Instance, method: str) -> int:
    """Env steps per episode: T * N for ma_dqn, T for sa_dqn.

    Parameters
    ----------
    inst : Instance
        The instance.
    method : str
        ``ma_dqn`` or ``sa_dqn``.

    Returns
    -------
    int
        The decisions of one episode.
    """
    return inst.T * inst.N if method == "ma_dqn" else inst.T


def check_sa_size(inst: Instance, sa_max_actions: int) -> None:
    """Raise ValueError when the joint action space exceeds ``sa_max_actions``.

    Parameters
    ----------
    inst : Instance
        The instance; its joint action space has (M+1)^N actions.
    sa_max_actions : int
        The most joint actions allowed (``train.sa_max_actions``).

    Raises
    ------
    ValueError
        When (M+1)^N > ``sa_max_actions``.
    """
    n = (inst.M + 1) ** inst.N
    if n > sa_max_actions:
        raise ValueError(
            f"sa_dqn refuses {inst.case}: its joint action space has (M+1)^N = "
            f"{inst.M + 1}^{inst.N} = {n:,} actions, above train.sa_max_actions = "
            f"{sa_max_actions:,} (the Q-network's output layer and the action table would not "
            "fit); use ma_dqn"
        )


def make_env(inst: Instance, placement: np.ndarray, hyper: DQNHyper):
    """The Gymnasium env of ``hyper``'s method, configured by it (reward, masking, obs_extra).

    Parameters
    ----------
    inst : Instance
        The instance.
    placement : numpy.ndarray
        (N,) initial vertiport ids.
    hyper : DQNHyper
        The hyperparameters of ``ma_dqn`` (:class:`SequentialDispatchEnv`) or ``sa_dqn``
        (:class:`JointDispatchEnv`).

    Returns
    -------
    SequentialDispatchEnv or JointDispatchEnv
        The environment, not yet reset.
    """
    if isinstance(hyper, MAHyper):
        return SequentialDispatchEnv(inst, placement, hyper.reward, obs_mask=hyper.masking,
                                     obs_extra=hyper.obs_extra)
    check_method(hyper.method, hyper)
    return JointDispatchEnv(inst, placement, hyper.reward, obs_mask=hyper.masking)


def greedy_actions(q_net, env) -> np.ndarray:
    """Roll out the greedy policy of ``q_net`` in ``env`` from its reset; (T, N) codes.

    The policy is deterministic (argmax of the Q-values, masked when the net is masked),
    computed by :class:`~deepdispatch.agents.numpy_q.NumpyQ` like every greedy action
    (``q_net``: a torch Q-network or a NumpyQ).

    Parameters
    ----------
    q_net : QNetwork or NumpyQ
        The network.
    env : SequentialDispatchEnv or JointDispatchEnv
        The environment, reset here.

    Returns
    -------
    numpy.ndarray
        (T, N) action codes.
    """
    return greedy_episode(q_net, env)[0]


def greedy_episode(q_net, env) -> tuple[np.ndarray, float]:
    """:func:`greedy_actions` and the plan's profit on ``env``'s instance.

    The profit is summed as :attr:`deepdispatch.dynamics.Trajectory.total_profit` sums
    the replay of the plan (the same StepOutcomes, so the same float), without replaying
    it. A :class:`SequentialDispatchEnv` is driven through its core (the same
    observations, masks and transitions as its ``step``, without the info dicts).

    Parameters
    ----------
    q_net : QNetwork or NumpyQ
        The network.
    env : SequentialDispatchEnv or JointDispatchEnv
        The environment, reset here.

    Returns
    -------
    tuple[numpy.ndarray, float]
        (actions (T, N), profit in dollars).
    """
    fast = q_net if isinstance(q_net, NumpyQ) else NumpyQ.from_network(q_net)
    profits = []
    if isinstance(env, SequentialDispatchEnv):
        env.reset()
        core = env.core
        while not core.done:
            i = core.i
            if core.decide(fast.act(core.observe(i, core.mask(i))))[3]:
                profits.append(core.last_outcome.profit)
        actions = core.actions.copy()
    else:
        obs, _ = env.reset()
        done = False
        while not done:
            obs, _, done, _, _ = env.step(fast.act(obs))
            profits.append(env.last_outcome.profit)
        actions = env.actions.copy()
    return actions, float(np.stack(profits).sum())


def demo_episode(inst: Instance, placement: np.ndarray, actions: np.ndarray, hyper: DQNHyper,
                 aircraft: bool = True):
    """A plan (T, N codes) as an episode of ``hyper``'s env, for :meth:`DispatchDQN.set_demo`.

    Each aircraft's code is what the dynamics applied (a flight, a recharge or a wait),
    which the env's mask allows for any plan.

    Parameters
    ----------
    inst : Instance
        The instance.
    placement : numpy.ndarray
        (N,) initial vertiport ids.
    actions : numpy.ndarray
        The plan, (T, N) codes.
    hyper : DQNHyper
        The hyperparameters whose env the episode is of.
    aircraft : bool, default True
        With ``ma_dqn``: the episode as aircraft transitions.

    Returns
    -------
    tuple
        (episode, terminal obs, profit). ``ma_dqn`` with ``aircraft``: episode =
        {aircraft: [[obs, action, own reward], ...]} (aircraft transitions); otherwise a
        list of the env's decisions [(obs, action, reward, next obs, done), ...]
        (``sa_dqn``: one joint action per step).

    Raises
    ------
    ValueError
        When the mask forbids a code of the plan.
    """
    traj = simulate(inst, placement, actions)
    kind, nxt = traj.stacked("kind"), traj.stacked("next_location")
    applied = np.where(kind == FLIGHT, nxt, np.where(kind == RECHARGE_KIND, 0, traj.location))
    env = make_env(inst, placement, hyper)
    obs, info = env.reset()
    multi = isinstance(hyper, MAHyper)
    if multi:
        steps = [int(a) for a in applied.reshape(-1)]
    else:
        steps = [encode_joint_action(applied[t], inst.M) for t in range(inst.T)]
    per_aircraft = aircraft and multi
    episode: dict[int, list] | list[tuple] = {} if per_aircraft else []
    profit = 0.0
    for d, a in enumerate(steps):
        if not info["action_mask"][a]:
            raise ValueError(f"{inst.case}: decision {d} of the plan (code {a}) is masked")
        if per_aircraft:
            episode.setdefault(env.agent, []).append([obs, a, 0.0])
        nobs, r, done, _, info = env.step(a)
        if per_aircraft and info["step_closed"]:
            for j, rr in enumerate(info["aircraft_rewards"]):
                episode[j][-1][2] = float(rr)
        elif not per_aircraft:
            episode.append((obs, a, float(r), nobs, bool(done)))
        obs = nobs
        profit += float(info["profit"])
    return episode, obs, profit
