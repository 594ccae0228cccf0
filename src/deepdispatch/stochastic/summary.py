"""The stochastic stage's tables: per-day rows, the pipeline's checks, the summary.

- :func:`collect_rows`: ``results/tables/stochastic.csv`` from the per-(case, method)
  row files, one row per (case, method, seed, scenario) (SPEC section 9).
- :func:`check_rows`: fails loudly (:class:`StochasticCheckError`) unless every case has
  a proven hindsight optimum on every day, every method covers exactly hindsight's days,
  and no method earns more than hindsight on any day (beyond a cent).
- :func:`summary_frame` / :func:`summary_table`: per case and method, over the days: mean
  profit with its 95% confidence interval; % of hindsight as the *mean of ratios* (the
  mean over days of 100 x profit / that day's hindsight profit, days with a hindsight
  profit of 0 left out) with its 95% CI; the paired difference to ``mpc`` (mean over days
  of profit - mpc's profit on the same day) with its 95% CI; the mean and the largest
  decision time per step. A seeded method's profit on a day is its mean over seeds.
  Intervals are Student-t intervals over days: mean +- t(0.975, n-1) sd / sqrt(n).
  Rows ``all`` average the per-case means over the cases (no interval).
- :func:`sweep_frame`: the summary per demand model of the dispersion sweep.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from deepdispatch import registry
from deepdispatch.optimize import ABS_GAP_TOL
from deepdispatch.report.render import PM, Table, fmt_number
from deepdispatch.stochastic.day_plans import STOCHASTIC_COLUMNS

__all__ = ["StochasticCheckError", "collect_rows", "check_rows", "ci95",
           "summary_frame", "summary_table", "sweep_frame"]



class StochasticCheckError(RuntimeError):
    """A stochastic result breaks the stage's invariants (hindsight is an upper bound)."""


def _method_rank(m: str) -> int:
    return registry.rank(m)[0]  # ties (unregistered methods) broken by name by the callers


def _block_rank(b: str) -> int:
    return registry.block_rank(b)[0]  # ties (blocks of no study) broken by name by the callers


def collect_rows(paths: Sequence[str | Path]) -> pd.DataFrame:
    """Concatenate row files into ``results/tables/stochastic.csv``'s rows.

    Parameters
    ----------
    paths : Sequence[str or Path]
        The per-(case, method) row files.

    Returns
    -------
    pandas.DataFrame
        The columns of :data:`~deepdispatch.stochastic.day_plans.STOCHASTIC_COLUMNS` first
        (then any others), ordered by M, N, block (HDB, MDB, LDB), method, seed, scenario;
        those columns without rows when there are no files.

    Raises
    ------
    ValueError
        When the rows lack one of those columns.
    """
    frames = [pd.read_csv(p) for p in paths]
    if not frames:
        return pd.DataFrame(columns=STOCHASTIC_COLUMNS)
    df = pd.concat(frames, ignore_index=True)
    missing = [c for c in STOCHASTIC_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"stochastic rows lack columns {missing}")
    df = df[STOCHASTIC_COLUMNS + [c for c in df.columns if c not in STOCHASTIC_COLUMNS]]
    df["seed"] = df["seed"].astype("Int64")
    key = pd.DataFrame({"b": df["block"].map(_block_rank),
                        "m": df["method"].map(_method_rank)})
    order = np.lexsort((df["scenario"], df["seed"].fillna(-1), df["method"], key["m"], df["block"],
                        key["b"], df["N"], df["M"]))
    return df.iloc[order].reset_index(drop=True)


def check_rows(df: pd.DataFrame, tol: float = ABS_GAP_TOL) -> None:
    """Raise :class:`StochasticCheckError` unless hindsight bounds every method on every day.

    Days are those of one case and, where rows have a ``demand`` column, one demand model.

    Parameters
    ----------
    df : pandas.DataFrame
        The per-day rows (:func:`collect_rows`).
    tol : float
        How much more than hindsight a method may earn on a day, in $ (the optimiser's
        absolute gap tolerance by default).

    Raises
    ------
    StochasticCheckError
        Listing every problem: a case without hindsight rows, hindsight not proven optimal
        on a day, a method (and seed) not covering exactly hindsight's days, or earning
        ``tol`` or more above hindsight on a day.
    """
    problems = []
    keys = ["demand", "case"] if "demand" in df.columns else ["case"]  # one set of days each
    for key, g in df.groupby(keys, sort=False, dropna=False):
        case = " ".join(str(k) for k in key) if isinstance(key, tuple) else key
        h = g[g["method"] == "hindsight"]
        if h.empty:
            problems.append(f"{case}: no hindsight rows")
            continue
        bad = h[h["status"] != "optimal"]
        if not bad.empty:
            problems.append(f"{case}: hindsight not proven optimal on scenario(s) "
                            f"{bad['scenario'].tolist()[:10]} ({bad['status'].iloc[0]})")
        days = set(h["scenario"])
        hp = h.set_index("scenario")["profit"]
        for (method, seed), r in g[g["method"] != "hindsight"].groupby(["method", "seed"],
                                                                       dropna=False, sort=False):
            label = method if pd.isna(seed) else f"{method} seed {seed}"
            if set(r["scenario"]) != days or r["scenario"].duplicated().any():
                problems.append(f"{case}: {label} covers scenarios "
                                f"{sorted(set(r['scenario']))[:10]}..., "
                                f"hindsight {sorted(days)[:10]}...")
                continue
            over = r["profit"].to_numpy() - hp.loc[r["scenario"]].to_numpy()
            for i in np.nonzero(over >= tol)[0][:5]:
                problems.append(f"{case}: {label} earns ${r['profit'].iloc[i]:,.2f} on scenario "
                                f"{int(r['scenario'].iloc[i])}, more than hindsight's "
                                f"${hp.loc[r['scenario'].iloc[i]]:,.2f}")
    if problems:
        raise StochasticCheckError("stochastic results break the hindsight bound:\n  "
                                   + "\n  ".join(problems))


def ci95(x: np.ndarray) -> tuple[float, float]:
    """Mean and 95% Student-t interval of the finite values of ``x``.

    Parameters
    ----------
    x : numpy.ndarray
        The values; NaN and infinities are left out.

    Returns
    -------
    tuple[float, float]
        (mean, half-width of the 95% Student-t interval); half-width NaN for < 2 values,
        both NaN for none.
    """
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan")
    if x.size < 2:
        return float(x.mean()), float("nan")
    return float(x.mean()), float(stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / np.sqrt(x.size))


def summary_frame(df: pd.DataFrame, reference: str = "mpc") -> pd.DataFrame:
    """One row per (case, method) (module docstring), then ``all`` rows per method.

    Parameters
    ----------
    df : pandas.DataFrame
        The per-day rows.
    reference : str
        The method of the paired differences (``diff_{reference}_mean`` / ``_ci95``).

    Returns
    -------
    pandas.DataFrame
        The summary, cases ordered by M, N, block, methods in the registry's order; empty
        for no rows.
    """
    out = []
    for case, g in df.groupby("case", sort=False):
        per_day = g.groupby(["method", "scenario"], sort=False)["profit"].mean()
        h = per_day.loc["hindsight"] if "hindsight" in per_day.index.get_level_values(0) else None
        ref = per_day.loc[reference] if reference in per_day.index.get_level_values(0) else None
        for method, r in g.groupby("method", sort=False):
            p = per_day.loc[method]
            row = {"case": case, "M": int(r["M"].iloc[0]), "N": int(r["N"].iloc[0]),
                   "block": r["block"].iloc[0], "method": method, "days": int(p.size),
                   "seeds": int(r["seed"].nunique()) if r["seed"].notna().any() else 0}
            row["profit_mean"], row["profit_ci95"] = ci95(p.to_numpy())
            if h is not None:
                hh = h.reindex(p.index).to_numpy()
                ok = hh > 0
                row["pct_hindsight_mean"], row["pct_hindsight_ci95"] = ci95(
                    100 * p.to_numpy()[ok] / hh[ok])
                row["days_hindsight_zero"] = int((~ok).sum())
            if ref is not None:
                row[f"diff_{reference}_mean"], row[f"diff_{reference}_ci95"] = ci95(
                    p.to_numpy() - ref.reindex(p.index).to_numpy())
            per_step = r["online_seconds"] / r["steps"] if "steps" in r else r["online_seconds"]
            row["decision_seconds_mean"] = float(per_step.mean())
            row["decision_seconds_max"] = (float(r["max_step_seconds"].max())
                                           if "max_step_seconds" in r else np.nan)
            row["not_ok"] = int((~r["status"].isin(["ok", "optimal"])).sum())
            out.append(row)
    frame = pd.DataFrame(out)
    if frame.empty:
        return frame
    frame = frame.iloc[np.lexsort((frame["method"].map(_method_rank),
                                   frame["block"].map(_block_rank),
                                   frame["N"], frame["M"]))].reset_index(drop=True)
    means = [c for c in frame.columns if c.endswith("_mean") or c == "days"]
    allrows = frame.groupby("method", sort=False)[means].mean().reset_index()
    allrows["case"] = "all"
    allrows["cases"] = frame.groupby("method", sort=False)["case"].nunique().to_numpy()
    allrows["decision_seconds_max"] = (frame.groupby("method", sort=False)["decision_seconds_max"]
                                       .max().to_numpy())
    allrows = allrows.iloc[np.argsort(allrows["method"].map(_method_rank).to_numpy(),
                                      kind="stable")]
    frame["cases"] = 1
    out = pd.concat([frame, allrows], ignore_index=True)
    # counts stay integers (empty where an `all` row has none), not floats like 3.0
    counts = [c for c in ("M", "N", "seeds", "days_hindsight_zero", "not_ok", "cases") if c in out]
    out[counts] = out[counts].astype("Int64")
    return out


def _pm(mean: float, half: float, digits: int) -> str:
    s = fmt_number(mean, digits)
    return s + (f"{PM}{half:.{digits}f}" if np.isfinite(half) else "")


def summary_table(frame: pd.DataFrame, reference: str = "mpc"):
    """The summary as a :class:`deepdispatch.report.render.Table` (CSV, Markdown, LaTeX).

    Parameters
    ----------
    frame : pandas.DataFrame
        A :func:`summary_frame` frame.
    reference : str
        The method of its paired differences.

    Returns
    -------
    Table
        The table ``stochastic_summary``, with notes saying how each column is computed.
    """
    ref_label = registry.label(reference)
    rows, index = [], []
    for _, r in frame.iterrows():
        n = int(r["cases"])
        case = r["case"] if r["case"] != "all" else f"all ({n} case{'s' if n != 1 else ''})"
        index.append((case, registry.label(r["method"])))
        rows.append({
            "days": fmt_number(r.get("days"), 0),
            "profit ($)": _pm(r.get("profit_mean"), r.get("profit_ci95", np.nan), 0),
            "% of hindsight": _pm(r.get("pct_hindsight_mean"),
                                  r.get("pct_hindsight_ci95", np.nan), 2),
            f"vs {ref_label} ($)": _pm(r.get(f"diff_{reference}_mean"),
                                       r.get(f"diff_{reference}_ci95", np.nan), 0),
            "decision s/step": fmt_number(r.get("decision_seconds_mean"), 4),
            "max s/step": fmt_number(r.get("decision_seconds_max"), 4),
        })
    body = pd.DataFrame(rows, index=pd.MultiIndex.from_tuples(index, names=["case", "method"]))
    notes = [
        "Every method on the same sampled days (common random numbers), from the deterministic "
        "optimum's initial placement; hindsight = the exact optimum of each day (an upper bound).",
        "% of hindsight: mean over days of 100 x profit / the day's hindsight profit "
        "(mean of ratios).",
        f"vs {ref_label}: paired difference, mean over days of profit - {ref_label}'s profit on "
        "the same day.",
        "\u00b1: half-width of the 95% Student-t interval over days. Decision s/step: mean wall "
        "time of one step's decision (hindsight: its solve of the whole day, per step); "
        "max: the longest.",
        "Rows 'all': mean over the cases a method ran on of its per-case means (compare methods "
        "with the same number of cases).",
    ]
    return Table(name="stochastic_summary",
                 title="Online dispatch on sampled days: profit and % of the "
                 "hindsight optimum", data=frame, body=body, notes=notes)


def sweep_frame(rows: pd.DataFrame, cases: Sequence[str], reference: str = "mpc") -> pd.DataFrame:
    """The dispersion sweep: :func:`summary_frame` per demand model on ``cases``.

    Parameters
    ----------
    rows : pandas.DataFrame
        Per-day rows with a ``demand`` column (the main run's and the sweep's).
    cases : Sequence[str]
        The sweep's cases.
    reference : str
        The method of the paired differences.

    Returns
    -------
    pandas.DataFrame
        The summary rows (no ``all`` rows) with ``demand`` (the model's label) and
        ``dispersion`` (k; inf for Poisson) to order them; no rows when no sweep is
        configured (or none of its cases is in the grid).
    """
    out = []
    rows = rows[rows["case"].isin(list(cases))]
    for label, g in rows.groupby("demand", sort=False):
        f = summary_frame(g, reference=reference)
        f = f[f["case"] != "all"].assign(demand=label)
        out.append(f)
    if not out:  # no sweep configured (or none of its cases in the grid)
        return pd.DataFrame(columns=["case", "M", "N", "block", "method", "demand", "dispersion"])
    df = pd.concat(out, ignore_index=True)
    df["dispersion"] = df["demand"].map(_dispersion_of_label)
    order = np.lexsort((df["method"].map(_method_rank), -df["dispersion"],
                        df["block"].map(_block_rank), df["N"], df["M"]))
    return df.iloc[order].reset_index(drop=True)


def _dispersion_of_label(label: str) -> float:
    """k of a label ``nb_k{k}[_sigma{s}]``; inf for ``poisson...``."""
    if label.startswith("nb_k"):
        return float(label[4:].split("_")[0])
    return float("inf")
