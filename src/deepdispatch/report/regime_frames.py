"""The study regime's numbers: the two instance sets' gaps side by side, and the fit.

The two instance sets are our inputs ("default") and the study regime ("implied"): the
study regime's instances have demand multipliers, a route-length factor and electricity
prices fitted so that our exact optimum (OPT) matches the study's published OPT profits.
The same methods run on both sets; the frames here compare them:

- :func:`regime_gaps`: one method's optimality gap per case, the study's published gap
  beside ours on each instance set;
- :func:`regime_gap_summary`: mean (with its 95% bootstrap interval) and max gap per
  method and instance set;
- :func:`regime_parameters`: the parameters the fit implies, one row each;
- :func:`fit_residuals`, :func:`within_tolerance`, :func:`mean_abs_error`: the fit's
  residuals per case, in the study's order;
- :func:`value_text`, :func:`signed`: a parameter's value and a relative error as text, the
  same in the tables, figures and page.

Inputs are the profit tables (SPEC section 8) of both sets, the study's figures
(:func:`deepdispatch.evaluate.load_study`) and the fit's residuals CSV and parameters
JSON (results/inputs/study_regime/). Gaps come from :func:`deepdispatch.evaluate.gap_table`
and :func:`deepdispatch.evaluate.run_gaps`; nothing is recomputed here. The tables, figures
and page built from these frames are in :mod:`.regime_tables`, :mod:`.regime_figures` and
:mod:`.regime_page`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from typing import Any

import numpy as np
import pandas as pd

from deepdispatch.evaluate import (
    StudyFigures,
    gap_summary,
    gap_table,
    mean_ci,
    run_gaps,
    sort_cases,
    study_values,
)
from deepdispatch.registry import block_rank
from deepdispatch.report.render import DASH, fmt_number

__all__ = [
    "CASE_KEYS",
    "REGIMES",
    "REGIME_LABELS",
    "STUDY_GAP_TABLES",
    "KIND_LABELS",
    "REGIME_GAP_COLUMNS",
    "SUMMARY_COLUMNS",
    "PARAMETER_COLUMNS",
    "study_order",
    "regime_gaps",
    "regime_gap_summary",
    "regime_parameters",
    "group_label",
    "value_text",
    "signed",
    "fit_residuals",
    "within_tolerance",
    "mean_abs_error",
]

CASE_KEYS = ["case", "M", "N", "block"]
# regime key -> label; "default": our inputs (results/tables/profit.csv), "implied": the
# study regime (results/tables/study_regime/profit.csv).
REGIMES = ("study", "default", "implied")
REGIME_LABELS = {
    "study": "study (published)",
    "default": "ours, our demand",
    "implied": "ours, implied demand",
}
# The study's table of a method's gaps where its key is not gap_{method} (SA-DQN's gaps
# are published for M = 3, N = 5 only, in Table 7).
STUDY_GAP_TABLES = {"sa_dqn": "gap_m3_n5"}
KIND_LABELS = {"demand": "demand multiplier", "length": "route length", "range": "aircraft range",
               "price": "implied price"}  # fmt: skip


def study_order(df: pd.DataFrame) -> pd.DataFrame:
    """Rows in the study's reading order: M, then block (HDB, MDB, LDB), then N.

    :func:`deepdispatch.evaluate.sort_cases` orders by M, N, block; a stable sort by
    (M, block) on top of it gives the study's order, N ascending within each block.

    Parameters
    ----------
    df : pandas.DataFrame
        Rows with M, N and block columns.

    Returns
    -------
    pandas.DataFrame
        The rows in that order, with a fresh index.
    """
    if df.empty:
        return df.reset_index(drop=True)
    out = sort_cases(df)
    key = out["block"].map(lambda b: "{}{}".format(*block_rank(b)))
    return (
        out.assign(_block=key)
        .sort_values(["M", "_block"], kind="stable")
        .drop(columns="_block")
        .reset_index(drop=True)
    )


# --- gaps ----------------------------------------------------------------------------------------
REGIME_GAP_COLUMNS = [
    "method",
    *CASE_KEYS,
    "study_gap",
    "default_gap",
    "default_gap_std",
    "default_runs",
    "implied_gap",
    "implied_gap_std",
    "implied_runs",
]


def regime_gaps(
    default_profit: pd.DataFrame,
    regime_profit: pd.DataFrame,
    study: StudyFigures | None,
    method: str,
) -> pd.DataFrame:
    """One method's gap per case on both instance sets, the study's beside.

    Parameters
    ----------
    default_profit : pandas.DataFrame
        The profit rows of our inputs (results/tables/profit.csv).
    regime_profit : pandas.DataFrame
        The profit rows of the study regime (results/tables/study_regime/profit.csv).
    study : StudyFigures or None
        The study's figures, for its published gaps.
    method : str
        The method.

    Returns
    -------
    pandas.DataFrame
        One row per case on which the method has a gap in at least one set (from
        :func:`deepdispatch.evaluate.gap_table`: a case needs an OPT row), in the study's
        order. Columns (:data:`REGIME_GAP_COLUMNS`): method, case, M, N, block, study_gap
        (the study's published gap, %), default_gap / implied_gap (mean over seeds, %), their
        sample std over seeds (``*_gap_std``, NaN for one run) and run counts (``*_runs``);
        NaN where the method did not run in that set.
    """
    parts = {}
    for regime, profit in (("default", default_profit), ("implied", regime_profit)):
        g = gap_table(profit)
        parts[regime] = g[g["method"] == method].set_index("case")
    cases = pd.concat([p[CASE_KEYS[1:]] for p in parts.values()])
    cases = cases[~cases.index.duplicated()].reset_index()
    if cases.empty:
        return pd.DataFrame(columns=REGIME_GAP_COLUMNS)
    out = study_order(cases)
    sv = study_values(study, "gap", method)
    pub = sv.set_index("case")["value"] if sv is not None else pd.Series(dtype=float)
    out["study_gap"] = out["case"].map(pub).astype(float)
    for regime, g in parts.items():
        out[f"{regime}_gap"] = out["case"].map(g["gap_percent_mean"]).astype(float)
        out[f"{regime}_gap_std"] = out["case"].map(g["gap_percent_std"]).astype(float)
        out[f"{regime}_runs"] = out["case"].map(g["n_runs"]).astype("Int64")
    out.insert(0, "method", method)
    return out[REGIME_GAP_COLUMNS]


SUMMARY_COLUMNS = [
    "method",
    "regime",
    "cases",
    "runs",
    "gap_percent_mean",
    "gap_percent_ci_low",
    "gap_percent_ci_high",
    "gap_percent_max",
    "case_max",
]


def _summary_row(*values: Any) -> dict[str, Any]:
    """One row of :func:`regime_gap_summary`, the values in :data:`SUMMARY_COLUMNS` order."""
    return dict(zip(SUMMARY_COLUMNS, values, strict=True))


def _study_summary_row(method: str, ours: pd.DataFrame) -> dict[str, Any]:
    """The study's published gaps of ``method`` over the cases of ``ours``
    (:func:`regime_gaps`)."""
    pub = ours.dropna(subset=["study_gap"])
    lo, hi = mean_ci(pub["study_gap"])
    imax = pub["study_gap"].idxmax() if len(pub) else None
    return _summary_row(
        method,
        "study",
        len(pub),
        len(pub),
        float(pub["study_gap"].mean()) if len(pub) else np.nan,
        lo,
        hi,
        float(pub.loc[imax, "study_gap"]) if imax is not None else np.nan,
        pub.loc[imax, "case"] if imax is not None else None,
    )


def regime_gap_summary(
    default_profit: pd.DataFrame,
    regime_profit: pd.DataFrame,
    study: StudyFigures | None,
    methods: Iterable[str],
) -> pd.DataFrame:
    """Mean, 95% interval and max of the gap per method and regime.

    Default and implied: :func:`deepdispatch.evaluate.gap_summary` of each set's profit
    rows, over the cases the method ran on in that set. Study: its published per-case
    gaps (single runs) over the cases on which the method ran in at least one set, so
    that a reduced grid is compared with the study's figures of the same cases; NaN (and
    0 cases) where it published none.

    Parameters
    ----------
    default_profit : pandas.DataFrame
        The profit rows of our inputs (results/tables/profit.csv).
    regime_profit : pandas.DataFrame
        The profit rows of the study regime (results/tables/study_regime/profit.csv).
    study : StudyFigures or None
        The study's figures, for its published gaps.
    methods : Iterable[str]
        The methods, in the order of the rows.

    Returns
    -------
    pandas.DataFrame
        One row per (method, regime), regime in ``study`` / ``default`` / ``implied``.
        Columns (:data:`SUMMARY_COLUMNS`): method, regime, cases, runs, gap_percent_mean
        (mean over cases of the per-case mean gap), gap_percent_ci_low / _high (percentile
        bootstrap interval of the mean gap over the (case, seed) runs,
        :func:`deepdispatch.evaluate.mean_ci`), gap_percent_max (the largest per-case mean
        gap) and case_max.
    """
    summaries = {}
    for regime, profit in (("default", default_profit), ("implied", regime_profit)):
        gaps = gap_table(profit)
        summaries[regime] = gap_summary(gaps, runs=run_gaps(profit)).set_index("method")
    rows: list[dict[str, Any]] = []
    for method in methods:
        ours = regime_gaps(default_profit, regime_profit, study, method)
        rows.append(_study_summary_row(method, ours))
        for regime in ("default", "implied"):
            s = summaries[regime]
            if method in s.index and s.loc[method, "cases"] > 0:
                r = s.loc[method]
                rows.append(_summary_row(
                    method, regime, int(r["cases"]), int(r["runs"]),
                    float(r["gap_percent_mean"]), float(r["gap_percent_ci_low"]),
                    float(r["gap_percent_ci_high"]), float(r["gap_percent_max"]), r["case_max"],
                ))  # fmt: skip
            else:
                rows.append(_summary_row(method, regime, 0, 0, *[np.nan] * 4, None))
    return pd.DataFrame(rows, columns=SUMMARY_COLUMNS)


# --- the fit -------------------------------------------------------------------------------------
PARAMETER_COLUMNS = ["kind", "parameter", "block", "group", "supplier", "period", "value", "unit"]


def group_label(group: str, base_size: int | None) -> str:
    """A demand group as read: ``base`` (routes among the first vertiports) or ``v{k}``.

    Parameters
    ----------
    group : str
        The group's key in the fit (``base`` or ``v{k}``).
    base_size : int or None
        How many vertiports the base group's routes are among; None: not said.

    Returns
    -------
    str
        E.g. ``base (routes among vertiports 1-3)`` or ``v4 (routes touching vertiport 4)``;
        any other key as it is.
    """
    if group == "base":
        return f"base (routes among vertiports 1-{base_size})" if base_size else "base"
    m = re.fullmatch(r"v(\d+)", str(group))
    return f"{group} (routes touching vertiport {m.group(1)})" if m else str(group)


def _parameter(kind: str, parameter: str, value: Any, unit: str, **where: Any) -> dict[str, Any]:
    """One row of :func:`regime_parameters`; ``where``: its block, group, supplier, period."""
    row = {"kind": KIND_LABELS[kind], "parameter": parameter, "value": float(value), "unit": unit}
    return {c: row.get(c, where.get(c)) for c in PARAMETER_COLUMNS}


def regime_parameters(fit: dict[str, Any]) -> pd.DataFrame:
    """The fit's parameters, one row per parameter (columns :data:`PARAMETER_COLUMNS`).

    Parameters
    ----------
    fit : dict[str, Any]
        The fit's parameters JSON (results/inputs/study_regime/).

    Returns
    -------
    pandas.DataFrame
        kind: ``demand multiplier`` (per block and group), ``route length`` (the factor of
        every route length), ``aircraft range`` (the range factor at the same battery) or
        ``implied price`` (per period of the supplier whose prices the fit implies).
    """
    p = fit.get("parameters", {}) or {}
    demand = p.get("demand", {}) or {}
    blocks = [b for b in fit.get("blocks") or [] if b in demand] + sorted(
        (b for b in demand if b not in (fit.get("blocks") or [])), key=block_rank
    )
    base_size = fit.get("base_size")
    rows = []
    for b in blocks:
        groups = [g for g in fit.get("groups") or [] if g in demand[b]]
        groups += [g for g in demand[b] if g not in groups]
        for g in groups:
            rows.append(_parameter("demand", f"{b}, {group_label(g, base_size)}", demand[b][g],
                                   "\u00d7 our demand", block=b, group=g))  # fmt: skip
    if p.get("route_length_factor") is not None:
        rows.append(_parameter("length", "route-length factor", p["route_length_factor"],
                               "\u00d7 geodesic length"))  # fmt: skip
    if p.get("range_factor") is not None:
        rows.append(_parameter("range", "range factor (same battery)", p["range_factor"],
                               "\u00d7 configured range"))  # fmt: skip
    supplier = p.get("price_supplier")
    for period, v in (p.get("prices") or {}).items():
        rows.append(_parameter("price", f"{supplier}, {period}", v, "$/kWh",
                               supplier=supplier, period=period))  # fmt: skip
    return pd.DataFrame(rows, columns=PARAMETER_COLUMNS)


def value_text(r: Any) -> str:
    """A parameter's value as text: a price to 4 decimals, the rest to 3.

    Parameters
    ----------
    r : Any
        A row of :func:`regime_parameters` (with ``value`` and ``kind``).

    Returns
    -------
    str
        The value as text.
    """
    return fmt_number(r.value, 4 if r.kind == KIND_LABELS["price"] else 3)


def signed(x: Any, digits: int = 2, scale: float = 1.0) -> str:
    """A signed number (``+1.23``) of ``x * scale``, or a dash.

    Parameters
    ----------
    x : Any
        The number; anything not a finite number gives the dash.
    digits : int, default 2
        Decimals.
    scale : float, default 1.0
        Factor applied first (100: a fraction as percent).

    Returns
    -------
    str
        The signed number, or :data:`deepdispatch.report.render.DASH`.
    """
    try:
        v = float(x) * scale
    except (TypeError, ValueError):
        return DASH
    return f"{v:+.{digits}f}" if math.isfinite(v) else DASH


def fit_residuals(residuals: pd.DataFrame) -> pd.DataFrame:
    """A copy of the fit's residuals in the study's order.

    Parameters
    ----------
    residuals : pandas.DataFrame
        The fit's residuals CSV: case, M, N, block, study_opt, default_opt, implied_opt,
        default_rel_error, implied_rel_error (as fractions), within_tolerance.

    Returns
    -------
    pandas.DataFrame
        The copy, in the study's order (:func:`study_order`).
    """
    return study_order(residuals.copy()) if len(residuals) else residuals.copy()


def _as_bool(x: Any) -> bool:
    """A CSV's bool (True/False, true/false, 1/0) as a bool; missing is False."""
    if isinstance(x, str):
        return x.strip().lower() in {"true", "1", "yes"}
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return False
    return bool(x)


def within_tolerance(residuals: pd.DataFrame) -> pd.Series:
    """Per residual row, whether the case is within the fit's tolerance.

    Parameters
    ----------
    residuals : pandas.DataFrame
        The fit's residuals, with the within_tolerance column.

    Returns
    -------
    pandas.Series
        Bools (a CSV's strings read as bools; missing is False).
    """
    if not len(residuals):
        return pd.Series(dtype=bool)
    return residuals["within_tolerance"].map(_as_bool)


def mean_abs_error(residuals: pd.DataFrame, regime: str) -> float:
    """The mean absolute relative error (%) of our OPT against the study's.

    Parameters
    ----------
    residuals : pandas.DataFrame
        The fit's residuals.
    regime : str
        ``default`` or ``implied``: on which instances.

    Returns
    -------
    float
        The mean of the absolute relative errors, in percent.
    """
    return (100 * residuals[f"{regime}_rel_error"].astype(float).abs()).mean()
