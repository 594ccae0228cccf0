"""Profit rows (SPEC section 8, ``results/tables/profit.csv``) and their collection.

Each run writes a one-row CSV with :func:`write_row`; the evaluate stage concatenates
them with :func:`collect_rows`. Columns beyond :data:`PROFIT_COLUMNS` are kept.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from deepdispatch.agents.profiles import PAPER_SUFFIX
from deepdispatch.config import parse_case

__all__ = ["PROFIT_COLUMNS", "study_method", "profit_row", "write_row",
           "collect_rows"]



def study_method(method: str) -> str:
    """The study's method that ``method`` reproduces.

    A ``*_paper`` method (the study's own recipe) is its base method
    (``ma_dqn_paper`` -> ``ma_dqn``); others are themselves.

    Parameters
    ----------
    method : str
        A method name.

    Returns
    -------
    str
        The base method's name.
    """
    return method[: -len(PAPER_SUFFIX)] if method.endswith(PAPER_SUFFIX) else method



PROFIT_COLUMNS = [
    "case", "M", "N", "block", "method", "seed", "profit",
    "train_seconds", "solve_seconds", "status",
]


def profit_row(
    case: str,
    method: str,
    profit: float,
    *,
    seed: int | None = None,
    train_seconds: float | None = None,
    solve_seconds: float | None = None,
    status: str = "ok",
    **extra: Any,
) -> dict[str, Any]:
    """One row of profit.csv.

    Parameters
    ----------
    case : str
        A grid id like ``M4_N5_HDB``; its M, N and block fill their columns.
    method : str
        The method that made the plan.
    profit : float
        The plan's profit; rounded to 6 decimals.
    seed : int, optional
        The run's seed.
    train_seconds : float, optional
        Training time.
    solve_seconds : float, optional
        Solving time.
    status : str, default "ok"
        The run's status.
    **extra : Any
        Further columns, kept after :data:`PROFIT_COLUMNS`.

    Returns
    -------
    dict[str, Any]
        The row, column name to value.
    """
    c = parse_case(case)
    row = {
        "case": case, "M": c.M, "N": c.N, "block": c.block, "method": method,
        "seed": seed, "profit": round(float(profit), 6),
        "train_seconds": train_seconds, "solve_seconds": solve_seconds, "status": status,
    }
    row.update(extra)
    return row


def write_row(path: str | Path, row: dict[str, Any]) -> None:
    """Write ``row`` as a one-row CSV, the file :func:`collect_rows` reads.

    Parameters
    ----------
    path : str or Path
        Where to write; parent folders are created.
    row : dict[str, Any]
        The row (:func:`profit_row`).
    """
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    pd.DataFrame([row]).to_csv(path, index=False)


def collect_rows(paths: list[str | Path]) -> pd.DataFrame:
    """Concatenate one-row CSVs into the profit table, ordered by case then method.

    Parameters
    ----------
    paths : list of str or Path
        The one-row CSVs (:func:`write_row`).

    Returns
    -------
    pandas.DataFrame
        The rows, :data:`PROFIT_COLUMNS` first then any others; sorted by M, N, block (the
        study's order HDB, MDB, LDB, then any other block alphabetically), method and seed.
        With no paths, an empty table of :data:`PROFIT_COLUMNS`.

    Raises
    ------
    ValueError
        When a row lacks a column of :data:`PROFIT_COLUMNS`.
    """
    if not paths:
        return pd.DataFrame(columns=PROFIT_COLUMNS)
    df = pd.concat([pd.read_csv(p) for p in paths], ignore_index=True)
    missing = [c for c in PROFIT_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"profit rows lack columns {missing}")
    extra = [c for c in df.columns if c not in PROFIT_COLUMNS]
    df = df[PROFIT_COLUMNS + extra]
    df["seed"] = df["seed"].astype("Int64")
    # study order of blocks (HDB, MDB, LDB), then any other block alphabetically
    rank = {"HDB": "0", "MDB": "1", "LDB": "2"}
    key = df["block"].map(lambda b: rank.get(b, "3" + str(b)))
    df = df.assign(_block=key).sort_values(["M", "N", "_block", "method", "seed"],
                                           ignore_index=True)
    return df.drop(columns="_block")
