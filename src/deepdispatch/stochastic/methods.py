"""The methods of the stochastic stage, all on the same days (common random numbers).

=========== ================================================================= ========
method      what it does on a day                                             online
=========== ================================================================= ========
hindsight   exact optimum of the day (perfect information) from the fixed     no
            placement: an upper bound on every method, not an operator
opt_plan    the deterministic optimum's plan (results/plans/opt) as is        yes
mpc         rolling horizon, mean lookahead (:mod:`.mpc`)                     yes
mpc_saa     rolling horizon, sample-average lookahead over K training days    yes
greedy      the greedy baseline closed-loop on the forecast (:mod:`.online`)  yes
ma_dqn      the pipeline's MA-DQN network (trained on the mean day), greedy   yes
            on realized demand (:mod:`.trained`), one run per seed
ma_dqn_stoch  MA-DQN trained on sampled training days (:mod:`.trained`),      yes
            acting as ma_dqn
mpc_tuned   mpc planning against a scaled mean, the scale learned on training yes
            days (:mod:`.tuned`), one run per seed
ma_dagger   a network imitating the hindsight optimum's continuation (DAgger, yes
            :mod:`.imitation`), one run per seed
=========== ================================================================= ========

The trained methods (ma_dqn, ma_dqn_stoch, mpc_tuned, ma_dagger) act with a training run,
loaded by :func:`load_training`.

Every method starts from the same placement (the t = 0 ``location`` of the deterministic
optimum's plan) with full batteries, and every plan is stepped through the dynamics on
the day's demand. ``hindsight`` re-solves one built flow model per case
(:class:`~deepdispatch.stochastic.mpc.FlowResolver` at t = 0 with the whole day known),
the same exact model as :func:`deepdispatch.optimize.solve` with ``placement`` fixed
(tested equal), at a tenth of the cost of rebuilding it for every day; its plan is the
flow decomposed by :func:`deepdispatch.optimize.decompose.decompose`, replayed and checked
against the objective to the cent.

:func:`score_method` runs a method on every day and writes its outputs with
:mod:`deepdispatch.stochastic.day_plans` (the day plan files, their replay, the per-day
rows).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from deepdispatch import registry
from deepdispatch.dynamics import simulate
from deepdispatch.instance import Instance
from deepdispatch.optimize import ABS_GAP_TOL
from deepdispatch.optimize.decompose import decompose
from deepdispatch.policy import OnlineRun, Policy, run_online
from deepdispatch.policy import make_policy as make_user_policy
from deepdispatch.stochastic.day_plans import day_rows, replay_day_plans, write_day_plans
from deepdispatch.stochastic.defaults import (
    DEFAULTS,
    METHODS,
    ONLINE_METHODS,
    TRAINED_METHODS,
)
from deepdispatch.stochastic.imitation import ImitationRun, imitation_policy, load_imitation
from deepdispatch.stochastic.online import GreedyPolicy, OptPlanPolicy
from deepdispatch.stochastic.scenario_files import Scenarios, scenario_instance
from deepdispatch.stochastic.scenarios import DemandModel, possible_test_days, training_days
from deepdispatch.stochastic.trained import QNetworkPolicy, TrainedRun, load_run

if TYPE_CHECKING:  # the optimisers (linopy, highspy) are imported by the methods that solve
    from deepdispatch.optimize.resolve import FlowResolver
    from deepdispatch.stochastic.tuned import TunedRun

    TrainingRun = TrainedRun | TunedRun | ImitationRun

__all__ = [
    "DayResult",
    "hindsight_rows",
    "make_policy",
    "load_training",
    "saa_futures",
    "hindsight_day",
    "run_method",
    "score_settings",
    "score_method",
]


@dataclass(frozen=True)
class DayResult(OnlineRun):
    """One method on day ``scenario``: an :class:`~deepdispatch.policy.OnlineRun` (the
    trajectory on the day, decision seconds per step (T,), status ``ok``/``optimal`` or what
    failed); hindsight's step seconds are its solve time, at t = 0.

    Attributes
    ----------
    scenario : int
        The day's position among the days run (0 by default).
    """

    scenario: int = 0


def saa_futures(mean: Instance, model: DemandModel, scenario_seed: int, k: int, run_seed: int = 0,
                exclude: np.ndarray | None = None) -> np.ndarray:
    """The K lookahead days of ``mpc_saa`` with seed ``run_seed``.

    They are the training days ``run_seed * K .. run_seed * K + K - 1`` of the stream of
    ``scenario_seed`` (so seeds use disjoint days), none equal to a day of ``exclude``.

    Parameters
    ----------
    mean : Instance
        The case's mean instance.
    model : DemandModel
        How the days are drawn.
    scenario_seed : int
        The seed of the days' streams.
    k : int
        K, the number of lookahead days (>= 1).
    run_seed : int
        The run's seed (0 by default).
    exclude : numpy.ndarray, optional
        Days (S, T, M+1, M+1) the lookahead days must not equal (the test days).

    Returns
    -------
    numpy.ndarray
        The days (K, T, M+1, M+1).

    Raises
    ------
    ValueError
        When ``k`` < 1.
    """
    if int(k) < 1:
        raise ValueError(f"mpc_saa needs at least one future, got {k}")
    it = training_days(mean, model, scenario_seed, exclude=exclude)
    for _ in range(int(run_seed) * int(k)):
        next(it)
    return np.stack([next(it) for _ in range(int(k))])


def load_training(method: str, run_dir: str | Path, mean: Instance) -> TrainingRun:
    """The training run of the trained ``method`` in ``run_dir`` for the case of ``mean``.

    Parameters
    ----------
    method : str
        A trained method (ma_dqn, ma_dqn_stoch, mpc_tuned, ma_dagger).
    run_dir : str or Path
        The run's directory.
    mean : Instance
        The case's mean instance.

    Returns
    -------
    TrainingRun
        The run (it has ``seed`` and ``placement``).

    Raises
    ------
    ValueError
        When ``method`` is not a trained method, or the directory holds another method's
        run (an ma_dqn network trained on sampled days is ma_dqn_stoch's).
    """
    if method == "mpc_tuned":
        from deepdispatch.stochastic.tuned import load_tuned  # local: linopy, about 1 s

        return load_tuned(run_dir, mean)
    if method == "ma_dagger":
        return load_imitation(run_dir, mean)
    if method not in TRAINED_METHODS:
        raise ValueError(f"{method} is not a trained method; expected one of "
                         f"{list(TRAINED_METHODS)}")
    run = load_run(run_dir, mean)
    if run.stochastic != (method == "ma_dqn_stoch"):
        kind = "sampled days" if run.stochastic else "the mean day"
        raise ValueError(f"{run_dir}: a network trained on {kind} is not method {method}")
    return run


def make_policy(method: str, mean: Instance, *, opt_actions: np.ndarray | None = None,
                futures: np.ndarray | None = None, time_limit_s: float = DEFAULTS["time_limit_s"],
                threads: int = 1, solver_seed: int = 0, run: TrainingRun | None = None,
                policy: str | None = None, seed: int | None = None) -> Policy:
    """The online policy of ``method`` for the case whose mean instance is ``mean``.

    Parameters
    ----------
    method : str
        An online method (or a user's method's name when ``policy`` is given).
    mean : Instance
        The case's mean instance (the forecast).
    opt_actions : numpy.ndarray, optional
        opt_plan's need: (T, N), the deterministic optimum's plan.
    futures : numpy.ndarray, optional
        mpc_saa's need: (K, T, M+1, M+1) training days (:func:`saa_futures`).
    time_limit_s : float
        The rolling-horizon solvers' time limit per solve, in seconds.
    threads : int
        The solvers' threads.
    solver_seed : int
        The solvers' seed.
    run : TrainingRun, optional
        The trained methods' need: their training run (:func:`load_training`).
    policy : str, optional
        A user's method (config custom_methods): its policy, MODULE:FACTORY, built from
        ``mean`` and its run ``seed`` (:func:`deepdispatch.policy.make_policy`).
    seed : int, optional
        The user's method's run seed.

    Returns
    -------
    Policy
        The method's policy.

    Raises
    ------
    ValueError
        When the method's need is missing or the method is unknown.
    """
    if policy is not None:
        return make_user_policy(policy, mean, seed)
    if method in TRAINED_METHODS:
        if run is None:
            raise ValueError(f"{method} needs a trained run (--run DIR)")
        if method == "mpc_tuned":
            from deepdispatch.stochastic.mpc import TunedMPCPolicy  # local: linopy, about 1 s

            return TunedMPCPolicy(mean, run.scale, time_limit_s=time_limit_s, threads=threads,
                                  seed=solver_seed)
        if method == "ma_dagger":
            return imitation_policy(mean, run.q, run.placement)
        return QNetworkPolicy(mean, run.q, run.hyper, run.placement)
    if method == "opt_plan":
        if opt_actions is None:
            raise ValueError("opt_plan needs the deterministic optimum's actions")
        return OptPlanPolicy(opt_actions)
    if method == "greedy":
        return GreedyPolicy(mean)
    if registry.method(method).family == "online_optimiser":
        from deepdispatch.stochastic.mpc import MPCPolicy, SAAPolicy  # local: linopy, about 1 s
    if method == "mpc":
        return MPCPolicy(mean, time_limit_s=time_limit_s, threads=threads, seed=solver_seed)
    if method == "mpc_saa":
        if futures is None:
            raise ValueError("mpc_saa needs its sampled futures")
        return SAAPolicy(mean, futures, time_limit_s=time_limit_s, threads=threads,
                         seed=solver_seed)
    raise ValueError(f"unknown online method {method!r}; expected one of {list(ONLINE_METHODS)}")


def hindsight_day(resolver: FlowResolver, day: Instance, placement: np.ndarray, scenario: int = 0
                  ) -> DayResult:
    """Exact optimum of ``day`` from ``placement`` on the resolver's built model.

    Parameters
    ----------
    resolver : FlowResolver
        The case's built flow model (one future: the day, known whole at t = 0).
    day : Instance
        The day.
    placement : numpy.ndarray
        (N,) vertiport ids the aircraft start at.
    scenario : int
        The day's number in the result (0 by default).

    Returns
    -------
    DayResult
        The optimal plan's trajectory, the solve seconds at t = 0 (zeros after) and the
        solver's status.

    Raises
    ------
    RuntimeError
        When the solve finds no plan, or the decomposed plan does not replay to the
        objective (within the optimiser's absolute gap tolerance).
    """
    g = resolver.graph
    past = np.zeros(g.n_arcs, dtype=np.int64)
    np.add.at(past, resolver.source_arcs(placement), 1)
    t0 = time.perf_counter()
    sol = resolver.solve(0, past, day.demand[0], np.asarray(day.demand)[None])
    if sol.flow is None:
        raise RuntimeError(f"{day.source}: hindsight found no plan ({sol.status})")
    # the placement's own aircraft numbers
    _, actions = decompose(day, g, sol.flow, placement=placement)
    traj = simulate(day, placement, actions)
    if abs(traj.total_profit - sol.objective) >= ABS_GAP_TOL:
        raise RuntimeError(f"{day.source}: hindsight plan replays to {traj.total_profit:.6f}, "
                           f"objective {sol.objective:.6f}")
    seconds = np.zeros(day.T)
    seconds[0] = time.perf_counter() - t0
    return DayResult(traj, seconds, sol.status, scenario=scenario)


def run_method(method: str, mean: Instance, scenarios: Scenarios, placement: np.ndarray, *,
               opt_actions: np.ndarray | None = None, futures: np.ndarray | None = None,
               time_limit_s: float = DEFAULTS["time_limit_s"], threads: int = 1,
               days: Sequence[Instance] | None = None, run: TrainingRun | None = None,
               policy: str | None = None, seed: int | None = None, log=None) -> list[DayResult]:
    """Run ``method`` on every day of ``scenarios`` from ``placement``.

    Parameters
    ----------
    method : str
        A method of the stage (or a user's method's name when ``policy`` is given).
    mean : Instance
        The case's mean instance.
    scenarios : Scenarios
        The days.
    placement : numpy.ndarray
        (N,) vertiport ids the aircraft start at.
    opt_actions : numpy.ndarray, optional
        opt_plan's plan (T, N) (:func:`make_policy`).
    futures : numpy.ndarray, optional
        mpc_saa's lookahead days (:func:`make_policy`).
    time_limit_s : float
        The solvers' time limit per solve, in seconds.
    threads : int
        The solvers' threads.
    days : Sequence[Instance], optional
        The scenario instances if already built (else built here).
    run : TrainingRun, optional
        The training run of a trained method (:func:`load_training`).
    policy : str, optional
        A user's method's policy, MODULE:FACTORY (:func:`make_policy`).
    seed : int, optional
        The user's method's run seed (:func:`make_policy`).
    log : logging.Logger, optional
        Where the mean profit, the decision seconds and the rolling-horizon solves are
        logged; None logs nothing.

    Returns
    -------
    list[DayResult]
        One result per day, in the days' order.

    Raises
    ------
    ValueError
        When the method is unknown or the placement does not fit the case (an
        :class:`~deepdispatch.instance.InstanceError`).
    """
    if method not in METHODS and policy is None:
        raise ValueError(f"unknown method {method!r}; expected one of {list(METHODS)}")
    placement = np.asarray(placement, dtype=np.int64)
    mean.check_placement(placement)
    if days is None:
        days = [scenario_instance(mean, scenarios.demand[s], s) for s in range(len(scenarios))]
    out = []
    if method == "hindsight":
        from deepdispatch.optimize.resolve import FlowResolver  # local: linopy, about 1 s
        from deepdispatch.stochastic.mpc import ONE_FUTURE_FEASIBILITY_JUMP

        resolver = FlowResolver(mean, 1, time_limit_s=time_limit_s, threads=threads,
                                feasibility_jump=ONE_FUTURE_FEASIBILITY_JUMP)
        for s, day in enumerate(days):
            out.append(hindsight_day(resolver, day, placement, s))
    else:
        dispatcher = make_policy(method, mean, opt_actions=opt_actions, futures=futures,
                                 time_limit_s=time_limit_s, threads=threads, run=run, policy=policy,
                                 seed=seed)
        resolver = getattr(dispatcher, "resolver", None)  # the rolling-horizon model, if any
        for s, day in enumerate(days):
            r = run_online(day, dispatcher, placement)
            out.append(DayResult(r.trajectory, r.step_seconds, r.status, scenario=s))
    if log is not None:
        prof = np.array([r.profit for r in out])
        log.info("%s on %s: %d days, mean profit $%.2f, decision %.4f s per step (max %.4f)",
                 method, mean.case, len(out), prof.mean() if prof.size else float("nan"),
                 np.mean([r.step_seconds.mean() for r in out]) if out else float("nan"),
                 max((r.step_seconds.max() for r in out), default=float("nan")))
        if resolver is not None and resolver.solve_seconds:
            sec = np.array(resolver.solve_seconds)
            log.info("%s on %s: %d HiGHS solves of one model built in %.3f s: %.4f s per solve "
                     "(median %.4f, max %.4f)", method, mean.case, sec.size, resolver.build_seconds,
                     sec.mean(), np.median(sec), sec.max())
    return out


def hindsight_rows(mean: Instance, scenarios: Scenarios, placement: np.ndarray, *,
                   demand: DemandModel | None = None,
                   time_limit_s: float = DEFAULTS["time_limit_s"],
                   threads: int = 1) -> pd.DataFrame:
    """The hindsight bound's rows on every day of ``scenarios``: the reference of a method's
    % of hindsight.

    Parameters
    ----------
    mean : Instance
        The case's mean instance.
    scenarios : Scenarios
        The days.
    placement : numpy.ndarray
        (N,) vertiport ids each day is solved exactly from.
    demand : DemandModel, optional
        The days' demand model, for the rows' label (None: the Poisson default).
    time_limit_s : float
        The solver's time limit per day, in seconds.
    threads : int
        The solver's threads.

    Returns
    -------
    pandas.DataFrame
        The rows (:func:`day_rows`) of method ``hindsight``, seed empty.
    """
    results = run_method("hindsight", mean, scenarios, placement, time_limit_s=time_limit_s,
                         threads=threads)
    return day_rows(mean, "hindsight", None, results, demand=(demand or DemandModel()).label())


def score_settings(run: dict, mean: Instance) -> dict:
    """:func:`score_method`'s settings from a run's rule params.

    Parameters
    ----------
    run : dict
        The run's params (:func:`deepdispatch.stochastic.paths.run_params`).
    mean : Instance
        The case's mean instance.

    Returns
    -------
    dict
        seed, demand (a :class:`DemandModel`), the solvers' time_limit_s, mpc_saa's
        scenario_seed and futures, a user's policy, and mpc_saa's ``exclude`` (the test
        stream's first ``exclude_test_days`` days) where the params ask for it.
    """
    out = {k: run[k] for k in ("time_limit_s", "scenario_seed", "futures", "policy") if k in run}
    out["seed"] = run.get("seed")
    out["demand"] = DemandModel.from_dict(dict(run["demand"]))
    if "exclude_test_days" in run:
        out["exclude"] = possible_test_days(mean, out["demand"], run["scenario_seed"],
                                            run["exclude_test_days"])
    return out


def score_method(method: str, mean: Instance, scenarios: Scenarios, placement: np.ndarray,
                 out_plan: str | Path,
                 *, opt_actions: np.ndarray | None = None, seed: int | None = None,
                 demand: DemandModel | None = None, scenario_seed: int = DEFAULTS["seed"],
                 futures: int = DEFAULTS["mpc_saa"]["futures"],
                 time_limit_s: float = DEFAULTS["time_limit_s"],
                 threads: int = 1, run_dir: str | Path | None = None, first: int = 0,
                 exclude: np.ndarray | None = None, policy: str | None = None,
                 log=None) -> pd.DataFrame:
    """Run ``method`` on every day, write its plan file, replay it, return its rows.

    Parameters
    ----------
    method : str
        A method of the stage (or a user's method's name when ``policy`` is given).
    mean : Instance
        The case's mean instance.
    scenarios : Scenarios
        The days.
    placement : numpy.ndarray
        (N,) vertiport ids the aircraft start at.
    out_plan : str or Path
        Where the days' plan file is written (:func:`write_day_plans`).
    opt_actions : numpy.ndarray, optional
        opt_plan's plan (T, N).
    seed : int, optional
        The run's seed: mpc_saa's (required), a user's method's; for a trained method, if
        given, it must agree with the run's.
    demand : DemandModel, optional
        The days' demand model: mpc_saa draws its lookahead days with it, and the rows are
        labelled with it (None: the Poisson default).
    scenario_seed : int
        mpc_saa draws its lookahead days from the training stream of this seed.
    futures : int
        mpc_saa's number of lookahead days (:func:`saa_futures`, run seed ``seed``).
    time_limit_s : float
        The solvers' time limit per solve, in seconds.
    threads : int
        The solvers' threads.
    run_dir : str or Path, optional
        A trained method's run: ma_dqn / ma_dqn_stoch act with the network of ``run_dir``
        (its seed is the rows' seed; an ma_dqn_stoch run must have been trained on sampled
        days, an ma_dqn run on the mean day); mpc_tuned and ma_dagger with their runs in
        ``run_dir`` likewise.
    first : int
        The days are numbered from ``first`` in the plan file and the rows (days
        ``first``.. of a stream, e.g. the test days added after a pilot).
    exclude : numpy.ndarray, optional
        Days mpc_saa's lookahead days must not equal (None: the days of ``scenarios``).
    policy : str, optional
        A user's method runs its ``policy`` (MODULE:FACTORY) built with ``seed``.
    log : logging.Logger, optional
        Where :func:`run_method` logs the run; None logs nothing.

    Returns
    -------
    pandas.DataFrame
        The method's rows (:func:`day_rows`).

    Raises
    ------
    ValueError
        When a trained method has no ``run_dir`` or a ``seed`` other than its run's, or
        mpc_saa has no ``seed``.
    RuntimeError
        When a day's written plan does not replay to its profit.
    """
    fut, run = None, None
    if method in TRAINED_METHODS:
        if run_dir is None:
            raise ValueError(f"{method} needs a trained run directory")
        run = load_training(method, run_dir, mean)
        if seed is not None and int(seed) != run.seed:
            raise ValueError(f"{run_dir}: the run has seed {run.seed}, not {seed}")
        seed = run.seed
    if method == "mpc_saa":
        if seed is None:
            raise ValueError("mpc_saa is seeded: give its seed")
        fut = saa_futures(mean, demand or DemandModel(), scenario_seed, futures, run_seed=int(seed),
                          exclude=scenarios.demand if exclude is None else exclude)
    days = [scenario_instance(mean, scenarios.demand[s], s) for s in range(len(scenarios))]
    results = run_method(method, mean, scenarios, placement, opt_actions=opt_actions, futures=fut,
                         time_limit_s=time_limit_s, threads=threads, days=days, run=run,
                         policy=policy, seed=seed, log=log)
    write_day_plans(out_plan, days, results, first)
    reports = replay_day_plans(out_plan, days, first)
    bad = [s for s, r in reports.items()
           if not r.ok or abs(r.profit - results[s - int(first)].profit) >= 0.005]
    if bad or len(reports) != len(results):
        s = bad[0] if bad else None
        detail = (reports[s].summary()
                  if s is not None else f"{len(reports)} of {len(results)} days written")
        raise RuntimeError(f"{out_plan}: {method} plan of scenario {s} does not replay:\n{detail}")
    return day_rows(mean, method, seed, results, demand=(demand or DemandModel()).label(),
                    first=first)
