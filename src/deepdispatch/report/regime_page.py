"""The study regime's page and its README block, from the templates
``regime_notes.rst.j2`` and ``regime_readme.md.j2`` (:func:`deepdispatch.report.rst.render`).

- :func:`regime_notes`: a reStructuredText page stating what the parameters are (implied
  by the study's results, not observed) and how well they reproduce the study's OPT;
- :func:`regime_readme_markdown`: the README's block of the ``study_regime`` target.

The templates hold the wording; the functions here fill in the numbers (from
:mod:`.regime_frames`) as text.
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from deepdispatch.registry import label as method_label
from deepdispatch.report import rst
from deepdispatch.report.regime_frames import (
    REGIMES,
    fit_residuals,
    mean_abs_error,
    regime_parameters,
    signed,
    value_text,
    within_tolerance,
)
from deepdispatch.report.render import DASH, fmt_number

__all__ = ["regime_notes", "regime_readme_markdown"]


def _fit_facts(fit: dict[str, Any]) -> dict[str, Any]:
    """The fit's objective at its start and end, its solves and seconds, as text (None where
    the fit did not record them)."""

    def text(key: str, fmt: str) -> str | None:
        return format(float(fit[key]), fmt) if fit.get(key) is not None else None

    solves = fit.get("solves")
    return {
        "objective": text("objective", ".6g"),
        "start_objective": text("start_objective", ".6g"),
        "solves": int(solves) if solves is not None else None,
        "seconds": text("seconds", ".0f"),
    }


def _parameter_rows(fit: dict[str, Any]) -> list[list[str]]:
    """kind | parameter | value | unit of each of the fit's parameters."""
    return [
        [rst.cell(r.kind), rst.cell(r.parameter), value_text(r), rst.cell(r.unit)]
        for r in regime_parameters(fit).itertuples()
    ]


def _bound_rows(bounds: pd.DataFrame | None) -> list[list[str]]:
    """Per block: the study's best case per aircraft, its OPT per aircraft, the bound with
    the configured aircraft, whether the study's is above it, and the bound with the implied
    parameters."""
    if bounds is None:
        return []
    rows = []
    for r in bounds.itertuples():
        over = "yes" if r.study_per_aircraft > r.bound_default + 0.005 else "no"
        rows.append([rst.cell(r.block), rst.cell(r.study_case), fmt_number(r.study_per_aircraft),
                     fmt_number(r.bound_default), over, fmt_number(r.bound_implied)])  # fmt: skip
    return rows


def _residual_context(fit: dict[str, Any], residuals: pd.DataFrame) -> dict[str, Any]:
    """How many cases the fit brings within its tolerance, the mean errors before and after
    (None without residuals), and the rows of the cases outside the tolerance."""
    res = fit_residuals(residuals)
    within = within_tolerance(res)
    tol = fit.get("tolerance")
    outside = res[~within.to_numpy()] if len(res) else res
    return {
        "cases": len(res),
        "within": int(within.sum()),
        "tolerance": f"{100 * float(tol):g}" if tol is not None else None,
        "default_error": fmt_number(mean_abs_error(res, "default")) if len(res) else None,
        "implied_error": fmt_number(mean_abs_error(res, "implied")) if len(res) else None,
        "outside": [
            [rst.cell(r.case), fmt_number(r.study_opt), fmt_number(r.implied_opt),
             signed(r.implied_rel_error, scale=100), signed(r.default_rel_error, scale=100)]
            for r in outside.itertuples()
        ],
    }  # fmt: skip


def regime_notes(
    fit: dict[str, Any], residuals: pd.DataFrame, bounds: pd.DataFrame | None = None
) -> str:
    """The study regime's page (reStructuredText).

    What the parameters are, how they were obtained, their values, and how many cases they
    bring within the tolerance; with ``bounds``, what demand and route lengths cannot
    explain.

    Parameters
    ----------
    fit : dict[str, Any]
        The fit's parameters JSON (results/inputs/study_regime/).
    residuals : pandas.DataFrame
        The fit's residuals CSV.
    bounds : pandas.DataFrame, optional
        :func:`deepdispatch.inputs.bound.aircraft_bounds`: per block, the study's best
        case per aircraft and the bounds with the configured and the implied parameters.

    Returns
    -------
    str
        The page, rendered from ``regime_notes.rst.j2``.
    """
    return rst.render(
        "regime_notes.rst.j2",
        fitted=fit.get("source") == "fit",
        label=fit.get("label"),
        method=fit.get("method"),
        parameters=_parameter_rows(fit),
        bounds=_bound_rows(bounds),
        **_fit_facts(fit),
        **_residual_context(fit, residuals),
    )


def _gap_cells(part: pd.DataFrame) -> dict[str, dict[str, Any] | None]:
    """Regime -> one method's mean gap (%), cases, interval and max gap as text (None where
    the method has no case in that regime); ``part``: the method's rows of the summary."""
    cells: dict[str, dict[str, Any] | None] = {}
    for regime in REGIMES:
        r = part[part["regime"] == regime]
        if not len(r) or not int(r["cases"].iloc[0]):
            cells[regime] = None
            continue
        r = r.iloc[0]
        cells[regime] = {
            "mean": fmt_number(r["gap_percent_mean"]),
            "cases": int(r["cases"]),
            "low": fmt_number(r["gap_percent_ci_low"]),
            "high": fmt_number(r["gap_percent_ci_high"]),
            "max": fmt_number(r["gap_percent_max"]),
        }
    return cells


def regime_readme_markdown(
    fit: dict[str, Any], residuals: pd.DataFrame, summary: pd.DataFrame
) -> str:
    """README block of the study regime.

    How close the implied OPT comes to the study's, and each method's mean gap in the three
    regimes.

    Parameters
    ----------
    fit : dict[str, Any]
        The fit's parameters JSON (source, tolerance).
    residuals : pandas.DataFrame
        The fit's residuals CSV.
    summary : pandas.DataFrame
        :func:`deepdispatch.report.regime_frames.regime_gap_summary`.

    Returns
    -------
    str
        The Markdown block, rendered from ``regime_readme.md.j2``.
    """
    rows = [
        {"method": method_label(method), **_gap_cells(part)}
        for method, part in summary.groupby("method", sort=False)
    ]
    return rst.render(
        "regime_readme.md.j2",
        source=fit["source"],
        tolerance=f"{100 * float(fit['tolerance']):g}",
        within=int(within_tolerance(residuals).sum()),
        cases=len(residuals),
        default_error=fmt_number(mean_abs_error(residuals, "default")),
        implied_error=fmt_number(mean_abs_error(residuals, "implied")),
        rows=rows,
        dash=DASH,
    )
