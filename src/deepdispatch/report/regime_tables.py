"""The study regime's tables: the two instance sets' gaps, their summary, and the fit.

Builders turn the frames of :mod:`.regime_frames` into
:class:`deepdispatch.report.render.Table` objects (rendered there to CSV, Markdown, LaTeX
and HTML):

- :func:`regime_gap_table`: one method's optimality gap per case, the study's published gap
  beside ours on each instance set;
- :func:`regime_gap_summary_table`: mean (with its 95% bootstrap interval) and max gap per
  method and instance set;
- :func:`regime_fit_table`, :func:`regime_parameters_table`: the fit itself (its residuals
  per case and the parameters it implies).
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from deepdispatch.evaluate import StudyFigures, study_values
from deepdispatch.registry import label as method_label
from deepdispatch.report.regime_frames import (
    REGIME_LABELS,
    STUDY_GAP_TABLES,
    fit_residuals,
    mean_abs_error,
    regime_gaps,
    regime_parameters,
    signed,
    value_text,
    within_tolerance,
)
from deepdispatch.report.render import DASH, PM, Table, fmt_number
from deepdispatch.results import study_method

__all__ = [
    "regime_gap_table",
    "regime_gap_summary_table",
    "regime_fit_table",
    "regime_parameters_table",
]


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


def _gap_notes(data: pd.DataFrame, both: pd.DataFrame, label: str, ref: str | None) -> list[str]:
    """The notes under :func:`regime_gap_table`."""
    multi = bool(
        ((data["default_runs"].fillna(0) > 1) | (data["implied_runs"].fillna(0) > 1)).any()
    )
    notes = [
        "Optimality gap (OPT - method) / OPT in percent, per case; OPT is our exact optimum "
        "of the same instance.",
        "our demand: the default instances (our inputs); implied demand: the study regime, "
        "instances whose demand multipliers, route-length factor and electricity prices were "
        "fitted so that our OPT matches the study's published OPT profits.",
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
    return notes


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
    Table
        ``regime_gap_{method}``, its data :func:`.regime_frames.regime_gaps`.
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
    return Table(
        name=f"regime_gap_{method}",
        title=f"Optimality gap (%) of {label}: the study's, ours with our demand, ours with the "
        "implied demand",
        data=data,
        body=body,
        notes=_gap_notes(data, both, label, _study_gap_ref(study, method)),
    )


def regime_gap_summary_table(summary: pd.DataFrame) -> Table:
    """The gap summary (:func:`.regime_frames.regime_gap_summary`): rows method x regime.

    Parameters
    ----------
    summary : pandas.DataFrame
        :func:`.regime_frames.regime_gap_summary`.

    Returns
    -------
    Table
        ``regime_gap_summary``: cases, runs, mean gap, its 95% interval and the max case gap.
    """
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
        "Gap = (OPT - method) / OPT per case (mean over seeds), then the mean and max over the "
        "cases.",
        "95% CI: percentile bootstrap (scipy.stats.bootstrap, 10,000 resamples, seed 0) of the "
        "mean gap over the (case, seed) runs; the study's figures are single runs, one per case.",
        "our demand: the default instances; implied demand: the study regime (demand, route "
        "lengths and prices fitted to the study's published OPT profits).",
        "study: its published per-case gaps over the cases on which the method ran here (a dash "
        "where it published none).",
    ]
    return Table(
        name="regime_gap_summary",
        title="Optimality gap per method on both instance sets: mean and max over the cases",
        data=summary,
        body=body,
        notes=notes,
    )


def regime_fit_table(residuals: pd.DataFrame, tolerance: float | None = None) -> Table:
    """Per case: the study's OPT, ours on both sets and the relative errors.

    The last row gives the mean absolute relative error of each set and how many cases
    fall within the tolerance.

    Parameters
    ----------
    residuals : pandas.DataFrame
        The fit's residuals CSV (case, M, N, block, study_opt, default_opt, implied_opt,
        default_rel_error, implied_rel_error as fractions, within_tolerance).
    tolerance : float, optional
        The fit's tolerance (a fraction), shown in the notes.

    Returns
    -------
    Table
        ``regime_fit``, its data the residuals in the study's order.
    """
    data = fit_residuals(residuals)
    within = within_tolerance(data)
    rows = [
        [
            fmt_number(r.study_opt),
            fmt_number(r.default_opt),
            signed(r.default_rel_error, scale=100),
            fmt_number(r.implied_opt),
            signed(r.implied_rel_error, scale=100),
            "yes" if w else "no",
        ]
        for r, w in zip(data.itertuples(), within, strict=True)
    ]
    rows.append(
        [
            "",
            "",
            fmt_number(mean_abs_error(data, "default")),
            "",
            fmt_number(mean_abs_error(data, "implied")),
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
        "Relative error (ours - study) / study of our exact optimum against the study's "
        "published OPT profit, in percent.",
        "our demand: the default instances; implied demand: the study regime, whose parameters "
        "were fitted to these profits (they are implied by the study's results, not observed).",
        f"within tolerance{tol}: the implied instance's OPT is within the fit's tolerance of the "
        "study's.",
        "Last row: the mean absolute relative error over the cases, and how many are within the "
        "tolerance.",
    ]
    return Table(
        name="regime_fit",
        title="The study regime's fit: our OPT against the study's published OPT per case",
        data=data,
        body=body,
        notes=notes,
    )


def regime_parameters_table(fit: dict[str, Any]) -> Table:
    """The study regime's parameters: kind | parameter | value | unit.

    Parameters
    ----------
    fit : dict[str, Any]
        The fit's parameters JSON (:func:`.regime_frames.regime_parameters`).

    Returns
    -------
    Table
        ``regime_parameters``, with notes on what each kind means.
    """
    data = regime_parameters(fit)
    body = pd.DataFrame(
        [[value_text(r), r.unit] for r in data.itertuples()],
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
        "Demand multiplier: the expected demand of every route of the group, every half-hour, "
        "times the multiplier (before the integer apportionment); 1 = our demand.",
        "Route-length factor: every route length times the factor; implied price: the price per "
        "period of a tariff whose prices are not published (it then joins the mean electricity "
        "price).",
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
