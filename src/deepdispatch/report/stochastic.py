"""Where each method stands under uncertain demand: the stochastic stage's page
of the report and its README block, stated from the stage's tables only.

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
  need for the target at the same day-to-day spread;
- :func:`stochastic_notes`: the reStructuredText page (rule ``report_stochastic``);
- :func:`stochastic_readme_markdown`: the README's ``stochastic`` block
  (``scripts/update_readme_status.py``).

Nothing is recomputed from the per-day rows and nothing is typed in: every number comes
from the summary (and the sweep) as the stage wrote them. Methods absent from the summary
are left out.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from deepdispatch import registry
from deepdispatch.report import rst
from deepdispatch.report.learning import learning_section
from deepdispatch.report.render import DASH, PM, fmt_number
from deepdispatch.stochastic.defaults import DEFAULTS
from deepdispatch.stochastic.scenarios import DemandModel

__all__ = [
    "SUMMARY_COLUMNS",
    "SWEEP_COLUMNS",
    "read_summary",
    "read_sweep",
    "method_stats",
    "target_verdicts",
    "precision_stats",
    "CI_TARGET_POINTS",
    "demand_text",
    "stochastic_notes",
    "stochastic_readme_markdown",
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
PLUS_MINUS = PM.strip()
# enough test days that every method's 95% interval of its mean % of hindsight on
# a case is within this many percentage points (the stage's stochastic.precision.halfwidth,
# which sets the days by Stein's two-stage rule)
CI_TARGET_POINTS = float(DEFAULTS["precision"]["halfwidth"])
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
    """``results/tables/stochastic_summary.csv``; ValueError naming the file and the
    columns it lacks."""
    frame = pd.read_csv(path)
    _check_columns(frame, SUMMARY_COLUMNS, str(path))
    return frame


def read_sweep(path: str | Path) -> pd.DataFrame:
    """``results/tables/stochastic_sweep.csv`` (header only when no sweep is configured);
    ValueError naming the file and the columns it lacks."""
    frame = pd.read_csv(path)
    _check_columns(frame, SWEEP_COLUMNS + (["pct_hindsight_mean"] if len(frame) else []), str(path))
    return frame


def _ordered(methods: Iterable[str]) -> list[str]:
    """Distinct methods in the registry's order (unregistered ones after, by name)."""
    return sorted(dict.fromkeys(methods), key=registry.rank)


def _per_case(summary: pd.DataFrame) -> pd.DataFrame:
    """The per-case rows (not ``all``), every optional column present (NaN if absent)."""
    _check_columns(summary, SUMMARY_COLUMNS, "stochastic summary")
    f = summary[summary["case"].astype(str) != "all"].copy()
    for c in OPTIONAL_COLUMNS:
        if c not in f.columns:
            f[c] = np.nan
    f["case"] = f["case"].astype(str)
    for c in ("M", "N", "days"):
        f[c] = pd.to_numeric(f[c], errors="coerce")
    return f.reset_index(drop=True)


def _finite(x: Any) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


# --- formatting ------------------------------------------------------------------------------
def _pct(x: Any) -> str:
    """A percentage with two decimals (no sign), or a dash."""
    return fmt_number(x, 2)


def _money(x: Any, digits: int = 2) -> str:
    """Signed dollars with thousands separators (``+1,234.50``, ``-200.00``), or a dash."""
    return f"{float(x):+,.{digits}f}" if _finite(x) else DASH


def _ms(x: Any) -> str:
    """Seconds as milliseconds with three decimals, or a dash."""
    return fmt_number(1000 * float(x), 3) if _finite(x) else DASH


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def _range_text(values: Iterable[Any], unit: str = "") -> str:
    """``100`` when every value is the same, ``30 to 100`` otherwise."""
    v = sorted({int(x) for x in values if _finite(x)})
    if not v:
        return DASH
    return f"{v[0]}{unit}" if len(v) == 1 else f"{v[0]} to {v[-1]}{unit}"


def demand_text(demand: Mapping[str, Any] | DemandModel | None = None) -> str:
    """The main run's demand model in words (``stochastic.demand`` of the configuration;
    None: the stage's default, Poisson)."""
    model = demand if isinstance(demand, DemandModel) else DemandModel.from_dict(dict(demand or {}))
    if model.distribution == "poisson":
        text = "Poisson demand"
    else:
        text = f"negative binomial demand (dispersion k = {model.dispersion:g})"
    if model.sigma > 0:
        text += f" with a lognormal shock per day (sd of its log {model.sigma:g})"
    return text + " around each instance's mean demand"


def _demand_name(label: str) -> str:
    """A sweep label in words: ``poisson`` -> Poisson, ``nb_k2_sigma0.2`` -> NB k = 2, sigma 0.2."""
    parts = str(label).split("_sigma")
    base = parts[0]
    name = (
        "Poisson"
        if base == "poisson"
        else (f"NB k = {base[4:]}" if base.startswith("nb_k") else base)
    )
    return name + (f", sigma {parts[1]}" if len(parts) > 1 else "")


# --- the numbers -----------------------------------------------------------------------------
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


def method_stats(summary: pd.DataFrame) -> pd.DataFrame:
    """One row per method (the stage's order), over the cases it ran on.

    Columns: method; cases; days (test days per case, the largest); seeds (the most of any
    case); pct_mean (the ``all`` row's pct_hindsight_mean: the mean over cases of each case's
    mean over days of 100 x profit / the day's hindsight profit; recomputed the same way
    where the summary has no ``all`` row), pct_min / case_min and pct_max / case_max (the
    range of the per-case means over cases); diff_mean (the mean over cases of the mean
    paired difference to MPC, $/day); above / below / contains: the cases on which that
    difference's 95% interval lies above zero, below zero, or contains zero; no_interval:
    cases with no interval (a single day); seconds_mean (mean over cases of the mean
    decision time per step) and seconds_max (the longest single step); not_ok (runs with a
    status other than ok/optimal).
    """
    f = _per_case(summary)
    allrows = (
        summary[summary["case"].astype(str) == "all"].drop_duplicates("method").set_index("method")
    )
    rows = []
    for m in _ordered(f["method"]):
        g = f[f["method"] == m]
        a = allrows.loc[m] if m in allrows.index else None

        def overall(col: str, how: str = "mean", a=a, g=g) -> float:
            if a is not None and col in a.index and _finite(a[col]):
                return float(a[col])
            v = pd.to_numeric(g[col], errors="coerce")
            return float(getattr(v, how)()) if v.notna().any() else float("nan")

        pct = pd.to_numeric(g["pct_hindsight_mean"], errors="coerce")
        has_pct = pct.notna().any()
        mean = pd.to_numeric(g[f"diff_{REFERENCE}_mean"], errors="coerce").to_numpy()
        half = pd.to_numeric(g[f"diff_{REFERENCE}_ci95"], errors="coerce").to_numpy()
        ok = np.isfinite(mean) & np.isfinite(half)
        rows.append(
            {
                "method": m,
                "cases": int(g["case"].nunique()),
                "days": int(g["days"].max()) if g["days"].notna().any() else 0,
                "seeds": int(pd.to_numeric(g["seeds"], errors="coerce").fillna(0).max()),
                "pct_mean": overall("pct_hindsight_mean"),
                "pct_min": float(pct.min()) if has_pct else np.nan,
                "case_min": g["case"].iloc[int(np.nanargmin(pct.to_numpy()))] if has_pct else None,
                "pct_max": float(pct.max()) if has_pct else np.nan,
                "case_max": g["case"].iloc[int(np.nanargmax(pct.to_numpy()))] if has_pct else None,
                "diff_mean": overall(f"diff_{REFERENCE}_mean"),
                "above": int((ok & (mean - half > 0)).sum()),
                "below": int((ok & (mean + half < 0)).sum()),
                "contains": int((ok & (mean - half <= 0) & (mean + half >= 0)).sum()),
                "no_interval": int((np.isfinite(mean) & ~np.isfinite(half)).sum()),
                "seconds_mean": overall("decision_seconds_mean"),
                "seconds_max": overall("decision_seconds_max", "max"),
                "not_ok": int(pd.to_numeric(g["not_ok"], errors="coerce").fillna(0).sum()),
            }
        )
    return pd.DataFrame(rows, columns=STATS_COLUMNS)


def _case_means(
    f: pd.DataFrame, method: str, cases: Iterable[str], col: str = "pct_hindsight_mean"
) -> float:
    """Mean over ``cases`` of a method's per-case ``col``."""
    g = f[(f["method"] == method) & f["case"].isin(list(cases))]
    v = pd.to_numeric(g[col], errors="coerce")
    return float(v.mean()) if v.notna().any() else float("nan")


def _missing_rows(head: str, absent: list[str]) -> dict[str, Any]:
    """The verdict of a target whose methods ``absent`` the summary lacks."""
    return {"verdict": UNKNOWN, "text": f"{head}: {UNKNOWN}; the summary has no rows of "
            + " and ".join(registry.label(m) for m in absent) + "."}


def target_verdicts(summary: pd.DataFrame) -> dict[str, dict[str, Any]]:
    """The stage's targets, each ``{"verdict": holds | does not hold | cannot be judged,
    "text": the sentence that says why, with the numbers}``.

    ``plan``: ``ma_dqn_stoch``'s mean profit above ``opt_plan``'s on every case on which
    both ran (on the same test days, so the difference of the means is the mean paired
    difference). ``mpc``: ``ma_dqn_stoch``'s mean paired difference to ``mpc`` over its
    cases (the ``all`` row's diff_mpc_mean) above zero.
    """
    f = _per_case(summary)
    stats = method_stats(summary).set_index("method")
    methods = set(f["method"])
    n_stage = int(f["case"].nunique())
    target = registry.label(TARGET)
    out: dict[str, dict[str, Any]] = {}

    # ahead of opt_plan on every case
    head = f"{target} ahead of {registry.label(PLAN)} on every case"
    absent = [m for m in (TARGET, PLAN) if m not in methods]
    if absent:
        out["plan"] = _missing_rows(head, absent)
    else:
        t = f[f["method"] == TARGET].set_index("case")["profit_mean"]
        p = f[f["method"] == PLAN].set_index("case")["profit_mean"]
        common = [c for c in t.index if c in p.index and _finite(t[c]) and _finite(p[c])]
        if not common:
            out["plan"] = {
                "verdict": UNKNOWN,
                "text": f"{head}: {UNKNOWN}; no case has the mean profit of both.",
            }
        else:
            margin = pd.Series({c: float(t[c]) - float(p[c]) for c in common})
            behind = margin[margin <= 0]
            k = len(common)
            scope = (
                f"{k} of the {n_stage} cases (those on which both ran)"
                if k < n_stage
                else f"all {k} cases"
            )
            worst = margin.idxmin()
            if behind.empty:
                text = (
                    f"{head}: {HOLDS}. Its mean profit is above {registry.label(PLAN)}'s on {scope}; mean "
                    "margin "
                    f"{_money(margin.mean())} $/day, smallest {_money(margin[worst])} $/day "
                    f"({worst})."
                )
            else:
                listed = ", ".join(
                    f"{c} ({_money(v)} $/day)" for c, v in behind.sort_values().items()
                )
                text = (
                    f"{head}: {FAILS}. Its mean profit is above {registry.label(PLAN)}'s on "
                    f"{k - len(behind)} of "
                    f"{k} cases and not on {len(behind)}: {listed}; mean margin over the {k} cases "
                    f"{_money(margin.mean())} $/day."
                )
            out["plan"] = {
                "verdict": FAILS if len(behind) else HOLDS,
                "text": text,
                "ahead": k - len(behind),
                "cases": k,
                "margin_mean": float(margin.mean()),
            }

    # ahead of mpc on average
    head = f"{target} ahead of {registry.label(REFERENCE)} on average"
    absent = [m for m in (TARGET, REFERENCE) if m not in methods]
    if absent:
        out["mpc"] = _missing_rows(head, absent)
    elif not _finite(stats.loc[TARGET, "diff_mean"]):
        out["mpc"] = {
            "verdict": UNKNOWN,
            "text": f"{head}: {UNKNOWN}; the summary has no paired difference "
            f"to {registry.label(REFERENCE)} (column diff_{REFERENCE}_mean).",
        }
    else:
        s = stats.loc[TARGET]
        cases = list(f.loc[f["method"] == TARGET, "case"].unique())
        d = float(s["diff_mean"])
        verdict = HOLDS if d > 0 else FAILS
        text = (
            f"{head}: {verdict}. Mean paired difference to {registry.label(REFERENCE)} over its "
            f"{_plural(len(cases), 'case')}: {_money(d)} $/day; its 95% interval lies above zero "
            "on "
            f"{int(s['above'])}, below zero on {int(s['below'])} and contains zero on "
            f"{int(s['contains'])}. "
            f"% of hindsight on the same cases: {_pct(_case_means(f, TARGET, cases))}% against "
            f"{registry.label(REFERENCE)}'s {_pct(_case_means(f, REFERENCE, cases))}%."
        )
        out["mpc"] = {"verdict": verdict, "text": text, "diff_mean": d}
    return out


def precision_stats(summary: pd.DataFrame, target: float = CI_TARGET_POINTS) -> pd.DataFrame:
    """One row per method with an interval (hindsight, always 100%, has none): cases (with
    a 95% half-width of the mean % of hindsight), within (those whose half-width is at most
    ``target`` points), half_max / case_max (the widest and its case), days (that case's
    test days) and days_needed: the days that case would need for ``target`` at the same
    day-to-day spread, ceil(days x (half_max / target)^2) (the usual projection from a
    pilot sample; the t quantile's small change with the days is ignored), or its own days
    when it is within ``target`` already."""
    f = _per_case(summary)
    rows = []
    for m in _ordered(f["method"]):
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


def _precision_section(summary: pd.DataFrame) -> list[str]:
    p = precision_stats(summary)
    L = rst.section(f"Precision: test days for {PLUS_MINUS}{fmt_number(CI_TARGET_POINTS, 1)} point")
    if p.empty:
        return L + ["No method has an interval of its % of hindsight (a single test day).", ""]
    short = p[p["within"] < p["cases"]]
    L += [
        rst.cell(
            f"The 95% interval of a case's mean % of hindsight should lie within {PLUS_MINUS}"
            f"{fmt_number(CI_TARGET_POINTS, 1)} percentage point; each case's test days are set "
            "for it from a pilot by Stein's two-stage rule (stochastic.precision), so a case "
            "outside it got the days its pilot asked for, at most max_days. Per method: the cases within it, "
            "the widest interval (half-width, points) and its case, and the test days that case "
            "would need at the same day-to-day spread (days x (half-width / "
            f"{fmt_number(CI_TARGET_POINTS, 1)})^2). "
            + ("Every method is within it on every case."
               if short.empty else
               f"{_plural(len(short), 'method')} ({', '.join(registry.label(m) for m in short['method'])}) "
               f"{'is' if len(short) == 1 else 'are'} not within it on every case; the largest "
               f"number of days needed is {int(p['days_needed'].max()):,}.")
        ),
        "",
    ]
    L += rst.list_table(
        ["method", "cases within", "widest (points)", "on", "days", "days needed"],
        [[rst.cell(registry.label(r.method)), f"{r.within} of {r.cases}", fmt_number(r.half_max), r.case_max,
          str(r.days), f"{r.days_needed:,}"] for r in p.itertuples()],
    )
    return L


# --- the page --------------------------------------------------------------------------------
def _method_sentence(r: Any, has_reference: bool) -> str:
    """One method's standing, in words (a row of :func:`method_stats`)."""
    label = registry.label(r.method)
    head = label + (
        " (the exact optimum of each day, known in advance: an upper bound)"
        if r.method == HINDSIGHT
        else ""
    )
    if _finite(r.pct_mean):
        text = (
            f"{head}: {_pct(r.pct_mean)}% of hindsight on average over {_plural(r.cases, 'case')}"
        )
        if r.cases > 1 and _pct(r.pct_min) == _pct(r.pct_max):
            text += " (the same on every case)"
        elif r.cases > 1:
            text += (
                f" (per case from {_pct(r.pct_min)}% on {r.case_min} "
                f"to {_pct(r.pct_max)}% on {r.case_max})"
            )
    else:
        text = f"{head}: no % of hindsight ({_plural(r.cases, 'case')}, no hindsight rows)"
    if r.method == REFERENCE:
        text += "; the reference of the paired differences"
    elif has_reference and _finite(r.diff_mean):
        text += (
            f"; mean paired difference to {registry.label(REFERENCE)} {_money(r.diff_mean)} $/day, its 95% "
            "interval "
            f"above zero on {r.above} case(s), below zero on {r.below} and containing zero on "
            f"{r.contains}"
        )
        if r.no_interval:
            text += f" (no interval, a single day, on {r.no_interval})"
    elif has_reference:
        text += f"; no paired difference to {registry.label(REFERENCE)} (they share no case)"
    return rst.cell(text + ".")


def _closest(stats: pd.DataFrame, f: pd.DataFrame) -> list[str]:
    """Sentences: which online method comes closest to hindsight, and where methods that
    ran on fewer cases stand against it on their cases."""
    online = stats[(stats["method"] != HINDSIGHT) & stats["pct_mean"].map(_finite)]
    if online.empty:
        return ["No online method has a % of hindsight (the summary has no hindsight rows).", ""]
    n = int(online["cases"].max())
    full = online[online["cases"] == n].sort_values("pct_mean", ascending=False, kind="stable")
    best = full.iloc[0]
    text = (
        f"Among the online methods (all but hindsight) that ran on all {_plural(n, 'case')}, "
        f"{registry.label(best.method)} comes closest to hindsight: {_pct(best.pct_mean)}% on average (a "
        "regret of "
        f"{fmt_number(100 - best.pct_mean)} points)."
    )
    if len(full) > 1:
        second = full.iloc[1]
        text += (
            f" Next: {registry.label(second.method)}, {_pct(second.pct_mean)}% "
            f"({fmt_number(best.pct_mean - second.pct_mean)} points behind)."
        )
    L = [rst.cell(text), ""]
    best_cases = set(f.loc[f["method"] == best.method, "case"])
    for r in online[online["cases"] < n].itertuples():
        cases = [c for c in f.loc[f["method"] == r.method, "case"].unique() if c in best_cases]
        ours, theirs = _case_means(f, r.method, cases), _case_means(f, best.method, cases)
        if not cases or not (_finite(ours) and _finite(theirs)):
            continue
        where = "ahead of" if ours > theirs else ("level with" if ours == theirs else "behind")
        L += [
            rst.cell(
                f"{registry.label(r.method)} ran on {r.cases} of the {n} cases only; on them it reaches "
                f"{_pct(ours)}% "
                f"of hindsight against {_pct(theirs)}% for {registry.label(best.method)}, {where} it."
            ),
            "",
        ]
    return L


def _group_table(
    f: pd.DataFrame, methods: list[str], key: str, levels: list[Any], name: str
) -> list[str]:
    """A list-table: one row per level of ``key`` (block or N), the mean over its cases of
    each method's per-case % of hindsight; ``(k of n)`` where a method ran on fewer of them."""
    rows = []
    for level in levels:
        g = f[f[key] == level]
        n = int(g["case"].nunique())
        cells = [rst.cell(str(level)), str(n)]
        for m in methods:
            h = g[g["method"] == m]
            v = pd.to_numeric(h["pct_hindsight_mean"], errors="coerce")
            k = int(h["case"].nunique())
            cell = _pct(v.mean()) if v.notna().any() else DASH
            cells.append(rst.cell(cell + (f" ({k} of {n})" if 0 < k < n else "")))
        rows.append(cells)
    return rst.list_table([name, "cases", *[rst.cell(registry.label(m)) for m in methods]], rows)


def _sweep_section(sweep: pd.DataFrame) -> list[str]:
    L = rst.section("Regret under more dispersed demand (the sweep)")
    if sweep is None or sweep.empty:
        return L + ["No dispersion sweep was configured: the sweep table has no rows.", ""]
    s = sweep.copy()
    s["case"] = s["case"].astype(str)
    s["regret"] = 100 - pd.to_numeric(s["pct_hindsight_mean"], errors="coerce")
    if "dispersion" in s.columns:
        order = (
            s[["demand", "dispersion"]]
            .drop_duplicates("demand")
            .sort_values("dispersion", ascending=False, kind="stable")["demand"]
            .tolist()
        )
    else:
        order = list(dict.fromkeys(s["demand"]))
    cases = list(dict.fromkeys(s["case"]))
    days = _range_text(s["days"]) if "days" in s.columns else DASH
    L += [
        rst.cell(
            "Regret = 100 - % of hindsight, in points: for each method and demand model, the mean "
            "over the "
            f"sweep's {_plural(len(cases), 'case')} ({', '.join(cases)}) of the per-case mean of "
            "ratios, "
            f"{days} test days per case and demand model (the main run's days for its own demand "
            "model). "
            "Demand models from the least to the most dispersed (NB: negative binomial with "
            "dispersion k, "
            "variance mean + mean^2 / k)."
        ),
        "",
    ]
    methods = [m for m in _ordered(s["method"]) if m != HINDSIGHT]
    rows, bullets = [], []
    for m in methods:
        g = s[s["method"] == m]
        means = [g.loc[g["demand"] == d, "regret"].mean() for d in order]
        counts = [int(g.loc[g["demand"] == d, "case"].nunique()) for d in order]
        cells = [
            fmt_number(v) + (f" ({k} of {len(cases)})" if 0 < k < len(cases) else "")
            for v, k in zip(means, counts, strict=True)
        ]
        rows.append([rst.cell(registry.label(m)), *[rst.cell(c) for c in cells]])
        ok = [(d, v) for d, v in zip(order, means, strict=True) if _finite(v)]
        if len(ok) >= 2:
            (d0, v0), (d1, v1) = ok[0], ok[-1]
            text = (
                f"{registry.label(m)}: {fmt_number(v0)} points under {_demand_name(d0)}, {fmt_number(v1)} "
                "under "
                f"{_demand_name(d1)} ({v1 - v0:+.2f})."
            )
            bullets.append(f"- {rst.cell(text)}")
    L += rst.list_table(["method", *[rst.cell(_demand_name(d)) for d in order]], rows)
    if bullets:
        L += bullets + [""]
    return L


def stochastic_notes(summary: pd.DataFrame, sweep: pd.DataFrame | None = None,
                     learning: pd.DataFrame | None = None) -> str:
    """The stage's page (reStructuredText): cases and days; each method's mean % of
    hindsight, its range over cases and its paired difference to MPC; the online method
    closest to hindsight; the stage's targets (:func:`target_verdicts`); the precision of
    the estimates (:func:`precision_stats`); decision times; %
    of hindsight by block and by N; with ``sweep``, the regret per method and demand model.

    ``summary``: :func:`deepdispatch.stochastic.summary.summary_frame` (or
    :func:`read_summary`); ``sweep``: :func:`~deepdispatch.stochastic.summary.sweep_frame`
    (or :func:`read_sweep`); ``learning``: :func:`deepdispatch.report.learning.learning_frame`,
    the section on whether learning beats re-optimisation. Every number is read from them.
    """
    title = "Uncertain demand: online dispatch on sampled days"
    L = [title, "=" * len(title), ""]
    f = _per_case(summary)
    if f.empty:
        L += ["The stochastic summary has no rows: the stage has not run on any case.", ""]
        if sweep is not None:
            L += _sweep_section(sweep)
        return "\n".join(L).rstrip() + "\n"
    stats = method_stats(summary)
    methods = stats["method"].tolist()
    n = int(f["case"].nunique())
    days_case = f.groupby("case")["days"].max()
    has_reference = REFERENCE in methods
    L += [
        rst.cell(
            f"{_plural(n, 'case')}, {_range_text(days_case)} sampled test days per case; "
            f"{_plural(len(methods), 'method')} ({', '.join(registry.label(m) for m in methods)}), every "
            "one on the "
            "same days of a case (common random numbers), from the deterministic optimum's initial "
            "placement."
        ),
        "",
        rst.cell(
            "% of hindsight of a method on a case: the mean over the case's test days of 100 x its "
            "profit / the "
            "day's hindsight profit (a mean of ratios). Its mean below is the mean over cases of "
            "these per-case "
            "means of ratios (the summary's rows 'all'); its range, the smallest and largest "
            "per-case mean. "
            "Difference to MPC: paired, the mean over days of the method's profit minus MPC's on "
            "the same day, "
            "in dollars per day, with its 95% Student-t interval over days. A seeded method's "
            "profit on a day "
            "is its mean over seeds."
        ),
        "",
    ]
    zero = (
        pd.to_numeric(f["days_hindsight_zero"], errors="coerce").fillna(0).groupby(f["case"]).max()
    )
    if zero.sum() > 0:
        L += [
            rst.cell(
                f"{int(zero.sum())} day(s) with a hindsight profit of 0 (on "
                f"{int((zero > 0).sum())} case(s)) "
                "are left out of the ratios."
            ),
            "",
        ]
    bad = stats[stats["not_ok"] > 0]
    if len(bad):
        L += [
            rst.cell(
                "Runs whose status is neither ok nor optimal: "
                + ", ".join(f"{registry.label(r.method)} {r.not_ok}" for r in bad.itertuples())
                + "."
            ),
            "",
        ]

    L += rst.section("Where each method stands")
    L += [f"- {_method_sentence(r, has_reference)}" for r in stats.itertuples()] + [""]
    if not has_reference:
        L += ["The summary has no MPC rows: no paired differences to MPC.", ""]

    L += rst.section("Closest to hindsight")
    L += _closest(stats, f)

    L += rst.section("Targets of the uncertain-demand stage")
    verdicts = target_verdicts(summary)
    L += [f"- {rst.cell(verdicts[k]['text'])}" for k in ("plan", "mpc")] + [""]

    if learning is not None:
        L += learning_section(learning)

    L += _precision_section(summary)

    L += rst.section("Decision time per step")
    L += [
        rst.cell(
            "Wall time of one step's decision in milliseconds: the mean over cases of each case's "
            "mean per "
            "step, and the longest single step on any case and day. Hindsight: its solve of the "
            "whole day, "
            "spread over the day's steps (its max: the whole solve)."
        ),
        "",
    ]
    L += rst.list_table(
        ["method", "cases", "mean (ms)", "max (ms)"],
        [
            [rst.cell(registry.label(r.method)), str(r.cases), _ms(r.seconds_mean), _ms(r.seconds_max)]
            for r in stats.itertuples()
        ],
    )

    L += rst.section("% of hindsight by demand block")
    L += [
        rst.cell(
            "Mean over the cases of each block of the per-case mean % of hindsight; (k of n): the "
            "method ran "
            "on k of the block's n cases."
        ),
        "",
    ]
    blocks = [b for b in registry.BLOCK_ORDER if b in set(f["block"])] + sorted(
        set(f["block"].astype(str)) - set(registry.BLOCK_ORDER)
    )
    L += _group_table(f, methods, "block", blocks, "block")

    L += rst.section("% of hindsight by fleet size N")
    L += [
        rst.cell("Mean over the cases of each fleet size N of the per-case mean % of hindsight."),
        "",
    ]
    L += _group_table(f, methods, "N", sorted({int(x) for x in f["N"] if _finite(x)}), "N")

    if sweep is not None:
        L += _sweep_section(sweep)
    return "\n".join(L).rstrip() + "\n"


# --- the README block ------------------------------------------------------------------------
def stochastic_readme_markdown(
    summary: pd.DataFrame,
    days: int | None = None,
    demand: Mapping[str, Any] | DemandModel | None = None,
) -> str:
    """The README's ``stochastic`` block (Markdown): one sentence (cases, test days per case,
    the demand model: :func:`demand_text`, Poisson when None), then one row per method:
    cases, mean % of hindsight [min, max over cases], mean paired difference to MPC
    ($/day), cases whose 95% interval of that difference lies above / below zero, mean
    decision time per step (ms).

    ``days``: the configured pilot's test days per case (stochastic.test_days; Stein's
    two-stage rule adds days to a case, never removes any); the sentence states the
    summary's, and says so where a case has fewer (a summary of another run).
    """
    f = _per_case(summary)
    stats = method_stats(summary)
    n = int(f["case"].nunique())
    days_text = _range_text(f.groupby("case")["days"].max()) if n else (str(days) if days else DASH)
    other_run = bool(days is not None and n and int(f.groupby("case")["days"].max().min()) < int(days))
    L = [
        "Results of `snakemake --cores 2 stochastic` (generated by "
        "`scripts/update_readme_status.py`; "
        "do not edit by hand).",
        "",
        f"Online dispatch on {_plural(n, 'case')}, {days_text} sampled test days per case, "
        f"{demand_text(demand)}; "
        "every method on the same days, % of hindsight = the mean over cases of each case's mean "
        "over days "
        "of profit / that day's exact optimum in hindsight."
        + (
            f" The configuration asks for at least {int(days)} test days per case: this summary is of "
            "another run."
            if other_run
            else ""
        ),
        "",
        "| method | cases | mean % of hindsight [min, max over cases] | mean difference to MPC "
        "($/day) | "
        "cases ahead of / behind MPC (95% CI) | mean decision time per step (ms) |",
        "|:---|---:|---:|---:|---:|---:|",
    ]
    has_reference = REFERENCE in set(stats["method"])
    for r in stats.itertuples():
        pct = (
            f"{_pct(r.pct_mean)} [{_pct(r.pct_min)}, {_pct(r.pct_max)}]"
            if _finite(r.pct_mean)
            else DASH
        )
        if r.method == REFERENCE:
            diff, count = "0 (reference)", DASH
        elif has_reference and _finite(r.diff_mean):
            diff, count = _money(r.diff_mean), f"{r.above} / {r.below}"
        else:
            diff = count = DASH
        L.append(
            f"| {registry.label(r.method)} | {r.cases} | {pct} | {diff} | {count} | {_ms(r.seconds_mean)} |"
        )
    return "\n".join(L) + "\n"
