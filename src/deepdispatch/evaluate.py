"""Evaluation of the profit table: optimality gaps and the study's table layout.

Inputs are the collected profit rows of ``results/tables/profit.csv`` (SPEC section 8:
one row per case, method and seed). Everything here is pure pandas on those rows, so the
report stage and the tests share one implementation.

- :func:`run_stats`: mean and standard deviation over seeds per (case, method).
- :func:`gap_table`: optimality gap ``(opt - method) / opt`` per case and method, in
  percent, mean and standard deviation over seeds.
- :func:`gap_summary`: mean, max and min gap per method over the cases it ran on.
- :func:`study_layout`: a per-case value laid out as the study's tables (rows M x block,
  columns N), optionally with the study's published value beside ours.
- :func:`load_study`: the study's published figures shipped in ``resources/study``.
- :func:`replay_check`: replay every plan through the dynamics and compare profits.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from deepdispatch import plans
from deepdispatch.registry import block_rank
from deepdispatch.registry import rank as method_rank
from deepdispatch.results import study_method

__all__ = [
    "CENT",
    "StudyFigures",
    "load_study",
    "sort_cases",
    "run_stats",
    "gap_table",
    "gap_summary",
    "study_layout",
    "study_values",
    "replay_check",
    "failed_replays",
    "ReplayCheckError",
]

CENT = 0.01  # replay tolerance: a plan disagreeing by a cent or more fails
CASE_KEYS = ["case", "M", "N", "block"]


def sort_cases(df: pd.DataFrame, extra: Iterable[str] = ()) -> pd.DataFrame:
    """Sort rows by M, N, block (study order), then the ``extra`` columns.

    Parameters
    ----------
    df : pandas.DataFrame
        Rows with M, N and block columns (and the ``extra`` ones).
    extra : Iterable[str], default ()
        Further columns to sort by, after M, N and block.

    Returns
    -------
    pandas.DataFrame
        The rows of ``df`` in that order, with a fresh index.
    """
    key = df["block"].map(lambda b: "{}{}".format(*block_rank(b)))
    return (
        df.assign(_block=key)
        .sort_values(["M", "N", "_block", *extra], kind="stable")
        .drop(columns="_block")
        .reset_index(drop=True)
    )


# --- the study's published figures ---------------------------------------------------
@dataclass(frozen=True)
class StudyFigures:
    """The study's published numbers (``resources/study``), transcribed with citation.

    Attributes
    ----------
    profits : pandas.DataFrame
        case, M, N, block, method, profit_usd, table (Tables 3, 4, 6).
    gaps : pandas.DataFrame
        case, M, N, block, method, gap_percent, table (Tables 5, 7).
    meta : dict[str, Any], default {}
        study.yaml (citation, table numbers, hyperparameters, gap summary, costs).
    """

    profits: pd.DataFrame
    gaps: pd.DataFrame
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def citation(self) -> str:
        """The study's short citation (study.yaml ``citation.short``).

        "the Deep-Dispatch study" when study.yaml has none.
        """
        c = self.meta.get("citation", {})
        return c.get("short", "the Deep-Dispatch study")

    def table_ref(self, key: str) -> str:
        """'Table 3 of <citation>' for a key of study.yaml's ``tables``.

        Parameters
        ----------
        key : str
            A key of study.yaml's ``tables``.

        Returns
        -------
        str
            'Table <number> of <citation>', or the citation alone when the key is not there.
        """
        t = self.meta.get("tables", {}).get(key)
        return f"Table {t['number']} of {self.citation}" if t else self.citation

    def figure_ref(self, key: str) -> str:
        """'Fig. 5 of <citation>' for a key of study.yaml's ``figures``.

        Parameters
        ----------
        key : str
            A key of study.yaml's ``figures``.

        Returns
        -------
        str
            'Fig. <number> of <citation>', or the citation alone when the key is not there.
        """
        f = self.meta.get("figures", {}).get(key)
        return f"Fig. {f['number']} of {self.citation}" if f else self.citation


def load_study(folder: str | Path) -> StudyFigures:
    """Read ``profits.csv``, ``gaps.csv`` and ``study.yaml`` from ``folder``.

    Parameters
    ----------
    folder : str or Path
        The folder of the study's figures (``resources/study``).

    Returns
    -------
    StudyFigures
        The study's profits, gaps and meta data.
    """
    folder = Path(folder)
    profits = pd.read_csv(folder / "profits.csv", comment="#")
    gaps = pd.read_csv(folder / "gaps.csv", comment="#")
    meta = yaml.safe_load((folder / "study.yaml").read_text())
    return StudyFigures(profits=profits, gaps=gaps, meta=meta)


def study_values(study: StudyFigures | None, kind: str, method: str) -> pd.DataFrame | None:
    """The study's per-case values for one method as (case, M, N, block, value), or None.

    A ``*_paper`` method (the study's own recipe, run here) gets the study's values of its
    base method.

    Parameters
    ----------
    study : StudyFigures or None
        The study's figures (:func:`load_study`); None gives None.
    kind : str
        ``"profit"`` (dollars) or ``"gap"`` (percent).
    method : str
        The method whose values to look up.

    Returns
    -------
    pandas.DataFrame or None
        Columns case, M, N, block, value; None without a study or when the study has no
        values for the method.
    """
    if study is None:
        return None
    df, col = (study.profits, "profit_usd") if kind == "profit" else (study.gaps, "gap_percent")
    sel = df[df["method"] == study_method(method)]
    if sel.empty:
        return None
    return sel[CASE_KEYS].assign(value=sel[col].to_numpy())


# --- statistics over seeds and gaps ---------------------------------------------------
def run_stats(profit: pd.DataFrame) -> pd.DataFrame:
    """Mean and std over seeds per (case, method).

    Parameters
    ----------
    profit : pandas.DataFrame
        The collected profit rows (one per case, method and seed).

    Returns
    -------
    pandas.DataFrame
        Columns: case, M, N, block, method, n_runs, profit_mean, profit_std,
        train_seconds_mean, solve_seconds_mean. The std is the sample standard deviation
        (ddof = 1), NaN for a single run.
    """
    if profit.empty:
        return pd.DataFrame(
            columns=[*CASE_KEYS, "method", "n_runs", "profit_mean", "profit_std",
                     "train_seconds_mean", "solve_seconds_mean"]
        )
    df = profit.copy()
    for c in ("train_seconds", "solve_seconds"):
        df[c] = pd.to_numeric(df[c], errors="coerce")
    g = df.groupby([*CASE_KEYS, "method"], sort=False)
    out = g.agg(
        n_runs=("profit", "size"),
        profit_mean=("profit", "mean"),
        profit_std=("profit", "std"),
        train_seconds_mean=("train_seconds", "mean"),
        solve_seconds_mean=("solve_seconds", "mean"),
    ).reset_index()
    return sort_cases(out, extra=["method"])


def run_gaps(profit: pd.DataFrame, reference: str = "opt") -> pd.DataFrame:
    """The optimality gap of every non-reference run (one row per case, method and seed).

    gap = (opt - method) / opt, in percent. Cases without a reference row are dropped; a
    reference profit <= 0 gives NaN (a gap relative to a non-positive optimum means
    nothing).

    Parameters
    ----------
    profit : pandas.DataFrame
        The collected profit rows (one per case, method and seed).
    reference : str, default "opt"
        The method the gaps are relative to.

    Returns
    -------
    pandas.DataFrame
        Columns: case, M, N, block, method, seed, profit, opt_profit, gap_percent.

    Raises
    ------
    ValueError
        When a case has more than one reference row.
    """
    cols = [*CASE_KEYS, "method", "seed", "profit", "opt_profit", "gap_percent"]
    ref = profit[profit["method"] == reference]
    if ref["case"].duplicated().any():
        raise ValueError(f"more than one '{reference}' row for a case: "
                         f"{sorted(ref['case'][ref['case'].duplicated()])}")
    ref = ref.set_index("case")
    runs = profit[(profit["method"] != reference) & profit["case"].isin(ref.index)].copy()
    if runs.empty:
        return pd.DataFrame(columns=cols)
    opt = runs["case"].map(ref["profit"]).astype(float)
    runs["opt_profit"] = opt
    runs["gap_percent"] = np.where(opt > 0, (opt - runs["profit"]) / opt.where(opt > 0) * 100.0,
                                   np.nan)
    return runs[cols].reset_index(drop=True)


def gap_table(profit: pd.DataFrame, reference: str = "opt") -> pd.DataFrame:
    """Optimality gap per case and method: mean and sample std over seeds of
    :func:`run_gaps`, and the worst seed's gap.

    Parameters
    ----------
    profit : pandas.DataFrame
        The collected profit rows (one per case, method and seed).
    reference : str, default "opt"
        The method the gaps are relative to.

    Returns
    -------
    pandas.DataFrame
        Columns: case, M, N, block, method, n_runs, opt_profit, profit_mean, profit_std,
        gap_percent_mean, gap_percent_std, gap_percent_max, opt_status.
    """
    cols = [*CASE_KEYS, "method", "n_runs", "opt_profit", "profit_mean", "profit_std",
            "gap_percent_mean", "gap_percent_std", "gap_percent_max", "opt_status"]
    runs = run_gaps(profit, reference)
    if runs.empty:
        return pd.DataFrame(columns=cols)
    g = runs.groupby([*CASE_KEYS, "method"], sort=False)
    out = g.agg(
        n_runs=("profit", "size"),
        opt_profit=("opt_profit", "first"),
        profit_mean=("profit", "mean"),
        profit_std=("profit", "std"),
        gap_percent_mean=("gap_percent", "mean"),
        gap_percent_std=("gap_percent", "std"),
        gap_percent_max=("gap_percent", "max"),
    ).reset_index()
    ref = profit[profit["method"] == reference].set_index("case")
    status = ref["status"] if "status" in ref.columns else pd.Series(dtype=object)
    out["opt_status"] = out["case"].map(status)
    return sort_cases(out, extra=["method"])[cols]


BOOTSTRAP_RESAMPLES = 10_000
BOOTSTRAP_SEED = 0


def mean_ci(values, confidence: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``values``.

    ``scipy.stats.bootstrap``, :data:`BOOTSTRAP_RESAMPLES` resamples, seeded by
    :data:`BOOTSTRAP_SEED`: the same values give the same interval. Non-finite values are
    left out.

    Parameters
    ----------
    values : array_like
        The values (e.g. the gaps of single runs).
    confidence : float, default 0.95
        The confidence level of the interval.

    Returns
    -------
    tuple[float, float]
        (low, high). One value, or all equal: (value, value); no finite value: (NaN, NaN).
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan")
    if x.size == 1 or np.all(x == x[0]):
        return float(x[0]), float(x[0])
    # Imported here: scipy.stats takes about 2 s to import, and most of the report jobs
    # that import this module (for load_study, the tables' order) never bootstrap.
    from scipy.stats import bootstrap

    res = bootstrap((x,), np.mean, confidence_level=confidence, n_resamples=BOOTSTRAP_RESAMPLES,
                    method="percentile", rng=np.random.default_rng(BOOTSTRAP_SEED))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def gap_summary(gaps: pd.DataFrame, study: StudyFigures | None = None,
                runs: pd.DataFrame | None = None) -> pd.DataFrame:
    """Mean, max and min of the per-case mean gap, per method; with ``runs``
    (:func:`run_gaps`) also the statistics over the single runs.

    Parameters
    ----------
    gaps : pandas.DataFrame
        The per-case gaps (:func:`gap_table`).
    study : StudyFigures, optional
        The study's figures, for the study's gap summary beside ours.
    runs : pandas.DataFrame, optional
        The gaps of the single runs (:func:`run_gaps`).

    Returns
    -------
    pandas.DataFrame
        One row per method in the registry's order. Columns: method, cases,
        gap_percent_mean, gap_percent_max, case_max, gap_percent_min, case_min; with runs:
        runs, seeds (how many per case, e.g. ``3``, or ``1-3``), gap_percent_ci_low / _high
        (95% percentile bootstrap interval of the mean gap over the (case, seed) runs,
        :func:`mean_ci`), gap_percent_seed_std (mean over cases of the std over seeds),
        gap_percent_run_max with case_run_max and seed_run_max (the worst single run); and,
        where the study published a summary for the method (study.yaml ``gap_summary``) or
        per-case gaps, study_cases and study_gap_percent_mean / _max / _min.
    """
    rows = []
    published = (study.meta.get("gap_summary", {}) if study is not None else {}) or {}
    for method, g in gaps.groupby("method", sort=False):
        v = g.dropna(subset=["gap_percent_mean"])
        row: dict[str, Any] = {"method": method, "cases": int(len(v))}
        if len(v):
            imax = v["gap_percent_mean"].idxmax()
            imin = v["gap_percent_mean"].idxmin()
            row.update(
                gap_percent_mean=float(v["gap_percent_mean"].mean()),
                gap_percent_max=float(v.loc[imax, "gap_percent_mean"]),
                case_max=v.loc[imax, "case"],
                gap_percent_min=float(v.loc[imin, "gap_percent_mean"]),
                case_min=v.loc[imin, "case"],
            )
        else:
            row.update(gap_percent_mean=np.nan, gap_percent_max=np.nan, case_max=None,
                       gap_percent_min=np.nan, case_min=None)
        if runs is not None:
            r = runs[runs["method"] == method].dropna(subset=["gap_percent"])
            per_case = r.groupby("case")["gap_percent"]
            n = per_case.size()
            low, high = mean_ci(r["gap_percent"])
            row.update(runs=int(len(r)),
                       seeds=((str(n.min()) if n.min() == n.max() else f"{n.min()}-{n.max()}")
                              if len(n) else "0"),
                       gap_percent_ci_low=low, gap_percent_ci_high=high,
                       gap_percent_seed_std=(float(per_case.std().mean()) if (n > 1).any()
                                             else np.nan))
            if len(r):
                w = r.loc[r["gap_percent"].idxmax()]
                row.update(gap_percent_run_max=float(w["gap_percent"]), case_run_max=w["case"],
                           seed_run_max=None if pd.isna(w["seed"]) else int(w["seed"]))
        pub = published.get(study_method(method))
        sv = study_values(study, "gap", method)
        if pub:
            row.update(study_cases=pub.get("cases"), study_gap_percent_mean=pub.get("mean_percent"),
                       study_gap_percent_max=pub.get("max_percent"),
                       study_gap_percent_min=pub.get("min_percent"))
        elif sv is not None:
            row.update(study_cases=len(sv), study_gap_percent_mean=float(sv["value"].mean()),
                       study_gap_percent_max=float(sv["value"].max()),
                       study_gap_percent_min=float(sv["value"].min()))
        rows.append(row)
    out = pd.DataFrame(rows)
    if out.empty:
        return pd.DataFrame(columns=["method", "cases", "gap_percent_mean", "gap_percent_max",
                                     "case_max", "gap_percent_min", "case_min"])
    return out.sort_values("method", key=lambda s: s.map(method_rank)).reset_index(drop=True)


# --- the study's layout --------------------------------------------------------------------
def study_layout(
    ours: pd.DataFrame,
    value: str,
    study: pd.DataFrame | None = None,
    *,
    std: str | None = None,
) -> pd.DataFrame:
    """Lay a per-case value out as the study's tables: rows (M, block), columns N.

    Parameters
    ----------
    ours : pandas.DataFrame
        Rows with M, N, block and the ``value`` column (and ``std`` if given).
    value : str
        The column of ``ours`` to lay out.
    study : pandas.DataFrame, optional
        Rows with M, N, block, value (from :func:`study_values`), or None.
    std : str, optional
        A column of ``ours`` with the value's standard deviation.

    Returns
    -------
    pandas.DataFrame
        A frame with a row MultiIndex (M, block) in study order and a column MultiIndex
        (N, quantity) where quantity is ``ours`` (and ``ours_std`` when ``std`` is given,
        ``study`` when ``study`` is given). Cells without a value are NaN. Rows and columns
        are the union of ours and the study's only where ours has that M, N and block: the
        layout covers the configured grid, and the study's values sit beside ours.
    """
    keys = ["M", "block", "N"]
    parts = {"ours": ours.set_index(keys)[value]}
    if std is not None:
        parts["ours_std"] = ours.set_index(keys)[std]
    if study is not None:
        s = study.set_index(keys)["value"]
        parts["study"] = s[s.index.isin(ours.set_index(keys).index)] if len(ours) else s.iloc[:0]
    long = pd.DataFrame(parts)
    wide = long.unstack("N")  # columns (quantity, N)
    wide = wide.swaplevel(0, 1, axis=1)
    quantities = list(parts)
    Ns = sorted({n for n, _ in wide.columns})
    wide = wide.reindex(columns=pd.MultiIndex.from_product([Ns, quantities],
                                                           names=["N", "quantity"]))
    order = sorted(wide.index, key=lambda mb: (mb[0], block_rank(mb[1])))
    wide = wide.reindex(pd.MultiIndex.from_tuples(order, names=["M", "block"])) if order else wide
    return wide


# --- plan replay ------------------------------------------------------------------------------
class ReplayCheckError(RuntimeError):
    """At least one plan does not replay to its reported profit within a cent."""


def replay_check(
    runs: Iterable[dict[str, Any]],
    *,
    load_instance: Callable[[str], Any] | None = None,
    read_plan: Callable[[str, Any], pd.DataFrame] | None = None,
    replay_plan: Callable[[Any, pd.DataFrame], Any] | None = None,
    tolerance: float = CENT,
) -> pd.DataFrame:
    """Replay every plan through the dynamics; one row per plan.

    Parameters
    ----------
    runs : Iterable[dict[str, Any]]
        Dicts with case, method, seed (or None), plan (path), row (path of its one-row
        profit CSV), instance (path).
    load_instance : Callable[[str], Any], optional
        Reads an instance from its path; default :func:`deepdispatch.instance.load_instance`.
        Each instance is read once.
    read_plan : Callable[[str, Any], pandas.DataFrame], optional
        Reads a plan for an instance; default :func:`deepdispatch.plans.read_plan`.
    replay_plan : Callable[[Any, pandas.DataFrame], Any], optional
        Replays a plan on an instance; default :func:`deepdispatch.plans.replay_plan`
        (``report.ok``, ``report.profit``, ``report.summary()``).
    tolerance : float, default CENT
        Dollars: profits that differ by this (one cent) or more fail.

    Returns
    -------
    pandas.DataFrame
        Columns: case, method, seed, plan, replay_ok, replayed_profit, plan_profit (sum of
        the plan's profit column), row_profit, max_abs_diff (dollars, over the three), ok,
        summary. ``ok`` is False when the replay reports a disagreement or any two profits
        differ by ``tolerance`` (one cent) or more.
    """
    if load_instance is None:
        # local: it fills the parameter of the same name (deepdispatch.instance is loaded already)
        from deepdispatch.instance import load_instance
    if read_plan is None or replay_plan is None:
        read_plan = read_plan or plans.read_plan
        replay_plan = replay_plan or plans.replay_plan

    instances: dict[str, Any] = {}
    rows = []
    for r in runs:
        inst = instances.get(r["instance"])
        if inst is None:
            inst = instances[r["instance"]] = load_instance(r["instance"])
        plan = read_plan(r["plan"], inst)
        rep = replay_plan(inst, plan)
        replayed = float(rep.profit)
        plan_profit = (float(pd.to_numeric(plan["profit"]).sum())
                       if "profit" in plan.columns else np.nan)
        row_profit = float(pd.read_csv(r["row"])["profit"].iloc[0]) if r.get("row") else np.nan
        vals = [v for v in (replayed, plan_profit, row_profit) if np.isfinite(v)]
        diff = float(max(vals) - min(vals)) if vals else np.nan
        ok = bool(rep.ok) and np.isfinite(diff) and diff < tolerance - 1e-9
        rows.append({
            "case": r["case"], "method": r["method"], "seed": r.get("seed"), "plan": str(r["plan"]),
            "replay_ok": bool(rep.ok), "replayed_profit": round(replayed, 6),
            "plan_profit": round(plan_profit, 6), "row_profit": round(row_profit, 6),
            "max_abs_diff": diff, "ok": ok, "summary": str(rep.summary()).replace("\n", " | "),
        })
    out = pd.DataFrame(rows, columns=["case", "method", "seed", "plan", "replay_ok",
                                      "replayed_profit", "plan_profit", "row_profit",
                                      "max_abs_diff", "ok", "summary"])
    out["seed"] = out["seed"].astype("Int64")
    return out


def failed_replays(check: pd.DataFrame) -> str:
    """A message listing the plans of ``check`` that failed, or '' when all passed.

    Parameters
    ----------
    check : pandas.DataFrame
        The rows of :func:`replay_check`.

    Returns
    -------
    str
        One line per failed plan (its profits, difference and replay summary) under a
        count; '' when all passed.
    """
    bad = check[~check["ok"].astype(bool)]
    if bad.empty:
        return ""
    lines = [f"{len(bad)} of {len(check)} plans do not replay to their profit within ${CENT:.2f}:"]
    for _, r in bad.iterrows():
        lines.append(
            f"  {r['plan']}: replayed {r['replayed_profit']:.4f}, plan {r['plan_profit']:.4f}, "
            f"row {r['row_profit']:.4f} (diff {r['max_abs_diff']:.4f}); {r['summary']}"
        )
    return "\n".join(lines)
