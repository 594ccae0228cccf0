"""Where each method stands under uncertain demand, in numbers: the stochastic stage's
tables read and checked, and the statistics its page and README block state.

- :func:`read_summary` / :func:`read_sweep`: ``results/tables/stochastic_summary.csv`` and
  ``results/tables/stochastic_sweep.csv`` (:func:`deepdispatch.stochastic.summary.summary_frame`
  and :func:`~deepdispatch.stochastic.summary.sweep_frame`), their columns checked;
- :func:`method_stats`: one row per method, over the cases it ran on: its mean % of
  hindsight (the ``all`` rows: the mean over cases of each case's mean of ratios), its
  range over cases, its mean paired difference to MPC and on how many cases that
  difference's 95% interval lies above zero, below zero or contains zero, its decision
  time per step;
- :func:`target_verdicts`: the stage's two targets (``ma_dqn_stoch`` ahead of ``opt_plan``
  on every case, ahead of ``mpc`` on average), each ``holds`` / ``does not hold`` /
  ``cannot be judged`` with the numbers behind it;
- :func:`precision_stats`: per method, how many cases have their mean % of hindsight within
  :data:`CI_TARGET_POINTS` (95%), the widest interval, and the test days that case would
  need for the target at the same day-to-day spread.

Nothing is recomputed from the per-day rows and nothing is typed in: every number comes
from the summary (and the sweep) as the stage wrote them. Methods absent from the summary
are left out. The page and the README block: :mod:`deepdispatch.report.stochastic_page`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from deepdispatch import registry
from deepdispatch.report.stochastic_format import finite, money, pct, plural
from deepdispatch.stochastic.defaults import DEFAULTS

__all__ = [
    "REFERENCE",
    "TARGET",
    "PLAN",
    "HINDSIGHT",
    "SUMMARY_COLUMNS",
    "OPTIONAL_COLUMNS",
    "SWEEP_COLUMNS",
    "STATS_COLUMNS",
    "PRECISION_COLUMNS",
    "HOLDS",
    "FAILS",
    "UNKNOWN",
    "CI_TARGET_POINTS",
    "read_summary",
    "read_sweep",
    "ordered",
    "per_case",
    "case_means",
    "method_stats",
    "target_verdicts",
    "precision_stats",
]

REFERENCE = "mpc"  # the summary's paired differences are to this method (diff_mpc_*)
TARGET = "ma_dqn_stoch"  # the stage's method under test
PLAN = "opt_plan"  # the deterministic optimum's plan, followed blindly
HINDSIGHT = "hindsight"
# Columns the page cannot do without; the others are NaN where the summary lacks them
# (summary_frame writes no pct_hindsight_* without hindsight rows, no diff_mpc_* without mpc).
SUMMARY_COLUMNS = ["case", "M", "N", "block", "method", "days"]
OPTIONAL_COLUMNS = [
    "seeds",
    "profit_mean",
    "pct_hindsight_mean",
    "pct_hindsight_ci95",
    "days_hindsight_zero",
    f"diff_{REFERENCE}_mean",
    f"diff_{REFERENCE}_ci95",
    "decision_seconds_mean",
    "decision_seconds_max",
    "not_ok",
    "cases",
]
SWEEP_COLUMNS = [
    "case",
    "method",
    "demand",
]  # an empty sweep (none configured) has only these and a few more
HOLDS, FAILS, UNKNOWN = "holds", "does not hold", "cannot be judged"
# enough test days that every method's 95% interval of its mean % of hindsight on
# a case is within this many percentage points (the stage's stochastic.precision.halfwidth,
# which sets the days by Stein's two-stage rule)
CI_TARGET_POINTS = float(DEFAULTS["precision"]["halfwidth"])
STATS_COLUMNS = [
    "method",
    "cases",
    "days",
    "seeds",
    "pct_mean",
    "pct_min",
    "case_min",
    "pct_max",
    "case_max",
    "diff_mean",
    "above",
    "below",
    "contains",
    "no_interval",
    "seconds_mean",
    "seconds_max",
    "not_ok",
]
PRECISION_COLUMNS = ["method", "cases", "within", "half_max", "case_max", "days", "days_needed"]


# --- reading and checking --------------------------------------------------------------------
def _check_columns(frame: pd.DataFrame, required: Iterable[str], source: str) -> None:
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise ValueError(
            f"{source} lacks column(s) {missing}; expected the columns written by "
            "deepdispatch.stochastic.summary (summary_frame / sweep_frame)"
        )


def read_summary(path: str | Path) -> pd.DataFrame:
    """Read ``results/tables/stochastic_summary.csv``, its columns checked.

    Parameters
    ----------
    path : str or Path
        The summary CSV.

    Returns
    -------
    pandas.DataFrame
        The summary as written.

    Raises
    ------
    ValueError
        Naming the file and the columns of :data:`SUMMARY_COLUMNS` it lacks.
    """
    frame = pd.read_csv(path)
    _check_columns(frame, SUMMARY_COLUMNS, str(path))
    return frame


def read_sweep(path: str | Path) -> pd.DataFrame:
    """Read ``results/tables/stochastic_sweep.csv`` (header only when no sweep is configured).

    Parameters
    ----------
    path : str or Path
        The sweep CSV.

    Returns
    -------
    pandas.DataFrame
        The sweep as written (no rows when none is configured).

    Raises
    ------
    ValueError
        Naming the file and the columns it lacks (:data:`SWEEP_COLUMNS`, and
        pct_hindsight_mean when it has rows).
    """
    frame = pd.read_csv(path)
    required = SWEEP_COLUMNS + (["pct_hindsight_mean"] if len(frame) else [])
    _check_columns(frame, required, str(path))
    return frame


def ordered(methods: Iterable[str]) -> list[str]:
    """Distinct methods in the registry's order (unregistered ones after, by name).

    Parameters
    ----------
    methods : Iterable[str]
        The methods, repeats allowed.

    Returns
    -------
    list[str]
        Each method once.
    """
    return sorted(dict.fromkeys(methods), key=registry.rank)


def per_case(summary: pd.DataFrame) -> pd.DataFrame:
    """The per-case rows (not ``all``), every optional column present (NaN if absent).

    Parameters
    ----------
    summary : pandas.DataFrame
        The stage's summary (:func:`read_summary`).

    Returns
    -------
    pandas.DataFrame
        The rows with the columns of :data:`OPTIONAL_COLUMNS` added where missing; case as
        text, M, N and days as numbers.

    Raises
    ------
    ValueError
        When the summary lacks a column of :data:`SUMMARY_COLUMNS`.
    """
    _check_columns(summary, SUMMARY_COLUMNS, "stochastic summary")
    f = summary[summary["case"].astype(str) != "all"].copy()
    for c in OPTIONAL_COLUMNS:
        if c not in f.columns:
            f[c] = np.nan
    f["case"] = f["case"].astype(str)
    for c in ("M", "N", "days"):
        f[c] = pd.to_numeric(f[c], errors="coerce")
    return f.reset_index(drop=True)


def case_means(
    f: pd.DataFrame, method: str, cases: Iterable[str], col: str = "pct_hindsight_mean"
) -> float:
    """Mean over ``cases`` of a method's per-case ``col``.

    Parameters
    ----------
    f : pandas.DataFrame
        :func:`per_case`.
    method : str
        The method.
    cases : Iterable[str]
        The cases to average over.
    col : str, default "pct_hindsight_mean"
        The column.

    Returns
    -------
    float
        The mean; NaN when no case has a value.
    """
    g = f[(f["method"] == method) & f["case"].isin(list(cases))]
    v = pd.to_numeric(g[col], errors="coerce")
    return float(v.mean()) if v.notna().any() else float("nan")


# --- the numbers -----------------------------------------------------------------------------
def _overall(a: pd.Series | None, g: pd.DataFrame, col: str, how: str = "mean") -> float:
    """A method's ``col`` over its cases: its ``all`` row's value ``a`` where the summary has
    it, else the ``how`` (mean or max) of its per-case rows ``g``."""
    if a is not None and col in a.index and finite(a[col]):
        return float(a[col])
    v = pd.to_numeric(g[col], errors="coerce")
    return float(getattr(v, how)()) if v.notna().any() else float("nan")


def _method_row(m: str, g: pd.DataFrame, a: pd.Series | None) -> dict[str, Any]:
    """The row of :func:`method_stats` of method ``m`` from its per-case rows ``g`` and its
    ``all`` row ``a`` (None where the summary has none)."""
    pct_case = pd.to_numeric(g["pct_hindsight_mean"], errors="coerce")
    has_pct = pct_case.notna().any()
    mean = pd.to_numeric(g[f"diff_{REFERENCE}_mean"], errors="coerce").to_numpy()
    half = pd.to_numeric(g[f"diff_{REFERENCE}_ci95"], errors="coerce").to_numpy()
    ok = np.isfinite(mean) & np.isfinite(half)
    lowest = int(np.nanargmin(pct_case.to_numpy())) if has_pct else None
    highest = int(np.nanargmax(pct_case.to_numpy())) if has_pct else None
    return {
        "method": m,
        "cases": int(g["case"].nunique()),
        "days": int(g["days"].max()) if g["days"].notna().any() else 0,
        "seeds": int(pd.to_numeric(g["seeds"], errors="coerce").fillna(0).max()),
        "pct_mean": _overall(a, g, "pct_hindsight_mean"),
        "pct_min": float(pct_case.min()) if has_pct else np.nan,
        "case_min": g["case"].iloc[lowest] if has_pct else None,
        "pct_max": float(pct_case.max()) if has_pct else np.nan,
        "case_max": g["case"].iloc[highest] if has_pct else None,
        "diff_mean": _overall(a, g, f"diff_{REFERENCE}_mean"),
        "above": int((ok & (mean - half > 0)).sum()),
        "below": int((ok & (mean + half < 0)).sum()),
        "contains": int((ok & (mean - half <= 0) & (mean + half >= 0)).sum()),
        "no_interval": int((np.isfinite(mean) & ~np.isfinite(half)).sum()),
        "seconds_mean": _overall(a, g, "decision_seconds_mean"),
        "seconds_max": _overall(a, g, "decision_seconds_max", "max"),
        "not_ok": int(pd.to_numeric(g["not_ok"], errors="coerce").fillna(0).sum()),
    }


def method_stats(summary: pd.DataFrame) -> pd.DataFrame:
    """One row per method (the stage's order), over the cases it ran on.

    Parameters
    ----------
    summary : pandas.DataFrame
        The stage's summary (:func:`read_summary`).

    Returns
    -------
    pandas.DataFrame
        Columns (:data:`STATS_COLUMNS`): method; cases; days (test days per case, the
        largest); seeds (the most of any case); pct_mean (the ``all`` row's
        pct_hindsight_mean: the mean over cases of each case's mean over days of
        100 x profit / the day's hindsight profit; recomputed the same way where the summary
        has no ``all`` row), pct_min / case_min and pct_max / case_max (the range of the
        per-case means over cases); diff_mean (the mean over cases of the mean paired
        difference to MPC, $/day); above / below / contains: the cases on which that
        difference's 95% interval lies above zero, below zero, or contains zero; no_interval:
        cases with no interval (a single day); seconds_mean (mean over cases of the mean
        decision time per step) and seconds_max (the longest single step); not_ok (runs with
        a status other than ok/optimal).
    """
    f = per_case(summary)
    allrows = (
        summary[summary["case"].astype(str) == "all"].drop_duplicates("method").set_index("method")
    )
    rows = [
        _method_row(m, f[f["method"] == m], allrows.loc[m] if m in allrows.index else None)
        for m in ordered(f["method"])
    ]
    return pd.DataFrame(rows, columns=STATS_COLUMNS)


# --- the targets -----------------------------------------------------------------------------
def _missing_rows(head: str, absent: list[str]) -> dict[str, Any]:
    """The verdict of a target whose methods ``absent`` the summary lacks."""
    return {"verdict": UNKNOWN, "text": f"{head}: {UNKNOWN}; the summary has no rows of "
            + " and ".join(registry.label(m) for m in absent) + "."}


def _plan_verdict(f: pd.DataFrame) -> dict[str, Any]:
    """``ma_dqn_stoch``'s mean profit above ``opt_plan``'s on every case both ran on
    (``f``: :func:`per_case`)."""
    head = f"{registry.label(TARGET)} ahead of {registry.label(PLAN)} on every case"
    absent = [m for m in (TARGET, PLAN) if m not in set(f["method"])]
    if absent:
        return _missing_rows(head, absent)
    t = f[f["method"] == TARGET].set_index("case")["profit_mean"]
    p = f[f["method"] == PLAN].set_index("case")["profit_mean"]
    common = [c for c in t.index if c in p.index and finite(t[c]) and finite(p[c])]
    if not common:
        return {"verdict": UNKNOWN,
                "text": f"{head}: {UNKNOWN}; no case has the mean profit of both."}
    margin = pd.Series({c: float(t[c]) - float(p[c]) for c in common})
    behind = margin[margin <= 0]
    k, n_stage = len(common), int(f["case"].nunique())
    scope = (f"{k} of the {n_stage} cases (those on which both ran)" if k < n_stage
             else f"all {k} cases")
    worst = margin.idxmin()
    plan = registry.label(PLAN)
    if behind.empty:
        text = (
            f"{head}: {HOLDS}. Its mean profit is above {plan}'s on {scope}; mean margin "
            f"{money(margin.mean())} $/day, smallest {money(margin[worst])} $/day ({worst})."
        )
    else:
        listed = ", ".join(f"{c} ({money(v)} $/day)" for c, v in behind.sort_values().items())
        text = (
            f"{head}: {FAILS}. Its mean profit is above {plan}'s on {k - len(behind)} of "
            f"{k} cases and not on {len(behind)}: {listed}; mean margin over the {k} cases "
            f"{money(margin.mean())} $/day."
        )
    return {"verdict": FAILS if len(behind) else HOLDS, "text": text,
            "ahead": k - len(behind), "cases": k, "margin_mean": float(margin.mean())}


def _mpc_verdict(f: pd.DataFrame, stats: pd.DataFrame) -> dict[str, Any]:
    """``ma_dqn_stoch``'s mean paired difference to ``mpc`` over its cases above zero
    (``f``: :func:`per_case`, ``stats``: :func:`method_stats` indexed by method)."""
    reference = registry.label(REFERENCE)
    head = f"{registry.label(TARGET)} ahead of {reference} on average"
    absent = [m for m in (TARGET, REFERENCE) if m not in set(f["method"])]
    if absent:
        return _missing_rows(head, absent)
    if not finite(stats.loc[TARGET, "diff_mean"]):
        return {"verdict": UNKNOWN,
                "text": f"{head}: {UNKNOWN}; the summary has no paired difference "
                f"to {reference} (column diff_{REFERENCE}_mean)."}
    s = stats.loc[TARGET]
    cases = list(f.loc[f["method"] == TARGET, "case"].unique())
    d = float(s["diff_mean"])
    verdict = HOLDS if d > 0 else FAILS
    text = (
        f"{head}: {verdict}. Mean paired difference to {reference} over its "
        f"{plural(len(cases), 'case')}: {money(d)} $/day; its 95% interval lies above zero "
        f"on {int(s['above'])}, below zero on {int(s['below'])} and contains zero on "
        f"{int(s['contains'])}. "
        f"% of hindsight on the same cases: {pct(case_means(f, TARGET, cases))}% against "
        f"{reference}'s {pct(case_means(f, REFERENCE, cases))}%."
    )
    return {"verdict": verdict, "text": text, "diff_mean": d}


def target_verdicts(summary: pd.DataFrame) -> dict[str, dict[str, Any]]:
    """The stage's targets, each with its verdict and the sentence that says why.

    ``plan``: ``ma_dqn_stoch``'s mean profit above ``opt_plan``'s on every case on which
    both ran (on the same test days, so the difference of the means is the mean paired
    difference). ``mpc``: ``ma_dqn_stoch``'s mean paired difference to ``mpc`` over its
    cases (the ``all`` row's diff_mpc_mean) above zero.

    Parameters
    ----------
    summary : pandas.DataFrame
        The stage's summary (:func:`read_summary`).

    Returns
    -------
    dict[str, dict[str, Any]]
        ``plan`` and ``mpc`` -> ``{"verdict": holds | does not hold | cannot be judged,
        "text": the sentence that says why, with the numbers}`` (and the numbers themselves
        where the target could be judged).
    """
    f = per_case(summary)
    stats = method_stats(summary).set_index("method")
    return {"plan": _plan_verdict(f), "mpc": _mpc_verdict(f, stats)}


# --- the precision ---------------------------------------------------------------------------
def precision_stats(summary: pd.DataFrame, target: float = CI_TARGET_POINTS) -> pd.DataFrame:
    """One row per method with an interval (hindsight, always 100%, has none).

    Parameters
    ----------
    summary : pandas.DataFrame
        The stage's summary (:func:`read_summary`).
    target : float, default CI_TARGET_POINTS
        The 95% half-width aimed at, in points of % of hindsight.

    Returns
    -------
    pandas.DataFrame
        Columns (:data:`PRECISION_COLUMNS`): cases (with a 95% half-width of the mean % of
        hindsight), within (those whose half-width is at most ``target`` points), half_max /
        case_max (the widest and its case), days (that case's test days) and days_needed:
        the days that case would need for ``target`` at the same day-to-day spread,
        ceil(days x (half_max / target)^2) (the usual projection from a pilot sample; the t
        quantile's small change with the days is ignored), or its own days when it is within
        ``target`` already.
    """
    f = per_case(summary)
    rows = []
    for m in ordered(f["method"]):
        if m == HINDSIGHT:
            continue
        g = f[f["method"] == m]
        half = pd.to_numeric(g["pct_hindsight_ci95"], errors="coerce")
        ok = half.notna().to_numpy()
        if not ok.any():
            continue
        g, half = g[ok], half[ok]
        i = int(np.argmax(half.to_numpy()))
        h, days = float(half.iloc[i]), int(g["days"].iloc[i])
        rows.append({"method": m, "cases": int(ok.sum()), "within": int((half <= target).sum()),
                     "half_max": h, "case_max": g["case"].iloc[i], "days": days,
                     "days_needed": max(days, math.ceil(days * (h / target) ** 2 - 1e-9))})
    return pd.DataFrame(rows, columns=PRECISION_COLUMNS)
