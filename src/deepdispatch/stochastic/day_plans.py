"""The stochastic stage's outputs (SPEC section 9): day plan files and per-day rows.

:func:`write_day_plans` writes ``results/stochastic/plans/...`` (the plan columns of SPEC
section 8 plus ``scenario``), :func:`read_day_plans` splits one by scenario,
:func:`replay_day_plans` replays each day's rows on that day, and :func:`day_rows` gives
the ``results/tables/stochastic.csv`` rows (:data:`STOCHASTIC_COLUMNS`) of a method's
results (:class:`~deepdispatch.stochastic.methods.DayResult`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from deepdispatch.instance import Instance
from deepdispatch.plans import (
    MONEY_COLUMNS,
    MONEY_DECIMALS,
    PLAN_COLUMNS,
    ReplayReport,
    plan_frame,
    replay_plans,
)

if TYPE_CHECKING:  # methods imports this module
    from deepdispatch.stochastic.methods import DayResult

__all__ = [
    "STOCHASTIC_COLUMNS",
    "day_plan_frame",
    "write_day_plans",
    "read_day_plans",
    "replay_day_plans",
    "day_rows",
]

STOCHASTIC_COLUMNS = ["case", "M", "N", "block", "method", "seed", "scenario", "profit",
                      "online_seconds", "status"]


def day_plan_frame(days: Sequence[Instance], results: Sequence[DayResult],
                   first: int = 0) -> pd.DataFrame:
    """All days' plans in one frame.

    Parameters
    ----------
    days : Sequence[Instance]
        The days' instances, indexed by a result's ``scenario``.
    results : Sequence[DayResult]
        The method's results.
    first : int
        The number of the first day (0 by default).

    Returns
    -------
    pandas.DataFrame
        ``scenario`` (``first`` + the day's position) then the plan columns of SPEC
        section 8; no rows (those columns) when there are no results.
    """
    frames = []
    for r in results:
        f = plan_frame(days[r.scenario], r.trajectory)
        f.insert(0, "scenario", int(first) + r.scenario)
        frames.append(f)
    if not frames:
        return pd.DataFrame(columns=["scenario", *PLAN_COLUMNS])
    return pd.concat(frames, ignore_index=True)


def write_day_plans(path: str | Path, days: Sequence[Instance], results: Sequence[DayResult],
                    first: int = 0) -> None:
    """Write the days' plans (money rounded to 1e-6 $ as :func:`deepdispatch.plans.write_plan`).

    Parameters
    ----------
    path : str or Path
        Where to write; parent folders are created.
    days : Sequence[Instance]
        The days' instances.
    results : Sequence[DayResult]
        The method's results.
    first : int
        The scenario number of the first day (0 by default).
    """
    df = day_plan_frame(days, results, first)
    for c in MONEY_COLUMNS:
        df[c] = df[c].round(MONEY_DECIMALS) + 0.0
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(path, index=False)


def _read_plan_file(path: str | Path) -> pd.DataFrame:
    df = pd.read_csv(path)
    if "scenario" not in df.columns:
        raise ValueError(f"{path}: column 'scenario' missing "
                         "(docs/spec.md section 9 stochastic plan)")
    return df


def read_day_plans(path: str | Path) -> dict[int, pd.DataFrame]:
    """A stochastic plan file split by scenario (each frame checked on replay).

    Parameters
    ----------
    path : str or Path
        The plan file.

    Returns
    -------
    dict[int, pandas.DataFrame]
        Each scenario's rows without the ``scenario`` column, keyed by scenario number.

    Raises
    ------
    ValueError
        When the file has no ``scenario`` column.
    """
    df = _read_plan_file(path)
    return {int(s): g.drop(columns="scenario").reset_index(drop=True)
            for s, g in df.groupby("scenario")}


def replay_day_plans(path: str | Path, days: Sequence[Instance],
                     first: int = 0) -> dict[int, ReplayReport]:
    """Replay every day's rows of a stochastic plan file on that day's instance (the file
    checked once, :func:`deepdispatch.plans.replay_plans`).

    Parameters
    ----------
    path : str or Path
        The plan file.
    days : Sequence[Instance]
        The days: scenario ``first + i`` is replayed on ``days[i]``.
    first : int
        The scenario number of ``days[0]`` (0 by default).

    Returns
    -------
    dict[int, ReplayReport]
        The reports, keyed by scenario number.

    Raises
    ------
    ValueError
        When the file has no ``scenario`` column.
    """
    df = _read_plan_file(path)
    if first:
        df["scenario"] = pd.to_numeric(df["scenario"], errors="coerce") - int(first)
    return {int(first) + s: r for s, r in replay_plans(days, df, "scenario", str(path)).items()}


def day_rows(mean: Instance, method: str, seed: int | None, results: Sequence[DayResult],
             demand: str = "poisson", first: int = 0) -> pd.DataFrame:
    """Rows of results/tables/stochastic.csv (SPEC section 9).

    Parameters
    ----------
    mean : Instance
        The case's mean instance (case, M, N, block).
    method : str
        The method.
    seed : int, optional
        The run's seed (empty when None).
    results : Sequence[DayResult]
        The method's results, one row each.
    demand : str
        The label of the days' demand model (:meth:`DemandModel.label`).
    first : int
        The scenario number of the first day (0 by default).

    Returns
    -------
    pandas.DataFrame
        The columns of :data:`STOCHASTIC_COLUMNS` plus ``max_step_seconds`` (the longest
        decision of the day), ``steps`` (T) and ``demand``.
    """
    rows = [{
        "case": mean.case, "M": mean.M, "N": mean.N, "block": mean.block, "method": method,
        "seed": seed, "scenario": int(first) + r.scenario, "profit": round(r.profit, 6),
        "online_seconds": round(r.online_seconds, 6), "status": r.status,
        "max_step_seconds": round(float(np.max(r.step_seconds)), 6),
        "steps": int(r.step_seconds.size), "demand": demand,
    } for r in results]
    df = pd.DataFrame(rows, columns=[*STOCHASTIC_COLUMNS, "max_step_seconds", "steps", "demand"])
    df["seed"] = df["seed"].astype("Int64")
    return df
