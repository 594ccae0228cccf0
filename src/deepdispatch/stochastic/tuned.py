"""``mpc_tuned``: the rolling horizon of ``mpc`` with a forecast learned from realised profit.

``mpc`` plans the rest of the day against the mean demand. The mean is what a forecaster
would say, but not what a planner should plan against when passengers are whole, seats
are capped and requests are uncertain: flying an aircraft to a vertiport is worth the
passengers it will find there, and the plan's value of a route is a poor guide to that
under the mean. ``mpc_tuned`` plans against ``scale`` x the mean demand after step t
(:class:`~deepdispatch.stochastic.mpc.TunedMPCPolicy`; step t's realised requests as they
are) and learns the scale per case from the profit it realises: :func:`tune_forecast` plays
it on training days with every scale of a grid (the same days for every scale, one built
model) and keeps the scale that earned most on average, ties going to the scale nearest 1
(``mpc`` itself). A learned forecast layer inside the re-solve, in the way of
learning-based online optimisation (Jungel et al., INFORMS J. Computing 2024), with one
parameter.

The training days are the run seed's training-stream days, as ``ma_dqn_stoch``'s
(:func:`~deepdispatch.stochastic.trained.stochastic_days`), never a possible test day. A
run's record (``results/stochastic/train/mpc_tuned/seed{seed}/{case}/hyperparameters.json``)
holds the kept scale, the grid, every scale's mean profit on the training days and its
profit on each of them, the seed, the placement and the CPU seconds.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from deepdispatch.agents.common import RECORD_FILE
from deepdispatch.instance import Instance
from deepdispatch.optimize.resolve import FlowResolver
from deepdispatch.policy import run_online
from deepdispatch.stochastic.defaults import DEFAULTS
from deepdispatch.stochastic.mpc import ONE_FUTURE_FEASIBILITY_JUMP, TunedMPCPolicy
from deepdispatch.stochastic.scenario_files import scenario_instance
from deepdispatch.stochastic.scenarios import DemandModel
from deepdispatch.stochastic.trained import read_run_record, stochastic_days

__all__ = ["METHOD", "FORECAST_SCALES", "ForecastTuning", "TunedRun", "kept_scale",
           "tune_forecast", "train_forecast", "load_tuned"]

METHOD = "mpc_tuned"
FORECAST_SCALES = tuple(DEFAULTS[METHOD]["scales"])  # the grid (1.0 is mpc itself)


@dataclass(frozen=True)
class ForecastTuning:
    """What :func:`tune_forecast` found.

    Attributes
    ----------
    scale : float
        The kept scale.
    scales : tuple[float, ...]
        The grid.
    profits : tuple[float, ...]
        The mean profit of each scale on the training days.
    days : int
        The number of training days.
    seconds : float
        The tuning's CPU seconds.
    day_profits : tuple[tuple[float, ...], ...]
        Each scale's profit on each day (scales x days): what a smaller grid or fewer days
        would have kept can be read from it.
    """

    scale: float
    scales: tuple[float, ...]
    profits: tuple[float, ...]
    days: int
    seconds: float
    day_profits: tuple[tuple[float, ...], ...] = ()


@dataclass(frozen=True)
class TunedRun:
    """A trained ``mpc_tuned`` of one case.

    Attributes
    ----------
    scale : float
        The kept forecast scale.
    seed : int
        The run's seed.
    placement : numpy.ndarray
        (N,) the placement it was tuned from.
    record : dict[str, Any]
        The run's record (``hyperparameters.json``).
    """

    scale: float
    seed: int
    placement: np.ndarray
    record: dict[str, Any]


def kept_scale(scales: Sequence[float], profits: Sequence[float]) -> float:
    """The scale a tuning keeps: the highest mean profit (rounded to 1e-6 $), ties going
    to the scale nearest 1 (``mpc`` itself).

    Parameters
    ----------
    scales : Sequence[float]
        The grid.
    profits : Sequence[float]
        Each scale's mean profit, in the grid's order.

    Returns
    -------
    float
        The kept scale.
    """
    best = max(range(len(scales)), key=lambda i: (round(profits[i], 6), -abs(scales[i] - 1.0)))
    return scales[best]


def tune_forecast(mean: Instance, placement: np.ndarray, days: Sequence[Instance],
                  scales: Sequence[float] = FORECAST_SCALES, *,
                  time_limit_s: float = DEFAULTS["time_limit_s"],
                  threads: int = 1, seed: int = 0) -> ForecastTuning:
    """The scale of ``scales`` whose :class:`~deepdispatch.stochastic.mpc.TunedMPCPolicy`
    earns most on average over ``days``; ties go to the scale nearest 1 (:func:`kept_scale`).

    Every scale plays the same days on one built model.

    Parameters
    ----------
    mean : Instance
        The case's mean instance.
    placement : numpy.ndarray
        (N,) vertiport ids every day starts from.
    days : Sequence[Instance]
        Training-day instances.
    scales : Sequence[float]
        The grid (default :data:`FORECAST_SCALES`).
    time_limit_s : float
        HiGHS's limit per re-solve, in seconds.
    threads : int
        HiGHS's threads.
    seed : int
        HiGHS's seed.

    Returns
    -------
    ForecastTuning
        The kept scale, every scale's profits and the CPU seconds.

    Raises
    ------
    ValueError
        For an empty grid, a scale <= 0 or no days.
    RuntimeError
        When a training day's solve does not end ``ok``.
    """
    scales = tuple(float(s) for s in scales)
    if not scales or not days:
        raise ValueError(f"{METHOD} needs at least one scale and one training day")
    t0 = time.process_time()
    resolver = FlowResolver(mean, 1, time_limit_s=time_limit_s, threads=threads, seed=seed,
                            feasibility_jump=ONE_FUTURE_FEASIBILITY_JUMP)
    profits, day_profits = [], []
    for scale in scales:
        policy = TunedMPCPolicy(mean, scale, resolver=resolver)
        runs = [run_online(day, policy, placement) for day in days]
        bad = [r.status for r in runs if r.status != "ok"]
        if bad:
            raise RuntimeError(f"{METHOD} on {mean.case}: a training day's solve ended {bad[0]}")
        day_profits.append(tuple(round(float(r.profit), 6) for r in runs))
        profits.append(float(np.mean([r.profit for r in runs])))
    return ForecastTuning(kept_scale(scales, profits), scales, tuple(profits), len(days),
                          time.process_time() - t0,
                          tuple(day_profits))


def train_forecast(mean: Instance, seed: int, placement: np.ndarray,
                   out_dir: str | Path | None = None, *,
                   days: int = DEFAULTS[METHOD]["days"], scales: Sequence[float] = FORECAST_SCALES,
                   demand: DemandModel | None = None, scenario_seed: int = 0,
                   exclude: np.ndarray | None = None,
                   time_limit_s: float = DEFAULTS["time_limit_s"]) -> TunedRun:
    """Learn ``mpc_tuned``'s scale for the case of ``mean`` and run seed ``seed``.

    Parameters
    ----------
    mean : Instance
        The case's mean instance.
    seed : int
        The run's seed: which training days
        (:func:`~deepdispatch.stochastic.trained.stochastic_days`).
    placement : numpy.ndarray
        (N,) vertiport ids every day starts from.
    out_dir : str or Path, optional
        Where the record (``hyperparameters.json``) is written when given.
    days : int
        How many of the seed's training days are played.
    scales : Sequence[float]
        The grid (default :data:`FORECAST_SCALES`).
    demand : DemandModel, optional
        The days' demand model (None: the Poisson default).
    scenario_seed : int
        The seed of the days' streams.
    exclude : numpy.ndarray, optional
        The possible test days: no training day equals one of them.
    time_limit_s : float
        HiGHS's limit per re-solve, in seconds.

    Returns
    -------
    TunedRun
        The kept scale, the seed, the placement and the record.

    Raises
    ------
    ValueError
        When the placement does not fit the case, or as :func:`tune_forecast`.
    """
    demand = demand or DemandModel()
    placement = np.asarray(placement, dtype=np.int64)
    mean.check_placement(placement)
    train, _ = stochastic_days(mean, demand, scenario_seed, seed, days, exclude)
    tuning = tune_forecast(mean, placement,
                           [scenario_instance(mean, d, k) for k, d in enumerate(train)],
                           scales, time_limit_s=time_limit_s)
    record = {"method": METHOD, "case": mean.case, "seed": int(seed), "scale": tuning.scale,
              "tuning": asdict(tuning), "demand": asdict(demand),
              "scenario_seed": int(scenario_seed),
              "placement": placement.tolist(), "train_seconds": round(tuning.seconds, 3)}
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / RECORD_FILE).write_text(json.dumps(record, indent=1) + "\n")
    return TunedRun(tuning.scale, int(seed), placement.copy(), record)


def load_tuned(run_dir: str | Path, mean: Instance) -> TunedRun:
    """The ``mpc_tuned`` run in ``run_dir`` for the case of ``mean``.

    Parameters
    ----------
    run_dir : str or Path
        The run's directory (its ``hyperparameters.json``).
    mean : Instance
        The case's mean instance.

    Returns
    -------
    TunedRun
        The run.

    Raises
    ------
    ValueError
        Naming the file and the key when it is another method's or case's, lacks a key, or
        its scale is not > 0.
    """
    record, placement = read_run_record(run_dir, METHOD, mean, ("scale",))
    if not float(record["scale"]) > 0:
        raise ValueError(f"{Path(run_dir) / RECORD_FILE}: key 'scale' must be > 0, got "
                         f"{record['scale']}")
    return TunedRun(float(record["scale"]), int(record["seed"]), placement, record)
