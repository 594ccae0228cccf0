"""The study's result tables (and ours), built from the evaluation frames.

Builders (``*_table``) turn the evaluation frames of :mod:`deepdispatch.evaluate` into
:class:`deepdispatch.report.render.Table` objects (rendered there to CSV, Markdown, LaTeX
and HTML); every number in them comes from results or from the study's transcribed
figures. Methods are named by their registry labels (:func:`deepdispatch.registry.label`).
Here: profit and gap in the study's layout, the study's recipe, M3 N5, compute cost, the
gap summary and the replay check. The tables of the experimental setup (action space,
hyperparameters) are in :mod:`deepdispatch.report.setup_tables`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from deepdispatch import registry
from deepdispatch.agents.profiles import HYPER_CLASSES, PAPER_SUFFIX
from deepdispatch.evaluate import (
    StudyFigures,
    study_layout,
    study_values,
)
from deepdispatch.registry import block_rank
from deepdispatch.registry import label as method_label
from deepdispatch.report.render import DASH, Table, fmt_number

__all__ = [
    "profit_layout_table",
    "gap_layout_table",
    "recipe_gap_table",
    "m3n5_table",
    "cost_table",
    "gap_summary_table",
    "replay_table",
]

# --- builders ------------------------------------------------------------------------------
def _layout_body(wide: pd.DataFrame, digits: int, std_shown: bool) -> pd.DataFrame:
    """Display strings of a :func:`study_layout` frame (N, quantity) -> 'N = n' / 'ours'."""
    Ns = list(dict.fromkeys(n for n, _ in wide.columns))
    qs = [q for q in dict.fromkeys(q for _, q in wide.columns) if q != "ours_std"]
    cols, data = [], {}
    for n in Ns:
        for q in qs:
            if q == "ours":
                std = (wide[(n, "ours_std")]
                       if std_shown and (n, "ours_std") in wide.columns else None)
                vals = [fmt_number(v, digits, None if std is None else std.iloc[i])
                        for i, v in enumerate(wide[(n, q)])]
            else:
                vals = [fmt_number(v, digits) for v in wide[(n, q)]]
            cols.append((f"N = {n}", q))
            data[(f"N = {n}", q)] = vals
    body = pd.DataFrame(data, index=wide.index)
    body.columns = pd.MultiIndex.from_tuples(cols)
    body.index = pd.MultiIndex.from_tuples(
        [(f"M = {m}", b) for m, b in wide.index], names=["", "block"]
    ) if len(wide.index) else body.index
    return body


def _layout_data(wide: pd.DataFrame) -> pd.DataFrame:
    data = wide.copy()
    data.columns = [f"N{n}_{q}" for n, q in wide.columns]
    return data.reset_index()


def profit_layout_table(stats: pd.DataFrame, method: str,
                        study: StudyFigures | None = None) -> Table:
    """Operating profit of one method in the study's layout, the study's values beside.

    Parameters
    ----------
    stats : pandas.DataFrame
        :func:`deepdispatch.evaluate.run_stats` output.
    method : str
        The method.
    study : StudyFigures, optional
        The study's figures, for its published profits.

    Returns
    -------
    Table
        ``profit_{method}``: rows (M, block), columns (N, ours / study).
    """
    s = stats[stats["method"] == method]
    sv = study_values(study, "profit", method)
    multi = bool((s["n_runs"] > 1).any())
    wide = study_layout(s, "profit_mean", sv, std="profit_std" if multi else None)
    key = f"profit_{method}"
    ref = (study.table_ref(key)
           if study is not None and key in study.meta.get("tables", {}) else None)
    notes = ["Operating profit in dollars per episode (SPEC section 4)."]
    if multi:
        notes.append("Ours: mean \u00b1 sample standard deviation over seeds.")
    if sv is not None:
        notes.append(f"Study: {ref or study.citation}. Our demand and price inputs differ from the "
                     "study's, so absolute profits differ; compare gaps.")
    else:
        notes.append("The study published no figures for this method.")
    return Table(
        name=key,
        title=f"Operating profit ($) of {method_label(method)}",
        data=_layout_data(wide),
        body=_layout_body(wide, 2, multi),
        notes=notes,
    )


def gap_layout_table(gaps: pd.DataFrame, method: str, study: StudyFigures | None = None) -> Table:
    """Optimality gap (percent) of one method in the study's layout, the study's beside.

    Parameters
    ----------
    gaps : pandas.DataFrame
        :func:`deepdispatch.evaluate.gap_table` output.
    method : str
        The method.
    study : StudyFigures, optional
        The study's figures, for its published gaps.

    Returns
    -------
    Table
        ``gap_{method}``: rows (M, block), columns (N, ours / study).
    """
    g = gaps[gaps["method"] == method]
    sv = study_values(study, "gap", method)
    multi = bool((g["n_runs"] > 1).any())
    wide = study_layout(g, "gap_percent_mean", sv, std="gap_percent_std" if multi else None)
    key = f"gap_{method}"
    ref = (study.table_ref(key)
           if study is not None and key in study.meta.get("tables", {}) else None)
    notes = ["Optimality gap (OPT - method) / OPT in percent, per case."]
    if len(g):
        notes.append(
            f"Ours over {int(g['gap_percent_mean'].notna().sum())} case(s): mean "
            f"{fmt_number(g['gap_percent_mean'].mean())}%, max "
            f"{fmt_number(g['gap_percent_mean'].max())}%."
        )
    if multi:
        notes.append("Ours: mean \u00b1 sample standard deviation over seeds.")
    if sv is not None:
        notes.append(f"Study: {ref or study.citation}.")
    return Table(
        name=key,
        title=f"Optimality gap (%) of {method_label(method)} with respect to OPT",
        data=_layout_data(wide),
        body=_layout_body(wide, 2, multi),
        notes=notes,
    )


def recipe_gap_table(gaps: pd.DataFrame, method: str, study: StudyFigures | None = None) -> Table:
    """The study's published gap, the study's recipe run here and our profile, per case.

    The study's published gap | the study's recipe run here (``{method}_paper``) | our
    profile (``method``), per case in the study's layout (mean over seeds).

    Parameters
    ----------
    gaps : pandas.DataFrame
        :func:`deepdispatch.evaluate.gap_table` output.
    method : str
        The method (its configured profile); its recipe is ``{method}_paper``.
    study : StudyFigures, optional
        The study's figures, for its published gaps.

    Returns
    -------
    Table
        ``gap_recipes_{method}``: rows (M, block), columns (N, study / study's recipe / ours).
    """
    recipe = f"{method}{PAPER_SUFFIX}"
    keys = ["M", "block", "N"]
    cases = gaps[gaps["method"].isin([method, recipe])][keys].drop_duplicates()
    sv = study_values(study, "gap", method)
    cols = {"study": sv.set_index(keys)["value"] if sv is not None else pd.Series(dtype=float)}
    for label, m in (("study's recipe", recipe), ("ours", method)):
        cols[label] = gaps[gaps["method"] == m].set_index(keys)["gap_percent_mean"]
    long = pd.DataFrame({k: v.reindex(pd.MultiIndex.from_frame(cases)) for k, v in cols.items()})
    wide = long.unstack("N").swaplevel(0, 1, axis=1)
    Ns = sorted({n for n, _ in wide.columns})
    quantities = list(cols)
    wide = wide.reindex(columns=pd.MultiIndex.from_product([Ns, quantities],
                                                           names=["N", "quantity"]))
    order = sorted(wide.index, key=lambda mb: (mb[0], block_rank(mb[1])))
    wide = wide.reindex(pd.MultiIndex.from_tuples(order, names=["M", "block"])) if order else wide
    body = pd.DataFrame({(f"N = {n}", q): [fmt_number(v) for v in wide[(n, q)]]
                         for n in Ns for q in quantities},
                        index=pd.MultiIndex.from_tuples([(f"M = {m}", b) for m, b in wide.index],
                                                        names=["", "block"])
                        if len(wide.index) else None)
    key = f"gap_{method}"
    ref = (study.table_ref(key)
           if study is not None and key in study.meta.get("tables", {}) else "not published")
    notes = ["Optimality gap (OPT - method) / OPT in percent.",
             f"study: the study's published gap of {method_label(method)} ({ref}).",
             f"study's recipe: {method_label(recipe)} run here (profile paper: the study's "
             "hyperparameter table, our choices where it is silent).",
             f"ours: {method_label(method)} with the configured profile."]
    for label, m in (("study's recipe", recipe), ("ours", method)):
        g = gaps[gaps["method"] == m]["gap_percent_mean"].dropna()
        if len(g):
            notes.append(f"{label}: mean {fmt_number(g.mean())}%, max {fmt_number(g.max())}% over "
                         f"{len(g)} case(s)"
                         + (" (mean over seeds)." if (gaps[gaps["method"] == m]["n_runs"] > 1).any()
                            else "."))
    if sv is not None and len(sv):
        notes.append(f"study: mean {fmt_number(sv['value'].mean())}%, max "
                     f"{fmt_number(sv['value'].max())}% over {len(sv)} case(s).")
    return Table(name=f"gap_recipes_{method}",
                 title=f"Optimality gap (%) of {method_label(method)}: the study's, its "
                 "recipe here, ours",
                 data=_layout_data(wide), body=body, notes=notes)


def m3n5_table(stats: pd.DataFrame, gaps: pd.DataFrame, study: StudyFigures | None = None,
               M: int = 3, N: int = 5) -> Table:
    """Single-agent vs multi-agent vs optimiser at one (M, N): profits and gaps, study beside.

    Parameters
    ----------
    stats : pandas.DataFrame
        :func:`deepdispatch.evaluate.run_stats` output.
    gaps : pandas.DataFrame
        :func:`deepdispatch.evaluate.gap_table` output.
    study : StudyFigures, optional
        The study's figures, for its published profits and gaps.
    M : int, default 3
        Vertiports.
    N : int, default 5
        Aircraft.

    Returns
    -------
    Table
        ``m{M}_n{N}_methods``: one row per block.
    """
    methods = [m for m in registry.names("grid", in_study=True) if m in set(stats["method"])]
    s = stats[(stats["M"] == M) & (stats["N"] == N)]
    g = gaps[(gaps["M"] == M) & (gaps["N"] == N)]
    blocks = sorted(set(s["block"]), key=block_rank)
    sp = (study.profits if study is not None
          else pd.DataFrame(columns=["method", "M", "N", "block", "profit_usd"]))
    sg = (study.gaps if study is not None
          else pd.DataFrame(columns=["method", "M", "N", "block", "gap_percent"]))

    def one(df, method, block, col):
        """The value of ``col`` of one method on one block at (M, N), or NaN.

        Parameters
        ----------
        df : pandas.DataFrame
            Ours or the study's rows.
        method : str
            The method.
        block : str
            The block.
        col : str
            The column.

        Returns
        -------
        float
            The first matching row's value; NaN without one.
        """
        v = df[(df["method"] == method) & (df["block"] == block)]
        if "M" in v.columns:
            v = v[(v["M"] == M) & (v["N"] == N)]
        return float(v[col].iloc[0]) if len(v) else np.nan

    data_rows, body_rows = [], []
    for b in blocks:
        d: dict[str, Any] = {"block": b}
        cells = []
        for m in methods:
            ours, pub = one(s, m, b, "profit_mean"), one(sp, m, b, "profit_usd")
            std = one(s, m, b, "profit_std")
            d[f"{m}_profit"], d[f"{m}_profit_std"], d[f"{m}_profit_study"] = ours, std, pub
            cells += [fmt_number(ours, 2, std), fmt_number(pub)]
        for m in methods:
            if m == "opt":
                continue
            ours, pub = one(g, m, b, "gap_percent_mean"), one(sg, m, b, "gap_percent")
            d[f"{m}_gap_percent"], d[f"{m}_gap_percent_study"] = ours, pub
            cells += [fmt_number(ours, 2, one(g, m, b, "gap_percent_std")), fmt_number(pub)]
        data_rows.append(d)
        body_rows.append(cells)
    cols = [(f"{method_label(m)} profit ($)", q) for m in methods for q in ("ours", "study")]
    cols += [(f"{method_label(m)} gap (%)", q) for m in methods if m != "opt"
             for q in ("ours", "study")]
    body = pd.DataFrame(body_rows, index=pd.Index(blocks, name="block"),
                        columns=pd.MultiIndex.from_tuples(cols) if cols else None)
    notes = [f"M = {M} vertiports, N = {N} aircraft; gap = (OPT - method) / OPT."]
    if study is not None:
        notes.append(f"Study: {study.table_ref('profit_m3_n5')} (profits) and "
                     f"{study.table_ref('gap_m3_n5')} (gaps).")
    if "sa_dqn" not in methods:
        notes.append("SA-DQN is not configured or produced no result for this case.")
    return Table(
        name=f"m{M}_n{N}_methods",
        title=f"Single-agent vs multi-agent DQN vs optimiser (M = {M}, N = {N})",
        data=pd.DataFrame(data_rows),
        body=body,
        notes=notes,
    )


def cost_table(stats: pd.DataFrame, study: StudyFigures | None = None) -> Table:
    """Computational cost per case: optimiser solve seconds vs agent training seconds.

    Where rollout rows exist, a column gives their rollout + local search seconds (spent
    after, and on top of, the training of the same network). Summary rows give the total
    and the mean per case, and the study's reported cost per case (no per-case times were
    published).

    Parameters
    ----------
    stats : pandas.DataFrame
        run_stats (train_seconds_mean, solve_seconds_mean).
    study : StudyFigures, optional
        The study's figures, for its reported costs (study.yaml ``costs``).

    Returns
    -------
    Table
        ``compute_cost``: rows (M, N, block), one column per method's seconds.
    """
    cols = [("opt", "solve_seconds_mean", "OPT solve (s)")]
    present = set(stats["method"])
    for m in HYPER_CLASSES:  # the trained algorithms, then their rollouts
        if m in present:
            cols.append((m, "train_seconds_mean", f"{method_label(m)} train (s)"))
        # a rollout row's solve_seconds are its rollout and local search, after training
        if f"{m}_rollout" in present:
            cols.append((f"{m}_rollout", "solve_seconds_mean",
                         f"{method_label(m)} rollout + search (s)"))
    case_rows = stats[CASE_COLS].drop_duplicates()
    case_rows = case_rows.assign(_b=case_rows["block"].map(lambda b: "{}{}".format(*block_rank(b))))
    case_rows = case_rows.sort_values(["M", "N", "_b"]).drop(columns="_b")
    data = case_rows.reset_index(drop=True).copy()
    for m, col, _ in cols:
        v = stats[stats["method"] == m].set_index("case")[col]
        data[f"{m}_{col.replace('_mean', '')}"] = data["case"].map(v)
    value_cols = [f"{m}_{c.replace('_mean', '')}" for m, c, _ in cols]
    body_rows = [[fmt_number(r[c], 1) for c in value_cols] for _, r in data.iterrows()]
    index = [(f"M = {r.M}", f"N = {r.N}", r.block) for r in data.itertuples()]
    totals = [fmt_number(data[c].sum(min_count=1), 1) for c in value_cols]
    means = [fmt_number(data[c].mean(), 1) for c in value_cols]
    body_rows += [totals, means]
    index += [("all cases", "", "total"), ("all cases", "", "mean per case")]
    notes = []
    if study is not None:
        costs = study.meta.get("costs", {})
        pub = []
        for m, _, _ in cols:
            c = costs.get(m)
            if c:
                secs = c.get("seconds_per_case")
                sign = {"about": "\u2248 ", "under": "< "}.get(c.get("relation"), "")
                pub.append(sign + fmt_number(secs, 0) if secs is not None else DASH)
                notes.append(f"Study, {method_label(m)}: {c.get('qualifier')} "
                             f"({c.get('hardware')}; {c.get('software')}).")
            else:
                pub.append(DASH)
        body_rows.append(pub)
        index.append(("study", "", "reported per case"))
        notes.append(f"Study: {study.citation}, section 'Experimental Configuration' and "
                     "Conclusion; it published no per-case times.")
    notes.insert(0, "Wall-clock seconds per run (mean over seeds for seeded methods), measured by "
                    "the producing rules.")
    if any(m.endswith("_rollout") for m, _, _ in cols):
        notes.insert(1, "Rollout + search: the rollout and local search of a trained network's "
                        "plan (rows 'DQN + rollout'), on top of that network's training time.")
    body = pd.DataFrame(body_rows, index=pd.MultiIndex.from_tuples(index, names=["", "", "block"]),
                        columns=[label for _, _, label in cols])
    return Table(name="compute_cost",
                 title="Computational cost: optimiser solve time vs agent training time",
                 data=data, body=body, notes=notes)


CASE_COLS = ["case", "M", "N", "block"]


def gap_summary_table(summary: pd.DataFrame, study: StudyFigures | None = None) -> Table:
    """Mean, max and min optimality gap per method, the study's figures beside.

    The mean with its 95% bootstrap interval over the runs, and the worst single run,
    where ``summary`` has the statistics over the runs.

    Parameters
    ----------
    summary : pandas.DataFrame
        :func:`deepdispatch.evaluate.gap_summary` output.
    study : StudyFigures, optional
        The study's figures, for the note on where its figures are published.

    Returns
    -------
    Table
        ``gap_summary``: one row per method.
    """
    rows = []
    has_runs = "gap_percent_ci_low" in summary.columns
    for r in summary.itertuples():
        sc = getattr(r, "study_cases", np.nan)
        row = [
            str(r.cases), DASH if pd.isna(sc) else str(int(sc)),
            fmt_number(r.gap_percent_mean),
            fmt_number(getattr(r, "study_gap_percent_mean", np.nan)),
        ]
        if has_runs:
            lo, hi = r.gap_percent_ci_low, r.gap_percent_ci_high
            row += [str(r.runs), str(r.seeds),
                    DASH if pd.isna(lo) else f"{fmt_number(lo)}\u2013{fmt_number(hi)}",
                    fmt_number(r.gap_percent_seed_std)]
        row += [
            fmt_number(r.gap_percent_max)
            + (f" ({r.case_max})" if isinstance(r.case_max, str) else ""),
            fmt_number(getattr(r, "study_gap_percent_max", np.nan)),
            fmt_number(r.gap_percent_min)
            + (f" ({r.case_min})" if isinstance(r.case_min, str) else ""),
            fmt_number(getattr(r, "study_gap_percent_min", np.nan)),
        ]
        if has_runs:
            worst = getattr(r, "case_run_max", None)
            seed = getattr(r, "seed_run_max", None)
            where = (f" ({worst}" + (f", seed {int(seed)})" if pd.notna(seed) else ")")
                     if isinstance(worst, str) else "")
            row.append(fmt_number(getattr(r, "gap_percent_run_max", np.nan)) + where)
        rows.append(row)
    cols = [("cases", "ours"), ("cases", "study"), ("mean gap (%)", "ours"),
            ("mean gap (%)", "study")]
    if has_runs:
        cols += [("runs", "ours"), ("seeds per case", "ours"), ("mean gap 95% CI (%)", "ours"),
                 ("std over seeds (%)", "ours")]
    cols += [("max gap (%)", "ours"), ("max gap (%)", "study"), ("min gap (%)", "ours"),
             ("min gap (%)", "study")]
    if has_runs:
        cols += [("worst run (%)", "ours")]
    body = pd.DataFrame(rows,
                        index=pd.Index([method_label(m) for m in summary["method"]], name="method"),
                        columns=pd.MultiIndex.from_tuples(cols))
    notes = ["Gap = (OPT - method) / OPT per case (mean over seeds), then mean / max / min "
             "over the cases."]
    if has_runs:
        notes.append("95% CI: percentile bootstrap (scipy.stats.bootstrap, 10,000 resamples, "
                     "seed 0) of the mean gap over the (case, seed) runs; std over seeds: the mean "
                     "over cases of each case's sample standard deviation over seeds (a dash with "
                     "one seed); worst run: the largest gap of a single (case, seed).")
    if study is not None:
        notes.append(f"Study: {study.citation}, text of section 'Multi-agent Deep Q-learning eVTOL "
                     f"Dispatch Algorithm' (MA-DQN, 36 cases) and {study.table_ref('gap_m3_n5')} "
                     "(SA-DQN, 3 cases); its figures are single runs. A study's-recipe row is "
                     "compared with the study's own figures of that method.")
    return Table(name="gap_summary",
                 title="Optimality gap per method: mean, max and min over the cases",
                 data=summary, body=body, notes=notes)


def replay_table(check: pd.DataFrame) -> Table:
    """The plan replay check as a table.

    Parameters
    ----------
    check : pandas.DataFrame
        :func:`deepdispatch.evaluate.replay_check` output.

    Returns
    -------
    Table
        ``replay_check``: one row per plan, indexed by (case, method).
    """
    body = pd.DataFrame(
        {
            "seed": [DASH if pd.isna(s) else str(int(s)) for s in check["seed"]],
            "replayed ($)": [fmt_number(v) for v in check["replayed_profit"]],
            "reported ($)": [fmt_number(v) for v in check["row_profit"]],
            "max diff ($)": [fmt_number(v, 6) for v in check["max_abs_diff"]],
            "ok": ["yes" if ok else "NO" for ok in check["ok"]],
        }
    )
    body.index = pd.MultiIndex.from_arrays([check["case"],
                                            [method_label(m) for m in check["method"]]],
                                           names=["case", "method"])
    return Table(name="replay_check",
                 title="Every plan replayed through the dynamics (SPEC section 4)",
                 data=check, body=body,
                 notes=["A plan passes when its replayed profit, the sum of its profit column and "
                        "its profit row agree to within a cent."])
