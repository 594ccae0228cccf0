"""The two instance sets side by side: our inputs ("default") and the study regime
("implied").

The study regime's instances have demand multipliers, a route-length factor and
electricity prices fitted so that our exact optimum (OPT) matches the study's published
OPT profits. The same methods run on both sets; the pieces here compare them:

- :func:`regime_gaps` / :func:`regime_gap_table`: one method's optimality gap per case,
  the study's published gap beside ours on each instance set;
- :func:`regime_gap_summary` / :func:`regime_gap_summary_table`: mean (with its 95%
  bootstrap interval) and max gap per method and instance set;
- :func:`regime_fit_table`, :func:`regime_parameters_table`, :func:`regime_fit_figure`:
  the fit itself (its residuals per case and the parameters it implies);
- :func:`regime_profit_figure`: OPT profit vs fleet size, the study's and ours on both sets;
- :func:`regime_notes`: a reStructuredText page stating what the parameters are (implied
  by the study's results, not observed) and how well they reproduce the study's OPT.

Inputs are the profit tables (SPEC section 8) of both sets, the study's figures
(:func:`deepdispatch.evaluate.load_study`) and the fit's residuals CSV and parameters
JSON (results/inputs/study_regime/). Gaps come from :func:`deepdispatch.evaluate.gap_table`
and :func:`deepdispatch.evaluate.run_gaps`; nothing is recomputed here.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from deepdispatch.evaluate import (
    StudyFigures,
    gap_summary,
    gap_table,
    mean_ci,
    run_gaps,
    run_stats,
    sort_cases,
    study_values,
)
from deepdispatch.palette import OKABE_ITO
from deepdispatch.registry import block_rank
from deepdispatch.registry import label as method_label
from deepdispatch.registry import style as method_style
from deepdispatch.report import rst
from deepdispatch.report.render import DASH, PM, Table, fmt_number
from deepdispatch.results import study_method
from deepdispatch.style import STUDY_STYLE, figure_style

__all__ = [
    "REGIMES",
    "REGIME_LABELS",
    "regime_gaps",
    "regime_gap_table",
    "regime_gap_summary",
    "regime_gap_summary_table",
    "regime_fit_table",
    "regime_parameters",
    "regime_parameters_table",
    "regime_profit_figure",
    "regime_fit_figure",
    "regime_notes",
    "regime_readme_markdown",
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
IMPLIED_COLOUR = OKABE_ITO["orange"]
DEFAULT_COLOUR = method_style("opt")["color"]
GROUP_COLOURS = [
    OKABE_ITO["blue"],
    OKABE_ITO["orange"],
    OKABE_ITO["bluish_green"],
    OKABE_ITO["reddish_purple"],
    OKABE_ITO["sky_blue"],
    OKABE_ITO["vermillion"],
]


# --- helpers ----------------------------------------------------------------------------------
def _study_order(df: pd.DataFrame) -> pd.DataFrame:
    """Rows in the study's reading order: M, then block (HDB, MDB, LDB), then N.

    :func:`deepdispatch.evaluate.sort_cases` orders by M, N, block; a stable sort by
    (M, block) on top of it gives the study's order, N ascending within each block.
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


def _study_gap_ref(study: StudyFigures | None, method: str) -> str | None:
    """'Table 5 of <citation>' for the method's published gaps, or None if unpublished."""
    if study_values(study, "gap", method) is None:
        return None
    base = study_method(method)
    tables = study.meta.get("tables", {})
    for key in (f"gap_{base}", STUDY_GAP_TABLES.get(base)):
        if key and key in tables:
            return study.table_ref(key)
    return study.citation


def _signed(x: Any, digits: int = 2, scale: float = 1.0) -> str:
    """A signed number (``+1.23``) of ``x * scale``, or a dash."""
    try:
        v = float(x) * scale
    except (TypeError, ValueError):
        return DASH
    return f"{v:+.{digits}f}" if math.isfinite(v) else DASH


def _as_bool(x: Any) -> bool:
    """A CSV's bool (True/False, true/false, 1/0) as a bool; missing is False."""
    if isinstance(x, str):
        return x.strip().lower() in {"true", "1", "yes"}
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return False
    return bool(x)


def _group_label(group: str, base_size: int | None) -> str:
    if group == "base":
        return f"base (routes among vertiports 1-{base_size})" if base_size else "base"
    m = re.fullmatch(r"v(\d+)", str(group))
    return f"{group} (routes touching vertiport {m.group(1)})" if m else str(group)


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

    One row per case on which the method has a gap in at least one set (from
    :func:`deepdispatch.evaluate.gap_table`: a case needs an OPT row), in the study's
    order. Columns: method, case, M, N, block, study_gap (the study's published gap, %),
    default_gap / implied_gap (mean over seeds, %), their sample std over seeds
    (``*_gap_std``, NaN for one run) and run counts (``*_runs``); NaN where the method did
    not run in that set.
    """
    parts = {}
    for regime, profit in (("default", default_profit), ("implied", regime_profit)):
        g = gap_table(profit)
        parts[regime] = g[g["method"] == method].set_index("case")
    cases = pd.concat([p[CASE_KEYS[1:]] for p in parts.values()])
    cases = cases[~cases.index.duplicated()].reset_index()
    if cases.empty:
        return pd.DataFrame(columns=REGIME_GAP_COLUMNS)
    out = _study_order(cases)
    sv = study_values(study, "gap", method)
    pub = sv.set_index("case")["value"] if sv is not None else pd.Series(dtype=float)
    out["study_gap"] = out["case"].map(pub).astype(float)
    for regime, g in parts.items():
        out[f"{regime}_gap"] = out["case"].map(g["gap_percent_mean"]).astype(float)
        out[f"{regime}_gap_std"] = out["case"].map(g["gap_percent_std"]).astype(float)
        out[f"{regime}_runs"] = out["case"].map(g["n_runs"]).astype("Int64")
    out.insert(0, "method", method)
    return out[REGIME_GAP_COLUMNS]


def regime_gap_table(
    default_profit: pd.DataFrame,
    regime_profit: pd.DataFrame,
    study: StudyFigures | None,
    method: str,
) -> Table:
    """Case | the study's gap | ours with our demand | ours with the implied demand.

    Gaps in percent, ``mean ± std`` over seeds where a case has several; a dash where the
    method did not run in that set (or the study published no gap). The last row, "mean",
    averages each column over the cases on which the method ran in both sets.
    """
    data = regime_gaps(default_profit, regime_profit, study, method)
    cols = ["study gap (%)", "our gap (%), our demand", "our gap (%), implied demand"]
    rows = [
        [
            fmt_number(r.study_gap),
            fmt_number(r.default_gap, 2, r.default_gap_std),
            fmt_number(r.implied_gap, 2, r.implied_gap_std),
        ]
        for r in data.itertuples()
    ]
    both = data[data["default_gap"].notna() & data["implied_gap"].notna()]
    rows.append(
        [
            fmt_number(both[c].mean()) if len(both) else DASH
            for c in ("study_gap", "default_gap", "implied_gap")
        ]
    )
    body = pd.DataFrame(rows, columns=cols, index=pd.Index([*data["case"], "mean"], name="case"))
    label = method_label(method)
    ref = _study_gap_ref(study, method)
    multi = bool(
        ((data["default_runs"].fillna(0) > 1) | (data["implied_runs"].fillna(0) > 1)).any()
    )
    notes = [
        "Optimality gap (OPT - method) / OPT in percent, per case; OPT is our exact optimum of the same "
        "instance.",
        "our demand: the default instances (our inputs); implied demand: the study regime, instances whose "
        "demand multipliers, route-length factor and electricity prices were fitted so that our OPT matches "
        "the study's published OPT profits.",
        f"study: the study's published gap of {label} ({ref})."
        if ref
        else f"study: the study published no gaps for {label}.",
    ]
    if multi:
        notes.append(f"Ours: mean{PM}sample standard deviation over seeds.")
    notes.append(
        f"mean: over the {len(both)} case(s) on which {label} ran in both instance sets"
        + (" (the study's over those of them it published)." if ref else ".")
    )
    if len(both) < len(data):
        notes.append(
            f"A dash: {label} did not run on that case in that instance set, or gave no gap."
        )
    return Table(
        name=f"regime_gap_{method}",
        title=f"Optimality gap (%) of {label}: the study's, ours with our demand, ours with the implied demand",
        data=data,
        body=body,
        notes=notes,
    )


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


def regime_gap_summary(
    default_profit: pd.DataFrame,
    regime_profit: pd.DataFrame,
    study: StudyFigures | None,
    methods: Iterable[str],
) -> pd.DataFrame:
    """Mean, 95% interval and max of the gap per method and regime.

    One row per (method, regime), regime in ``study`` / ``default`` / ``implied``.
    Columns: method, regime, cases, runs, gap_percent_mean (mean over cases of the
    per-case mean gap), gap_percent_ci_low / _high (percentile bootstrap interval of the
    mean gap over the (case, seed) runs, :func:`deepdispatch.evaluate.mean_ci`),
    gap_percent_max (the largest per-case mean gap) and case_max.

    Default and implied: :func:`deepdispatch.evaluate.gap_summary` of each set's profit
    rows, over the cases the method ran on in that set. Study: its published per-case
    gaps (single runs) over the cases on which the method ran in at least one set, so
    that a reduced grid is compared with the study's figures of the same cases; NaN (and
    0 cases) where it published none.
    """
    summaries = {}
    for regime, profit in (("default", default_profit), ("implied", regime_profit)):
        gaps = gap_table(profit)
        summaries[regime] = gap_summary(gaps, runs=run_gaps(profit)).set_index("method")
    rows: list[dict[str, Any]] = []
    for method in methods:
        ours = regime_gaps(default_profit, regime_profit, study, method)
        pub = ours.dropna(subset=["study_gap"])
        lo, hi = mean_ci(pub["study_gap"])
        imax = pub["study_gap"].idxmax() if len(pub) else None
        rows.append(
            {
                "method": method,
                "regime": "study",
                "cases": len(pub),
                "runs": len(pub),
                "gap_percent_mean": float(pub["study_gap"].mean()) if len(pub) else np.nan,
                "gap_percent_ci_low": lo,
                "gap_percent_ci_high": hi,
                "gap_percent_max": float(pub.loc[imax, "study_gap"])
                if imax is not None
                else np.nan,
                "case_max": pub.loc[imax, "case"] if imax is not None else None,
            }
        )
        for regime in ("default", "implied"):
            s = summaries[regime]
            if method in s.index and s.loc[method, "cases"] > 0:
                r = s.loc[method]
                rows.append(
                    {
                        "method": method,
                        "regime": regime,
                        "cases": int(r["cases"]),
                        "runs": int(r["runs"]),
                        "gap_percent_mean": float(r["gap_percent_mean"]),
                        "gap_percent_ci_low": float(r["gap_percent_ci_low"]),
                        "gap_percent_ci_high": float(r["gap_percent_ci_high"]),
                        "gap_percent_max": float(r["gap_percent_max"]),
                        "case_max": r["case_max"],
                    }
                )
            else:
                rows.append(
                    {
                        "method": method,
                        "regime": regime,
                        "cases": 0,
                        "runs": 0,
                        "gap_percent_mean": np.nan,
                        "gap_percent_ci_low": np.nan,
                        "gap_percent_ci_high": np.nan,
                        "gap_percent_max": np.nan,
                        "case_max": None,
                    }
                )
    return pd.DataFrame(rows, columns=SUMMARY_COLUMNS)


def regime_gap_summary_table(summary: pd.DataFrame) -> Table:
    """The gap summary (:func:`regime_gap_summary`): rows method x regime."""
    rows, index = [], []
    for r in summary.itertuples():
        lo, hi = r.gap_percent_ci_low, r.gap_percent_ci_high
        where = f" ({r.case_max})" if isinstance(r.case_max, str) and r.case_max else ""
        rows.append(
            [
                str(int(r.cases)),
                str(int(r.runs)),
                fmt_number(r.gap_percent_mean),
                DASH if pd.isna(lo) else f"{fmt_number(lo)}\u2013{fmt_number(hi)}",
                fmt_number(r.gap_percent_max) + (where if pd.notna(r.gap_percent_max) else ""),
            ]
        )
        index.append((method_label(r.method), REGIME_LABELS.get(r.regime, r.regime)))
    cols = ["cases", "runs", "mean gap (%)", "mean gap 95% CI (%)", "max case gap (%)"]
    body = pd.DataFrame(
        rows,
        columns=cols,
        index=pd.MultiIndex.from_tuples(index, names=["method", "instances"])
        if index
        else pd.MultiIndex.from_tuples([], names=["method", "instances"]),
    )
    notes = [
        "Gap = (OPT - method) / OPT per case (mean over seeds), then the mean and max over the cases.",
        "95% CI: percentile bootstrap (scipy.stats.bootstrap, 10,000 resamples, seed 0) of the mean gap "
        "over the (case, seed) runs; the study's figures are single runs, one per case.",
        "our demand: the default instances; implied demand: the study regime (demand, route lengths and "
        "prices fitted to the study's published OPT profits).",
        "study: its published per-case gaps over the cases on which the method ran here (a dash where it "
        "published none).",
    ]
    return Table(
        name="regime_gap_summary",
        title="Optimality gap per method on both instance sets: mean and max over the cases",
        data=summary,
        body=body,
        notes=notes,
    )


# --- the fit -------------------------------------------------------------------------------------
def regime_fit_table(residuals: pd.DataFrame, tolerance: float | None = None) -> Table:
    """Per case: the study's OPT, ours on both sets and the relative errors.

    residuals: the fit's residuals CSV (case, M, N, block, study_opt, default_opt,
    implied_opt, default_rel_error, implied_rel_error as fractions, within_tolerance).
    The last row gives the mean absolute relative error of each set and how many cases
    fall within the tolerance.
    """
    data = _study_order(residuals.copy()) if len(residuals) else residuals.copy()
    within = data["within_tolerance"].map(_as_bool) if len(data) else pd.Series(dtype=bool)
    rows = [
        [
            fmt_number(r.study_opt),
            fmt_number(r.default_opt),
            _signed(r.default_rel_error, scale=100),
            fmt_number(r.implied_opt),
            _signed(r.implied_rel_error, scale=100),
            "yes" if w else "no",
        ]
        for r, w in zip(data.itertuples(), within, strict=True)
    ]
    mean_abs = {
        c: (100 * data[c].astype(float).abs()).mean()
        for c in ("default_rel_error", "implied_rel_error")
    }
    rows.append(
        [
            "",
            "",
            fmt_number(mean_abs["default_rel_error"]),
            "",
            fmt_number(mean_abs["implied_rel_error"]),
            f"{int(within.sum())} of {len(data)}",
        ]
    )
    cols = [
        "study OPT ($)",
        "our OPT, our demand ($)",
        "rel. error, our demand (%)",
        "our OPT, implied demand ($)",
        "rel. error, implied demand (%)",
        "within tolerance",
    ]
    body = pd.DataFrame(
        rows,
        columns=cols,
        index=pd.Index([*data["case"], "all cases: mean |rel. error|, count"], name="case"),
    )
    tol = f" (\u00b1{fmt_number(100 * tolerance)}%)" if tolerance is not None else ""
    notes = [
        "Relative error (ours - study) / study of our exact optimum against the study's published OPT "
        "profit, in percent.",
        "our demand: the default instances; implied demand: the study regime, whose parameters were fitted "
        "to these profits (they are implied by the study's results, not observed).",
        f"within tolerance{tol}: the implied instance's OPT is within the fit's tolerance of the study's.",
        "Last row: the mean absolute relative error over the cases, and how many are within the tolerance.",
    ]
    return Table(
        name="regime_fit",
        title="The study regime's fit: our OPT against the study's published OPT per case",
        data=data,
        body=body,
        notes=notes,
    )


PARAMETER_COLUMNS = ["kind", "parameter", "block", "group", "supplier", "period", "value", "unit"]


def regime_parameters(fit: dict[str, Any]) -> pd.DataFrame:
    """The fit's parameters, one row per parameter (columns :data:`PARAMETER_COLUMNS`).

    kind: ``demand multiplier`` (per block and group), ``route length`` (the factor of
    every route length), ``aircraft range`` (the range factor at the same battery) or
    ``implied price`` (per period of the supplier whose prices the
    fit implies).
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
            rows.append(
                {
                    "kind": KIND_LABELS["demand"],
                    "parameter": f"{b}, {_group_label(g, base_size)}",
                    "block": b,
                    "group": g,
                    "supplier": None,
                    "period": None,
                    "value": float(demand[b][g]),
                    "unit": "\u00d7 our demand",
                }
            )
    if p.get("route_length_factor") is not None:
        rows.append(
            {
                "kind": KIND_LABELS["length"],
                "parameter": "route-length factor",
                "block": None,
                "group": None,
                "supplier": None,
                "period": None,
                "value": float(p["route_length_factor"]),
                "unit": "\u00d7 geodesic length",
            }
        )
    if p.get("range_factor") is not None:
        rows.append(
            {
                "kind": KIND_LABELS["range"],
                "parameter": "range factor (same battery)",
                "block": None,
                "group": None,
                "supplier": None,
                "period": None,
                "value": float(p["range_factor"]),
                "unit": "\u00d7 configured range",
            }
        )
    supplier = p.get("price_supplier")
    for period, v in (p.get("prices") or {}).items():
        rows.append(
            {
                "kind": KIND_LABELS["price"],
                "parameter": f"{supplier}, {period}",
                "block": None,
                "group": None,
                "supplier": supplier,
                "period": period,
                "value": float(v),
                "unit": "$/kWh",
            }
        )
    return pd.DataFrame(rows, columns=PARAMETER_COLUMNS)


def _value_text(r: Any) -> str:
    return fmt_number(r.value, 4 if r.kind == KIND_LABELS["price"] else 3)


def regime_parameters_table(fit: dict[str, Any]) -> Table:
    """The study regime's parameters: kind | parameter | value | unit."""
    data = regime_parameters(fit)
    body = pd.DataFrame(
        [[_value_text(r), r.unit] for r in data.itertuples()],
        columns=["value", "unit"],
        index=pd.MultiIndex.from_arrays(
            [data["kind"], data["parameter"]], names=["kind", "parameter"]
        ),
    )
    source = fit.get("source")
    notes = [
        "Implied by the study's published OPT profits, not observed: "
        + (
            "fitted so that our exact optimum matches them."
            if source == "fit"
            else "set in the configuration (not fitted in this run)."
        ),
        "Demand multiplier: the expected demand of every route of the group, every half-hour, times the "
        "multiplier (before the integer apportionment); 1 = our demand.",
        "Route-length factor: every route length times the factor; implied price: the price per period of a "
        "tariff whose prices are not published (it then joins the mean electricity price).",
    ]
    if fit.get("within_tolerance") is not None and fit.get("cases"):
        notes.append(
            f"{fit['within_tolerance']} of {fit['cases']} case(s) within the tolerance"
            + (
                f" of \u00b1{fmt_number(100 * fit['tolerance'])}%."
                if fit.get("tolerance") is not None
                else "."
            )
        )
    label = fit.get("label")
    return Table(
        name="regime_parameters",
        title="Study regime: parameters implied by the study's results"
        + (f" ({label})" if label else ""),
        data=data,
        body=body,
        notes=notes,
    )


# --- figures -------------------------------------------------------------------------------------
def _opt_stats(profit: pd.DataFrame) -> pd.DataFrame:
    return run_stats(profit[profit["method"] == "opt"])


def regime_profit_figure(
    default_profit: pd.DataFrame, regime_profit: pd.DataFrame, study: StudyFigures | None
) -> plt.Figure:
    """OPT profit vs fleet size N, one panel per (M, block): the study's published OPT, our
    OPT with our demand and our OPT with the implied demand (one line each)."""
    ours = {"default": _opt_stats(default_profit), "implied": _opt_stats(regime_profit)}
    both = (
        pd.concat([s for s in ours.values() if len(s)])
        if any(len(s) for s in ours.values())
        else None
    )
    sv = study_values(study, "profit", "opt")
    series = [
        (
            "default",
            "our OPT, our demand",
            {"color": DEFAULT_COLOUR, "marker": "o", "linestyle": "-"},
        ),
        (
            "implied",
            "our OPT, implied demand",
            {"color": IMPLIED_COLOUR, "marker": "D", "linestyle": "-"},
        ),
    ]
    with figure_style():
        if both is None:
            fig, ax = plt.subplots(figsize=(4, 2))
            ax.text(0.5, 0.5, "no OPT results", ha="center", va="center")
            ax.axis("off")
            return fig
        Ms = sorted(set(both["M"]))
        blocks = sorted(set(both["block"]), key=block_rank)
        Ns = sorted(set(both["N"]))
        fig, axes = plt.subplots(
            len(Ms),
            len(blocks),
            figsize=(2.9 * len(blocks) + 0.6, 2.3 * len(Ms) + 0.8),
            squeeze=False,
            sharex=True,
            constrained_layout=True,
        )
        for i, m_ in enumerate(Ms):
            for j, b in enumerate(blocks):
                ax = axes[i, j]
                panel_N = set(both[(both["M"] == m_) & (both["block"] == b)]["N"])
                if sv is not None:
                    s = sv[
                        (sv["M"] == m_) & (sv["block"] == b) & sv["N"].isin(panel_N)
                    ].sort_values("N")
                    if len(s):
                        ax.plot(
                            s["N"],
                            s["value"],
                            marker="s",
                            label="study's OPT (published)",
                            **STUDY_STYLE,
                        )
                for regime, label, st in series:
                    s = ours[regime]
                    s = s[(s["M"] == m_) & (s["block"] == b)].sort_values("N")
                    if len(s):
                        ax.plot(s["N"], s["profit_mean"], label=label, **st, alpha=0.9)
                ax.set_title(f"M = {m_}, {b}")
                if i == len(Ms) - 1:
                    ax.set_xlabel("fleet size N (aircraft)")
                if j == 0:
                    ax.set_ylabel("operating profit ($)")
                ax.set_xticks(Ns)
        handles: dict[str, Any] = {}
        for ax in axes.flat:
            for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
                handles.setdefault(lab, h)
        fig.legend(
            list(handles.values()),
            list(handles),
            loc="outside lower center",
            ncol=len(handles) or 1,
            frameon=False,
        )
        fig.suptitle(
            "OPT profit vs fleet size\nthe study's published OPT, ours with our demand, "
            "ours with the demand implied by the study"
        )
    return fig


def regime_fit_figure(residuals: pd.DataFrame, fit: dict[str, Any]) -> plt.Figure:
    """Left: each case's relative error of OPT against the study's, before (our demand) and
    after (implied demand) the fit, with the tolerance band. Right: the demand multipliers
    per block and group (bars), annotated with the route-length factor and implied prices."""
    res = _study_order(residuals.copy()) if len(residuals) else residuals
    params = regime_parameters(fit)
    tol = fit.get("tolerance")
    with figure_style():
        fig, (ax, bx) = plt.subplots(
            1,
            2,
            figsize=(3.0 + 0.18 * len(res) + 3.8, 4.4),
            gridspec_kw={"width_ratios": [max(1.0, (1.5 + 0.18 * len(res)) / 3.3), 1.0]},
            constrained_layout=True,
        )
        x = np.arange(len(res))
        if tol is not None and np.isfinite(float(tol)):
            ax.axhspan(
                -100 * tol,
                100 * tol,
                color=OKABE_ITO["bluish_green"],
                alpha=0.18,
                linewidth=0,
                label=f"tolerance \u00b1{100 * tol:g}%",
            )
        ax.axhline(0, color="black", linewidth=0.6)
        if len(res):
            d = 100 * res["default_rel_error"].astype(float).to_numpy()
            m = 100 * res["implied_rel_error"].astype(float).to_numpy()
            ax.vlines(x, np.fmin(d, m), np.fmax(d, m), color="#BBBBBB", linewidth=0.8)
            ax.plot(
                x,
                d,
                linestyle="none",
                marker="o",
                color=DEFAULT_COLOUR,
                markerfacecolor="none",
                label="before the fit (our demand)",
            )
            ax.plot(
                x,
                m,
                linestyle="none",
                marker="D",
                color=IMPLIED_COLOUR,
                label="after the fit (implied demand)",
            )
            ax.set_xticks(x, list(res["case"]), rotation=90, fontsize=6)
            starts = [k for k in range(1, len(res)) if res["M"].iloc[k] != res["M"].iloc[k - 1]]
            for k in starts:
                ax.axvline(k - 0.5, color="black", linewidth=0.4, alpha=0.5)
        ax.set(
            xlabel="case",
            ylabel="relative error of our OPT vs the study's (%)",
            title="OPT against the study's published OPT",
        )
        ax.legend(loc="best")

        dem = params[params["kind"] == KIND_LABELS["demand"]]
        blocks = list(dict.fromkeys(dem["block"]))
        groups = list(dict.fromkeys(dem["group"]))
        width = 0.8 / max(len(groups), 1)
        for k, g in enumerate(groups):
            vals = [dem[(dem["block"] == b) & (dem["group"] == g)]["value"] for b in blocks]
            y = [float(v.iloc[0]) if len(v) else np.nan for v in vals]
            bars = bx.bar(
                np.arange(len(blocks)) + (k - (len(groups) - 1) / 2) * width,
                y,
                width=width,
                color=GROUP_COLOURS[k % len(GROUP_COLOURS)],
                label=_group_label(g, fit.get("base_size")),
            )
            bx.bar_label(bars, fmt="%.2f", fontsize=6, padding=1)
        bx.axhline(1.0, color="black", linestyle="--", linewidth=0.8, label="1 = our demand")
        bx.set_xticks(np.arange(len(blocks)), blocks)
        bx.set(
            xlabel="demand block",
            ylabel="demand multiplier (\u00d7 our demand)",
            title="Fitted parameters"
            if fit.get("source") == "fit"
            else "Parameters (set in config)",
        )
        top = float(np.nanmax(dem["value"])) if len(dem) else 1.0
        bx.set_ylim(0, max(top, 1.0) * 1.45)  # headroom for the annotation
        lines = []
        for r in params[params["kind"] != KIND_LABELS["demand"]].itertuples():
            unit = "" if r.unit.startswith("\u00d7") else f" {r.unit}"
            lines.append(f"{r.parameter}: {_value_text(r)}{unit}")
        if lines:
            bx.text(
                0.02,
                0.98,
                "\n".join(lines),
                transform=bx.transAxes,
                ha="left",
                va="top",
                fontsize=7,
                bbox={
                    "boxstyle": "round",
                    "facecolor": "white",
                    "edgecolor": "#999999",
                    "alpha": 0.9,
                },
            )
        bx.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=7, frameon=False)
        title = "Study regime: parameters implied by the study's OPT profits"
        if fit.get("label"):
            title += f" ({fit['label']})"
        fig.suptitle(title)
    return fig


# --- notes ---------------------------------------------------------------------------------------
def regime_notes(fit: dict[str, Any], residuals: pd.DataFrame, bounds: pd.DataFrame | None = None) -> str:
    """The study regime's page (reStructuredText): what the parameters are, how they were
    obtained, their values, and how many cases they bring within the tolerance; with
    ``bounds`` (:func:`deepdispatch.inputs.calibrate.aircraft_bounds`), what demand and
    route lengths cannot explain."""
    title = "Study regime: parameters implied by the study's results"
    L = [title, "=" * len(title), ""]
    source = fit.get("source")
    L += [
        "The study publishes its OPT profits but not its demand tables, route lengths or all of its "
        "electricity prices. The parameters below are **implied** by the study's published OPT profits: "
        + (
            "they were fitted so that our exact optimum (OPT) of each case matches the study's. "
            if source == "fit"
            else "they were set in the configuration (this run did not fit them) to move our optimum towards the "
            "study's. "
        )
        + "They are not observed demand, distances or tariffs, and results on these instances (the "
        "*study regime*) show how the methods compare where our optimum matches the study's, not the "
        "demand of the Bay Area.",
        "",
    ]
    if fit.get("label"):
        L += [f"Parameter set: ``{fit['label']}``.", ""]

    L += rst.section("How they were obtained")
    method = fit.get("method")
    L += [rst.cell(method) if method else "The fit recorded no description of its method.", ""]
    facts = []
    if fit.get("objective") is not None:
        start = fit.get("start_objective")
        facts.append(
            "objective (sum of squared relative errors): "
            + (f"{float(start):.6g} at the start, " if start is not None else "")
            + f"{float(fit['objective']):.6g} at the end"
        )
    if fit.get("solves") is not None:
        facts.append(f"{int(fit['solves'])} optimiser solves")
    if fit.get("seconds") is not None:
        facts.append(f"{float(fit['seconds']):.0f} s")
    if facts:
        L += [rst.cell("Fit: " + "; ".join(facts) + "."), ""]

    L += rst.section("Parameters")
    params = regime_parameters(fit)
    if len(params):
        L += rst.list_table(
            ["kind", "parameter", "value", "unit"],
            [
                [rst.cell(r.kind), rst.cell(r.parameter), _value_text(r), rst.cell(r.unit)]
                for r in params.itertuples()
            ],
            widths=[20, 45, 15, 20],
        )
    else:
        L += ["The parameter file lists no parameters.", ""]

    L += rst.section("Fit to the study's OPT profits")
    res = _study_order(residuals.copy()) if len(residuals) else residuals
    within = res["within_tolerance"].map(_as_bool) if len(res) else pd.Series(dtype=bool)
    tol = fit.get("tolerance")
    tol_text = f" of \u00b1{100 * float(tol):g}%" if tol is not None else ""
    n, k = len(res), int(within.sum())
    if n:
        d = (100 * res["default_rel_error"].astype(float).abs()).mean()
        i = (100 * res["implied_rel_error"].astype(float).abs()).mean()
        L += [
            f"{k} of {n} case(s) are within the tolerance{tol_text} of the study's OPT profit. "
            f"Mean absolute relative error of our OPT: {fmt_number(d)}% with our demand, "
            f"{fmt_number(i)}% with the implied demand.",
            "",
        ]
    else:
        L += ["The fit wrote no residuals.", ""]

    if bounds is not None and len(bounds):
        L += rst.section("What demand and route lengths cannot explain")
        L += [
            rst.cell(
                "One aircraft flies at most one charge per flight and one flight per charge, so in "
                "an episode it earns at most what it earns on a network whose every route is at the "
                "range, fully loaded on every step (the exact optimum of that one-aircraft instance at "
                "the block's prices). Where the study's OPT profit per aircraft is above that bound "
                "under the configured aircraft and prices, no demand and no route lengths can reproduce "
                "it: the study's aircraft fly more revenue miles per charge than its published battery "
                "and range allow, or its costs or fares differ. The profits identify the per-aircraft "
                "ceiling, not which of these moved it; the fit's range factor stands for all of them."
            ),
            "",
        ]
        rows = []
        for r in bounds.itertuples():
            over = "yes" if r.study_per_aircraft > r.bound_default + 0.005 else "no"
            rows.append([rst.cell(r.block), rst.cell(r.study_case), fmt_number(r.study_per_aircraft),
                         fmt_number(r.bound_default), over, fmt_number(r.bound_implied)])  # fmt: skip
        L += rst.list_table(
            ["block", "study's best case per aircraft", "study OPT per aircraft ($)",
             "bound, configured aircraft ($)", "above it", "bound, implied parameters ($)"],
            rows,
            widths=[10, 20, 18, 18, 10, 18],
        )  # fmt: skip

    L += rst.section("Cases outside the tolerance")
    out = res[~within.to_numpy()] if n else res
    if n and len(out):
        L += rst.list_table(
            [
                "case",
                "study OPT ($)",
                "our OPT, implied ($)",
                "rel. error, implied (%)",
                "rel. error, our demand (%)",
            ],
            [
                [
                    rst.cell(r.case),
                    fmt_number(r.study_opt),
                    fmt_number(r.implied_opt),
                    _signed(r.implied_rel_error, scale=100),
                    _signed(r.default_rel_error, scale=100),
                ]
                for r in out.itertuples()
            ],
            widths=[20, 20, 20, 20, 20],
        )
    else:
        L += ["None: every case is within the tolerance." if n else "None (no residuals).", ""]
    return "\n".join(L).rstrip() + "\n"


def regime_readme_markdown(fit: dict[str, Any], residuals: pd.DataFrame, summary: pd.DataFrame) -> str:
    """README block of the study regime: how close the implied OPT comes to the study's,
    and each method's mean gap in the three regimes (``summary``: :func:`regime_gap_summary`)."""
    within = int(residuals["within_tolerance"].map(_as_bool).sum())
    d = (100 * residuals["default_rel_error"].astype(float).abs()).mean()
    i = (100 * residuals["implied_rel_error"].astype(float).abs()).mean()
    tol = 100 * float(fit["tolerance"])
    L = [
        "Results of `snakemake --cores 2 study_regime` (generated by `scripts/update_readme_status.py`; "
        "do not edit by hand).",
        "",
        f"Parameters implied by the study's published OPT profits ({fit['source']}; not observed) bring our "
        f"OPT within {tol:g}% of the study's on {within} of {len(residuals)} cases (mean |relative error| "
        f"{fmt_number(d)}% with our inputs, {fmt_number(i)}% with the implied ones).",
        "",
        "| method | study: mean gap (%) | ours, our inputs: mean gap (%) [95% CI], max | "
        "ours, implied inputs: mean gap (%) [95% CI], max |",
        "|:---|---:|---:|---:|",
    ]
    for method, part in summary.groupby("method", sort=False):
        cells = []
        for regime in REGIMES:
            r = part[part["regime"] == regime]
            if not len(r) or not int(r["cases"].iloc[0]):
                cells.append(DASH)
                continue
            r = r.iloc[0]
            text = f"{fmt_number(r.gap_percent_mean)} ({int(r.cases)} cases)"
            if regime != "study":
                text = (f"{fmt_number(r.gap_percent_mean)} [{fmt_number(r.gap_percent_ci_low)}, "
                        f"{fmt_number(r.gap_percent_ci_high)}], {fmt_number(r.gap_percent_max)}")  # fmt: skip
            cells.append(text)
        L.append(f"| {method_label(method)} | " + " | ".join(cells) + " |")
    return "\n".join(L) + "\n"
