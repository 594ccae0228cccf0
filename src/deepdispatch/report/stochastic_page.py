"""The uncertain-demand stage in words: its page of the report and its README block.

- :func:`stochastic_notes`: the reStructuredText page (rule ``report_stochastic``), from
  ``templates/stochastic_notes.rst.j2`` and its sections' templates;
- :func:`learning_section`: the page's section on whether learning beats re-optimisation
  (``templates/stochastic_learning.rst.j2``), from
  :func:`deepdispatch.report.learning.learning_frame`;
- :func:`stochastic_readme_markdown`: the README's ``stochastic`` block
  (``templates/stochastic_readme.md.j2``; ``scripts/update_readme_status.py`` copies it).

The templates hold the wording; this module fills in the numbers (from
:mod:`deepdispatch.report.stochastic_stats`) and the sentences whose wording depends on them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from deepdispatch import registry
from deepdispatch.report import rst
from deepdispatch.report.learning import LEARNERS, learning_sweep_frame
from deepdispatch.report.render import DASH, fmt_number
from deepdispatch.report.stochastic_format import (
    demand_name,
    demand_text,
    finite,
    money,
    ms,
    pct,
    plural,
    range_text,
)
from deepdispatch.report.stochastic_stats import (
    CI_TARGET_POINTS,
    HINDSIGHT,
    REFERENCE,
    case_means,
    method_stats,
    ordered,
    per_case,
    precision_stats,
    target_verdicts,
)
from deepdispatch.stochastic.scenarios import DemandModel

__all__ = ["LEARNING_TITLE", "learning_section", "stochastic_notes", "stochastic_readme_markdown"]

LEARNING_TITLE = "Does learning beat re-optimisation?"


# --- the learning section --------------------------------------------------------------------
def _num(x: float, fmt: str) -> str:
    return format(x, fmt) if np.isfinite(x) else "-"


def _learning_verdict(r: Any) -> str:
    """One learning method against the re-optimisers, in words (a row of the frame)."""
    name = registry.label(r.method)
    if not np.isfinite(r.vs_mpc):
        return f"{name}: no MPC rows on its cases."
    text = (f"{name}: {r.pct_mean:.2f}% of hindsight on {r.cases} case(s), "
            f"{r.vs_mpc:+,.2f} $/day against MPC; "
            f"ahead with its 95% interval on {r.above_mpc}, behind on {r.below_mpc}")
    if r.saa_cases:
        text += (f"; {r.vs_saa:+,.2f} $/day against MPC-SAA on its {r.saa_cases} case(s), "
                 f"ahead on {r.above_saa}, behind on {r.below_saa}")
    return text + "."


def _learning_row(r: Any) -> list[str]:
    """The learning table's cells of one method (a row of the frame)."""
    mpc = r.method == "mpc"
    return [rst.cell(registry.label(r.method)), str(r.cases), _num(r.pct_mean, ".2f"),
            "-" if mpc else _num(r.vs_mpc, "+,.2f"),
            "-" if mpc else f"{r.above_mpc} / {r.below_mpc}",
            _num(r.vs_saa, "+,.2f") if r.saa_cases else "-",
            f"{r.above_saa} / {r.below_saa} of {r.saa_cases}" if r.saa_cases else "-",
            _num(r.step_ms, ".1f"), _num(r.train_seconds, ".1f")]


def _sweep_context(sweep: pd.DataFrame) -> dict[str, Any] | None:
    """The learning section's sweep table (a frame of
    :func:`~deepdispatch.report.learning.learning_sweep_frame`): one row per learning
    method, per demand model its lead over MPC / MPC-SAA in points; None without rows."""
    if sweep.empty:
        return None
    demands = list(dict.fromkeys(sweep["demand"]))
    rows, everywhere = [], []
    for method, g in sweep.groupby("method", sort=False):
        by = g.set_index("demand")
        cells = [f"{_num(by.at[d, 'vs_mpc_points'], '+.2f')} / "
                 f"{_num(by.at[d, 'vs_saa_points'], '+.2f')}"
                 if d in by.index else "-" for d in demands]
        rows.append([rst.cell(registry.label(method)), *cells])
        saa = by.reindex(demands)["vs_saa_points"].to_numpy(dtype=float)
        if np.isfinite(saa).all() and (saa > 0).all():
            everywhere.append(registry.label(method))
    cases = int(sweep["cases"].max())
    return {"header": ["method", *[rst.cell(demand_name(d)) for d in demands]], "rows": rows,
            "cases": cases, "ahead_of_saa": everywhere}


def learning_section(frame: pd.DataFrame, sweep: pd.DataFrame | None = None) -> list[str]:
    """The page's section on whether learning beats re-optimisation, as reST lines.

    Every method of the frame is in its table; the learning ones, those that lose
    included, each get a sentence.

    Parameters
    ----------
    frame : pandas.DataFrame
        :func:`~deepdispatch.report.learning.learning_frame`.
    sweep : pandas.DataFrame, optional
        :func:`~deepdispatch.report.learning.learning_sweep_frame`, the same methods under
        each demand model of the dispersion sweep.

    Returns
    -------
    list[str]
        The section's lines, opening and closing with a blank line; empty without rows.
    """
    if frame.empty:
        return []
    learners = [r for r in frame.itertuples() if r.method in LEARNERS]
    ahead = [registry.label(r.method) for r in learners
             if np.isfinite(r.vs_mpc) and r.vs_mpc > 0 and r.above_mpc > r.below_mpc]
    text = rst.render("stochastic_learning.rst.j2", title=LEARNING_TITLE,
                      rows=[_learning_row(r) for r in frame.itertuples()],
                      verdicts=[_learning_verdict(r) for r in learners], ahead=ahead,
                      sweep=None if sweep is None else _sweep_context(sweep))
    # the section's lines open and close with a blank line, as rst.section's title does
    return ["", *text.splitlines(), ""]


# --- the page's sentences and tables ---------------------------------------------------------
def _method_sentence(r: Any, has_reference: bool) -> str:
    """One method's standing, in words (a row of :func:`method_stats`)."""
    label = registry.label(r.method)
    head = label + (
        " (the exact optimum of each day, known in advance: an upper bound)"
        if r.method == HINDSIGHT
        else ""
    )
    if finite(r.pct_mean):
        text = f"{head}: {pct(r.pct_mean)}% of hindsight on average over {plural(r.cases, 'case')}"
        if r.cases > 1 and pct(r.pct_min) == pct(r.pct_max):
            text += " (the same on every case)"
        elif r.cases > 1:
            text += (
                f" (per case from {pct(r.pct_min)}% on {r.case_min} "
                f"to {pct(r.pct_max)}% on {r.case_max})"
            )
    else:
        text = f"{head}: no % of hindsight ({plural(r.cases, 'case')}, no hindsight rows)"
    reference = registry.label(REFERENCE)
    if r.method == REFERENCE:
        text += "; the reference of the paired differences"
    elif has_reference and finite(r.diff_mean):
        text += (
            f"; mean paired difference to {reference} {money(r.diff_mean)} $/day, its 95% "
            f"interval above zero on {r.above} case(s), below zero on {r.below} and containing "
            f"zero on {r.contains}"
        )
        if r.no_interval:
            text += f" (no interval, a single day, on {r.no_interval})"
    elif has_reference:
        text += f"; no paired difference to {reference} (they share no case)"
    return text + "."


def _closest(stats: pd.DataFrame, f: pd.DataFrame) -> dict[str, Any] | None:
    """Which online method comes closest to hindsight, the next one, and where methods that
    ran on fewer cases stand against it on their cases; None without a % of hindsight."""
    online = stats[(stats["method"] != HINDSIGHT) & stats["pct_mean"].map(finite)]
    if online.empty:
        return None
    n = int(online["cases"].max())
    full = online[online["cases"] == n].sort_values("pct_mean", ascending=False, kind="stable")
    best = full.iloc[0]
    second = None
    if len(full) > 1:
        r = full.iloc[1]
        second = {"method": registry.label(r.method), "pct": pct(r.pct_mean),
                  "behind": fmt_number(best.pct_mean - r.pct_mean)}
    fewer = []
    best_cases = set(f.loc[f["method"] == best.method, "case"])
    for r in online[online["cases"] < n].itertuples():
        cases = [c for c in f.loc[f["method"] == r.method, "case"].unique() if c in best_cases]
        ours, theirs = case_means(f, r.method, cases), case_means(f, best.method, cases)
        if not cases or not (finite(ours) and finite(theirs)):
            continue
        where = "ahead of" if ours > theirs else ("level with" if ours == theirs else "behind")
        fewer.append({"method": registry.label(r.method), "cases": r.cases, "ours": pct(ours),
                      "theirs": pct(theirs), "where": where})
    return {"cases": plural(n, "case"), "n": n, "method": registry.label(best.method),
            "pct": pct(best.pct_mean), "regret": fmt_number(100 - best.pct_mean),
            "runner_up": second, "fewer": fewer}


def _group_rows(
    f: pd.DataFrame, methods: list[str], key: str, levels: list[Any]
) -> list[list[str]]:
    """One row per level of ``key`` (block or N): its cases, and the mean over them of each
    method's per-case % of hindsight; ``(k of n)`` where a method ran on fewer of them."""
    rows = []
    for level in levels:
        g = f[f[key] == level]
        n = int(g["case"].nunique())
        cells = [rst.cell(str(level)), str(n)]
        for m in methods:
            h = g[g["method"] == m]
            v = pd.to_numeric(h["pct_hindsight_mean"], errors="coerce")
            k = int(h["case"].nunique())
            text = pct(v.mean()) if v.notna().any() else DASH
            cells.append(rst.cell(text + (f" ({k} of {n})" if 0 < k < n else "")))
        rows.append(cells)
    return rows


def _precision_section(summary: pd.DataFrame) -> str:
    """The section on the test days for the target precision (:func:`precision_stats`)."""
    p = precision_stats(summary)
    short = p[p["within"] < p["cases"]]
    rows = [[rst.cell(registry.label(r.method)), f"{r.within} of {r.cases}",
             fmt_number(r.half_max), r.case_max, str(r.days), f"{r.days_needed:,}"]
            for r in p.itertuples()]
    return rst.render(
        "stochastic_precision.rst.j2", target=fmt_number(CI_TARGET_POINTS, 1), rows=rows,
        short=[registry.label(m) for m in short["method"]],
        short_count=plural(len(short), "method"),
        needed=f"{int(p['days_needed'].max()):,}" if len(short) else DASH,
    )


def _sweep(sweep: pd.DataFrame) -> dict[str, Any] | None:
    """The regret per method and demand model of the sweep; None for an empty sweep."""
    if sweep.empty:
        return None
    s = sweep.copy()
    s["case"] = s["case"].astype(str)
    s["regret"] = 100 - pd.to_numeric(s["pct_hindsight_mean"], errors="coerce")
    if "dispersion" in s.columns:
        order = (s[["demand", "dispersion"]].drop_duplicates("demand")
                 .sort_values("dispersion", ascending=False, kind="stable")["demand"].tolist())
    else:
        order = list(dict.fromkeys(s["demand"]))
    cases = list(dict.fromkeys(s["case"]))
    rows, changes = [], []
    for m in [m for m in ordered(s["method"]) if m != HINDSIGHT]:
        g = s[s["method"] == m]
        means = [g.loc[g["demand"] == d, "regret"].mean() for d in order]
        counts = [int(g.loc[g["demand"] == d, "case"].nunique()) for d in order]
        cells = [fmt_number(v) + (f" ({k} of {len(cases)})" if 0 < k < len(cases) else "")
                 for v, k in zip(means, counts, strict=True)]
        rows.append([rst.cell(registry.label(m)), *[rst.cell(c) for c in cells]])
        ok = [(d, v) for d, v in zip(order, means, strict=True) if finite(v)]
        if len(ok) >= 2:
            (d0, v0), (d1, v1) = ok[0], ok[-1]
            changes.append({"method": registry.label(m), "first": fmt_number(v0),
                            "first_demand": demand_name(d0), "last": fmt_number(v1),
                            "last_demand": demand_name(d1), "change": f"{v1 - v0:+.2f}"})
    return {"cases": plural(len(cases), "case"), "names": cases,
            "days": range_text(s["days"]) if "days" in s.columns else DASH,
            "demands": [rst.cell(demand_name(d)) for d in order], "rows": rows,
            "changes": changes}


def _sweep_section(sweep: pd.DataFrame | None) -> str:
    """The sweep's section; empty text without a sweep table."""
    return "" if sweep is None else rst.render("stochastic_sweep.rst.j2", sweep=_sweep(sweep))


# --- the page --------------------------------------------------------------------------------
def _overview(f: pd.DataFrame, stats: pd.DataFrame) -> dict[str, Any]:
    """The page's opening numbers: cases, days, methods, days without hindsight profit,
    runs not ok."""
    methods = stats["method"].tolist()
    zero = (
        pd.to_numeric(f["days_hindsight_zero"], errors="coerce").fillna(0).groupby(f["case"]).max()
    )
    return {
        "cases": plural(int(f["case"].nunique()), "case"),
        "days": range_text(f.groupby("case")["days"].max()),
        "methods": plural(len(methods), "method"),
        "labels": [registry.label(m) for m in methods],
        "zero_days": int(zero.sum()),
        "zero_cases": int((zero > 0).sum()),
        "not_ok": [f"{registry.label(r.method)} {r.not_ok}"
                   for r in stats[stats["not_ok"] > 0].itertuples()],
    }


def stochastic_notes(summary: pd.DataFrame, sweep: pd.DataFrame | None = None,
                     learning: pd.DataFrame | None = None) -> str:
    """The stage's page (reStructuredText).

    Cases and days; each method's mean % of hindsight, its range over cases and its paired
    difference to MPC; the online method closest to hindsight; the stage's targets
    (:func:`target_verdicts`); the precision of the estimates (:func:`precision_stats`);
    decision times; % of hindsight by block and by N; with ``sweep``, the regret per method
    and demand model. Every number is read from the frames given.

    Parameters
    ----------
    summary : pandas.DataFrame
        :func:`deepdispatch.stochastic.summary.summary_frame` (or
        :func:`~deepdispatch.report.stochastic_stats.read_summary`).
    sweep : pandas.DataFrame, optional
        :func:`~deepdispatch.stochastic.summary.sweep_frame` (or
        :func:`~deepdispatch.report.stochastic_stats.read_sweep`).
    learning : pandas.DataFrame, optional
        :func:`deepdispatch.report.learning.learning_frame`, the section on whether learning
        beats re-optimisation (:func:`learning_section`).

    Returns
    -------
    str
        The page, rendered from ``stochastic_notes.rst.j2``.
    """
    f = per_case(summary)
    if f.empty:
        return rst.render("stochastic_notes.rst.j2", empty=True, sweep=_sweep_section(sweep))
    stats = method_stats(summary)
    methods = stats["method"].tolist()
    has_reference = REFERENCE in methods
    verdicts = target_verdicts(summary)
    blocks = [b for b in registry.BLOCK_ORDER if b in set(f["block"])] + sorted(
        set(f["block"].astype(str)) - set(registry.BLOCK_ORDER)
    )
    sizes = sorted({int(x) for x in f["N"] if finite(x)})
    return rst.render(
        "stochastic_notes.rst.j2",
        empty=False,
        overview=_overview(f, stats),
        standing=[_method_sentence(r, has_reference) for r in stats.itertuples()],
        has_reference=has_reference,
        closest=_closest(stats, f),
        targets=[verdicts[k]["text"] for k in ("plan", "mpc")],
        learning=("\n".join(learning_section(learning, learning_sweep_frame(sweep)))
                  if learning is not None else ""),
        precision=_precision_section(summary),
        times=[[rst.cell(registry.label(r.method)), str(r.cases), ms(r.seconds_mean),
                ms(r.seconds_max)] for r in stats.itertuples()],
        method_cells=[rst.cell(registry.label(m)) for m in methods],
        by_block=_group_rows(f, methods, "block", blocks),
        by_size=_group_rows(f, methods, "N", sizes),
        sweep=_sweep_section(sweep),
    )


# --- the README block ------------------------------------------------------------------------
def _readme_row(r: Any, has_reference: bool) -> list[str]:
    """The README table's cells of one method (a row of :func:`method_stats`)."""
    share = (f"{pct(r.pct_mean)} [{pct(r.pct_min)}, {pct(r.pct_max)}]"
             if finite(r.pct_mean) else DASH)
    if r.method == REFERENCE:
        diff, count = "0 (reference)", DASH
    elif has_reference and finite(r.diff_mean):
        diff, count = money(r.diff_mean), f"{r.above} / {r.below}"
    else:
        diff = count = DASH
    return [registry.label(r.method), str(r.cases), share, diff, count, ms(r.seconds_mean)]


def stochastic_readme_markdown(
    summary: pd.DataFrame,
    days: int | None = None,
    demand: Mapping[str, Any] | DemandModel | None = None,
) -> str:
    """The README's ``stochastic`` block (Markdown).

    One sentence (cases, test days per case, the demand model), then one row per method:
    cases, mean % of hindsight [min, max over cases], mean paired difference to MPC
    ($/day), cases whose 95% interval of that difference lies above / below zero, mean
    decision time per step (ms).

    Parameters
    ----------
    summary : pandas.DataFrame
        The stage's summary (:func:`~deepdispatch.report.stochastic_stats.read_summary`).
    days : int, optional
        The configured pilot's test days per case (stochastic.test_days; Stein's two-stage
        rule adds days to a case, never removes any); the sentence states the summary's, and
        says so where a case has fewer (a summary of another run).
    demand : Mapping[str, Any] or DemandModel, optional
        The demand model (:func:`~deepdispatch.report.stochastic_format.demand_text`),
        Poisson when None.

    Returns
    -------
    str
        The block, rendered from ``stochastic_readme.md.j2``.
    """
    f = per_case(summary)
    stats = method_stats(summary)
    n = int(f["case"].nunique())
    case_days = f.groupby("case")["days"].max()
    days_text = range_text(case_days) if n else (str(days) if days else DASH)
    other_run = bool(days is not None and n and int(case_days.min()) < int(days))
    has_reference = REFERENCE in set(stats["method"])
    return rst.render(
        "stochastic_readme.md.j2", cases=plural(n, "case"), days=days_text,
        demand=demand_text(demand), asked=int(days) if other_run else None,
        rows=[_readme_row(r, has_reference) for r in stats.itertuples()],
    )
