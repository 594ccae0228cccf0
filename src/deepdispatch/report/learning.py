"""The stage's question on the report's page: does learning beat re-optimisation?

The methods that learn (the stage's trained methods: a network, or a forecast learned from
realised profit) against the re-optimisers (``mpc``, ``mpc_saa``), on the same test days:

- :func:`training_frame`: one row per training run (method, seed, case, training seconds
  from the run's own record);
- :func:`learning_frame`: one row per method over the cases it ran on: the mean % of
  hindsight, the paired difference to MPC per case (its mean over cases, and the cases
  whose 95% interval lies above or below zero), the same to MPC-SAA on the cases both ran
  on, the mean decision time per step and the mean training seconds per case;
- :func:`learning_sweep_frame`: the same question under each demand model of the
  dispersion sweep: per learning method and demand model, its mean % of hindsight over
  the sweep's cases and its lead over MPC and MPC-SAA in points of % of hindsight (the
  mean over the cases both ran on of the per-case difference).

Every method that ran is kept in the frame, those that lose included. The page's section
stated from it: :func:`deepdispatch.report.stochastic_page.learning_section`.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from deepdispatch import registry
from deepdispatch.stochastic.summary import summary_frame

__all__ = ["REOPTIMISERS", "LEARNERS", "LEARNING_COLUMNS", "SWEEP_LEARNING_COLUMNS",
           "training_frame", "learning_frame", "learning_sweep_frame"]

# mpc, mpc_saa
REOPTIMISERS = registry.names("stochastic", family="online_optimiser", trained=False)
LEARNERS = registry.names("stochastic", trained=True)
LEARNING_COLUMNS = ["method", "cases", "pct_mean", "vs_mpc", "above_mpc", "below_mpc", "saa_cases",
                    "vs_saa", "above_saa", "below_saa", "step_ms", "train_seconds"]
SWEEP_LEARNING_COLUMNS = ["method", "demand", "dispersion", "cases", "pct_mean", "vs_mpc_points",
                          "vs_saa_points"]


def training_frame(records: Sequence[tuple[str, int, str, str | Path]]) -> pd.DataFrame:
    """(method, seed, case, train_seconds) of each training run.

    Parameters
    ----------
    records : Sequence[tuple[str, int, str, str or Path]]
        ``(method, seed, case, record file)`` per training run; the record is the run's JSON
        with its ``train_seconds``.

    Returns
    -------
    pandas.DataFrame
        Columns method, seed, case, train_seconds; one row per run.

    Raises
    ------
    ValueError
        Naming the file when its record has no ``train_seconds``.
    """
    rows = []
    for method, seed, case, path in records:
        record = json.loads(Path(path).read_text())
        if "train_seconds" not in record:
            raise ValueError(f"{path}: key 'train_seconds' missing (expected a training "
                             "run's record)")
        rows.append({"method": method, "seed": int(seed), "case": case,
                     "train_seconds": float(record["train_seconds"])})
    return pd.DataFrame(rows, columns=["method", "seed", "case", "train_seconds"])


def _paired(summary: pd.DataFrame, method: str, reference: str) -> tuple[int, float, int, int]:
    """(cases, mean over cases of the mean paired difference, cases above 0, below 0)."""
    g = summary[(summary["method"] == method) & (summary["case"] != "all")]
    col = f"diff_{reference}_mean"
    if g.empty or col not in g:
        return 0, float("nan"), 0, 0
    mean = pd.to_numeric(g[col], errors="coerce").to_numpy()
    half = pd.to_numeric(g[f"diff_{reference}_ci95"], errors="coerce").to_numpy()
    ok = np.isfinite(mean)
    both = ok & np.isfinite(half)
    return (int(ok.sum()), float(np.nanmean(mean)) if ok.any() else float("nan"),
            int((both & (mean - half > 0)).sum()), int((both & (mean + half < 0)).sum()))


def learning_frame(table: pd.DataFrame, training: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per re-optimiser and learning method in ``table``, in the registry's order.

    The columns are those of the module docstring (:data:`LEARNING_COLUMNS`).

    Parameters
    ----------
    table : pandas.DataFrame
        The stage's per-day rows, ``results/tables/stochastic.csv``.
    training : pandas.DataFrame, optional
        :func:`training_frame` (None: no training seconds).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`LEARNING_COLUMNS`; empty when no such method is in ``table``.
    """
    methods = [m for m in (*REOPTIMISERS, *LEARNERS) if m in set(table["method"])]
    if not methods:
        return pd.DataFrame(columns=LEARNING_COLUMNS)
    by_mpc = summary_frame(table, reference="mpc")
    saa = "mpc_saa"
    saa_cases = sorted(set(table.loc[table["method"] == saa, "case"]))
    by_saa = (summary_frame(table[table["case"].isin(saa_cases)], reference=saa)
              if saa_cases else None)
    rows = []
    for m in methods:
        g = by_mpc[(by_mpc["method"] == m) & (by_mpc["case"] != "all")]
        _, vs_mpc, above, below = _paired(by_mpc, m, "mpc")
        s_cases, vs_saa, s_above, s_below = (_paired(by_saa, m, saa)
                                             if by_saa is not None and m != saa
                                             else (0, float("nan"), 0, 0))
        secs = float("nan")
        if training is not None and len(training):
            t = training[training["method"] == m]
            secs = (float(t.groupby("case")["train_seconds"].mean().mean())
                    if len(t) else float("nan"))
        rows.append({
            "method": m, "cases": int(g["case"].nunique()),
            "pct_mean": float(pd.to_numeric(g["pct_hindsight_mean"], errors="coerce").mean()),
            "vs_mpc": vs_mpc if m != "mpc" else 0.0, "above_mpc": above, "below_mpc": below,
            "saa_cases": s_cases, "vs_saa": vs_saa, "above_saa": s_above, "below_saa": s_below,
            "step_ms": 1000 * float(pd.to_numeric(g["decision_seconds_mean"],
                                                  errors="coerce").mean()),
            "train_seconds": secs})
    return pd.DataFrame(rows, columns=LEARNING_COLUMNS)


def _lead(pct: pd.DataFrame, method: str, reference: str) -> float:
    """Mean over the cases both ran on of ``method``'s % of hindsight minus ``reference``'s."""
    if reference not in pct.columns or method not in pct.columns:
        return float("nan")
    both = pct[[method, reference]].dropna()
    return float((both[method] - both[reference]).mean()) if len(both) else float("nan")


def learning_sweep_frame(sweep: pd.DataFrame | None) -> pd.DataFrame:
    """One row per learning method and demand model of ``sweep``.

    From the least to the most dispersed demand; the columns are those of the module
    docstring (:data:`SWEEP_LEARNING_COLUMNS`).

    Parameters
    ----------
    sweep : pandas.DataFrame or None
        The stage's sweep table, :func:`deepdispatch.stochastic.summary.sweep_frame`.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`SWEEP_LEARNING_COLUMNS`; empty without a sweep or a learning method
        in it.
    """
    if sweep is None or sweep.empty or "pct_hindsight_mean" not in sweep.columns:
        return pd.DataFrame(columns=SWEEP_LEARNING_COLUMNS)
    s = sweep.assign(pct=pd.to_numeric(sweep["pct_hindsight_mean"], errors="coerce"),
                     case=sweep["case"].astype(str))
    dispersion = (pd.to_numeric(s["dispersion"], errors="coerce") if "dispersion" in s.columns
                  else pd.Series(np.inf, index=s.index))
    order = (s.assign(k=dispersion).drop_duplicates("demand")
             .sort_values("k", ascending=False, kind="stable")[["demand", "k"]])
    rows = []
    for method in [m for m in LEARNERS if m in set(s["method"])]:
        for demand, k in order.itertuples(index=False):
            g = s[s["demand"] == demand]
            pct = g.pivot_table(index="case", columns="method", values="pct", aggfunc="mean")
            if method not in pct.columns or pct[method].notna().sum() == 0:
                continue
            rows.append({"method": method, "demand": demand, "dispersion": float(k),
                         "cases": int(pct[method].notna().sum()),
                         "pct_mean": float(pct[method].mean()),
                         "vs_mpc_points": _lead(pct, method, "mpc"),
                         "vs_saa_points": _lead(pct, method, "mpc_saa")})
    return pd.DataFrame(rows, columns=SWEEP_LEARNING_COLUMNS)
