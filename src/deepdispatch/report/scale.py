"""The scale stage's table, summary and figures: every method on every scale case,
scored as % of the case's certified upper bound.

The bound of a case is the optimiser's (``opt`` row's ``bound``: HiGHS' dual bound on the
exact whole-day flow model, valid for any plan of the case). A run's ``pct_of_bound`` is
100 x profit / bound. A case's *bracket* is (bound - best replayed profit of any method) /
bound: the most any plan could still gain, relative to the bound (0 when the optimiser
proved its plan optimal).

``compute_seconds`` is the method's own compute as its job measured it, without Python
start-up and file I/O: the optimiser's rolling start, model build and HiGHS time; the
rolling horizon's whole run; the baselines' rollout; MA-DQN's training (its one greedy
plan included).
"""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from deepdispatch import registry
from deepdispatch.style import figure_style

__all__ = ["SCALE_COLUMNS", "SUMMARY_COLUMNS", "METHOD_LIMIT_S", "scale_table", "scale_summary",
           "largest_within", "scale_markdown", "scale_readme_block", "pct_of_bound_figure",
           "compute_figure"]

SCALE_COLUMNS = ["case", "M", "N", "T", "method", "seed", "profit", "bound", "compute_seconds",
                 "status"]
SUMMARY_COLUMNS = ["case", "M", "N", "T", "bound", "best_profit", "best_method", "bracket_pct"]
METHOD_LIMIT_S = 600.0  # "handles a size": within 10 minutes of one core


def _methods(table: pd.DataFrame) -> list[str]:
    """The table's methods in the registry's order (unregistered ones after, by name)."""
    return sorted(dict.fromkeys(table["method"]), key=registry.rank)


def _style(method: str) -> dict:
    return {k: v for k, v in registry.style(method).items() if k != "label"}


def _compute_seconds(row: pd.Series) -> float:
    """The run's own compute (see the module docstring) from its profit row."""
    if row["method"] == "opt":
        return float(row["solve_seconds"]) + float(row.get("build_seconds", 0.0) or 0.0)
    for col in ("train_seconds", "solve_seconds"):
        v = row.get(col)
        if v is not None and not pd.isna(v):
            return float(v)
    raise ValueError(f"row of {row['method']} on {row['case']} records no compute time "
                     "(train_seconds or solve_seconds)")


def scale_table(rows: pd.DataFrame, steps: Mapping[str, int], methods: list[str] | None = None
                ) -> pd.DataFrame:
    """``results/tables/scale.csv``: one row per (case, method, seed) with ``SCALE_COLUMNS``.

    The ``bound`` column is the case's certified bound on the optimiser's row, empty on the
    others.

    Parameters
    ----------
    rows : pandas.DataFrame
        The runs' profit rows (``deepdispatch.results.profit_row`` columns, ``bound`` on the
        ``opt`` rows).
    steps : Mapping[str, int]
        T of each case.
    methods : list[str], optional
        The methods' order (default: the registry's order).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`SCALE_COLUMNS`, cases in the order given, then methods, then seeds.

    Raises
    ------
    ValueError
        For a case without its T in ``steps``, without its optimiser's row or bound, or a row
        that records no compute time.
    """
    df = rows.copy()
    missing = sorted(set(df["case"]) - set(steps))
    if missing:
        raise ValueError(f"no instance (T) for scale cases {missing}")
    opt = df[df["method"] == "opt"].set_index("case")
    for case in dict.fromkeys(df["case"]):
        if case not in opt.index or not np.isfinite(float(opt.loc[case, "bound"])):
            raise ValueError(f"scale case {case}: no optimiser row with a finite bound")
    df["T"] = df["case"].map(steps).astype(int)
    df["compute_seconds"] = [round(_compute_seconds(r), 3) for _, r in df.iterrows()]
    # the case's bound, on its optimiser's row
    df["bound"] = df["bound"].where(df["method"] == "opt")
    df["seed"] = df["seed"].astype("Int64")
    order = {m: i for i, m in enumerate(methods or _methods(df))}
    case_order = {c: i for i, c in enumerate(dict.fromkeys(df["case"]))}
    df = df.assign(_c=df["case"].map(case_order), _m=df["method"].map(order))
    df = df.sort_values(["_c", "_m", "seed"], kind="stable").drop(columns=["_c", "_m"])
    return df[SCALE_COLUMNS].reset_index(drop=True)


def case_bounds(table: pd.DataFrame) -> pd.Series:
    """The certified bound of each case (its optimiser's row).

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`scale_table`.

    Returns
    -------
    pandas.Series
        Case -> bound (dollars).
    """
    return table[table["method"] == "opt"].set_index("case")["bound"].astype(float)


def with_pct(table: pd.DataFrame) -> pd.DataFrame:
    """``table`` with ``pct_of_bound`` = 100 x profit / the case's bound.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`scale_table`.

    Returns
    -------
    pandas.DataFrame
        A copy with the ``pct_of_bound`` column.
    """
    b = table["case"].map(case_bounds(table))
    return table.assign(pct_of_bound=100.0 * table["profit"] / b)


def scale_summary(table: pd.DataFrame) -> pd.DataFrame:
    """One row per case: its bound, the best plan of any method and the bracket (%).

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`scale_table`.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`SUMMARY_COLUMNS`.
    """
    out = []
    bounds = case_bounds(table)
    for case, g in table.groupby("case", sort=False):
        best = g.loc[g["profit"].idxmax()]
        b = float(bounds[case])
        out.append({"case": case, "M": int(best["M"]), "N": int(best["N"]), "T": int(best["T"]),
                    "bound": round(b, 2), "best_profit": round(float(best["profit"]), 2),
                    "best_method": best["method"],
                    "bracket_pct": round(100.0 * (b - float(best["profit"])) / abs(b), 4)})
    return pd.DataFrame(out, columns=SUMMARY_COLUMNS)


def largest_within(table: pd.DataFrame, limit_s: float = METHOD_LIMIT_S) -> dict[str, str | None]:
    """Per method, the largest case whose every run took at most ``limit_s`` seconds.

    The largest by M x N x T, then N.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`scale_table`.
    limit_s : float, default METHOD_LIMIT_S
        Seconds of compute (one core).

    Returns
    -------
    dict[str, str or None]
        Method -> the case; None if no case was within the limit.
    """
    out: dict[str, str | None] = {}
    for m, g in table.groupby("method", sort=False):
        ok = g.groupby("case", sort=False).agg(M=("M", "first"), N=("N", "first"), T=("T", "first"),
                                               worst=("compute_seconds", "max"))
        ok = ok[ok["worst"] <= limit_s]
        if ok.empty:
            out[m] = None
        else:
            size = ok["M"] * ok["N"] * ok["T"]
            out[m] = str(ok.assign(_s=size).sort_values(["_s", "N"]).index[-1])
    return out


def _md(frame: pd.DataFrame) -> str:
    cols = list(frame.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in frame.iterrows():
        lines.append("| " + " | ".join("" if pd.isna(v) else str(v) for v in r) + " |")
    return "\n".join(lines)


def scale_markdown(table: pd.DataFrame, extrapolations: list[dict] | None = None) -> str:
    """The stage's Markdown page.

    The bracket per case, % of bound and compute per method, the largest case each method
    handles within :data:`METHOD_LIMIT_S`, and the scale network's extrapolations.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`scale_table`.
    extrapolations : list[dict], optional
        ``extrapolations`` of the scale network's inputs metadata (input, counties, method).

    Returns
    -------
    str
        The page.
    """
    t = with_pct(table)
    s = scale_summary(table)
    runs = t.groupby(["case", "method"], sort=False).agg(
        pct=("pct_of_bound", "mean"), seconds=("compute_seconds", "mean"),
        status=("status", "first"), seeds=("seed", "count")).reset_index()
    cases = list(dict.fromkeys(t["case"]))
    methods = _methods(t)
    pct = (runs.pivot(index="case", columns="method", values="pct")
           .reindex(index=cases, columns=methods))
    sec = (runs.pivot(index="case", columns="method", values="seconds")
           .reindex(index=cases, columns=methods))
    pct_tab = pct.round(2).rename(columns=registry.label).reset_index()
    sec_tab = sec.round(1).rename(columns=registry.label).reset_index()
    largest = largest_within(table)
    lines = [
        "# Scale grid: every method as % of the certified bound",
        "",
        "Bound: HiGHS' dual bound on the exact whole-day flow model (the optimiser's row), an "
        "upper bound on every plan of the case. "
        "Bracket: (bound - best plan of any method) / bound.",
        "Seeded methods: mean over their seeds. Compute: the method's own seconds (one core).",
        "",
        "## Bracket per case",
        "",
        _md(s),
        "",
        "## % of bound per method",
        "",
        _md(pct_tab),
        "",
        "## Compute per method (seconds)",
        "",
        _md(sec_tab),
        "",
        f"## Largest case each method handles within {METHOD_LIMIT_S / 60:.0f} minutes of one core",
        "",
        _md(pd.DataFrame({"method": [registry.label(m) for m in largest],
                          "largest case": [v or "none" for v in largest.values()]})),
        "",
    ]
    if extrapolations:
        lines += ["## Inputs modelled, not observed (results/inputs/scale/metadata.json)", ""]
        lines += [f"- EXTRAPOLATION {e['input']} of {', '.join(e['counties'])}: {e['method']}"
                  for e in extrapolations]
        lines.append("")
    return "\n".join(lines)


def scale_readme_block(table: pd.DataFrame) -> str:
    """README's scale block: per case its bracket, each method's % of bound and compute.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`scale_table`.

    Returns
    -------
    str
        The Markdown block, ending in a newline.
    """
    t = with_pct(table)
    s = scale_summary(table).set_index("case")
    runs = t.groupby(["case", "method"], sort=False).agg(
        pct=("pct_of_bound", "mean"), seconds=("compute_seconds", "mean")).reset_index()
    methods = _methods(t)
    head = (["case", "bound ($)", "bracket (%)"]
            + [f"{registry.label(m)}: % of bound (s)" for m in methods])
    lines = ["Results of `snakemake --cores 2 scale` (generated by "
             "`scripts/update_readme_status.py`; do not edit by hand).", "",
             f"Full operating day (T = {', '.join(map(str, sorted(set(t['T']))))} steps); % of the "
             "optimiser's certified bound, with each "
             "method's compute in seconds on one core (seeded methods: mean over seeds).", "",
             "| " + " | ".join(head) + " |", "|:---|" + "---:|" * (len(head) - 1)]
    for case in dict.fromkeys(t["case"]):
        r = runs[runs["case"] == case].set_index("method")
        cells = [case, f"{s.loc[case, 'bound']:,.2f}", f"{s.loc[case, 'bracket_pct']:.4f}"]
        cells += [f"{r.loc[m, 'pct']:.2f} ({r.loc[m, 'seconds']:,.1f})" if m in r.index else "–"
                  for m in methods]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _size_axis(table: pd.DataFrame) -> tuple[list[str], dict[str, int]]:
    cases = list(dict.fromkeys(table.sort_values(["M", "N"], kind="stable")["case"]))
    return cases, {c: i for i, c in enumerate(cases)}


def pct_of_bound_figure(table: pd.DataFrame) -> plt.Figure:
    """% of the certified bound per method, cases by size (M, then N) on x.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`scale_table`.

    Returns
    -------
    matplotlib.figure.Figure
        One point per run, a dashed line at 100 %.
    """
    t = with_pct(table)
    cases, pos = _size_axis(t)
    methods = _methods(t)
    with figure_style():
        fig, ax = plt.subplots(figsize=(max(6.5, 0.9 * len(cases) + 3), 3.4))
        width = 0.6 / max(len(methods), 1)
        for i, m in enumerate(methods):
            g = t[t["method"] == m]
            x = g["case"].map(pos).to_numpy() + (i - (len(methods) - 1) / 2) * width
            ax.plot(x, g["pct_of_bound"], linestyle="none", label=registry.label(m), **_style(m))
        ax.axhline(100.0, color="#7F7F7F", linewidth=0.8, linestyle="--")
        ax.set_xticks(range(len(cases)), cases, rotation=30, ha="right")
        ax.set_ylabel("profit, % of certified bound")
        ax.set_xlabel(f"scale case (full day, T = {', '.join(map(str, sorted(set(t['T']))))})")
        # off the data
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        fig.tight_layout()
    return fig


def compute_figure(table: pd.DataFrame) -> plt.Figure:
    """Compute seconds per method against the case's size M x N (log-log).

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`scale_table`.

    Returns
    -------
    matplotlib.figure.Figure
        One line per method (mean over seeds), a dashed line at :data:`METHOD_LIMIT_S`.
    """
    t = table.assign(size=table["M"] * table["N"])
    methods = _methods(t)
    with figure_style():
        fig, ax = plt.subplots(figsize=(6.5, 3.4))
        for m in methods:
            g = t[t["method"] == m].groupby("size", sort=True)["compute_seconds"].mean()
            ax.plot(g.index, np.maximum(g.to_numpy(), 1e-3), label=registry.label(m), **_style(m))
        ax.axhline(METHOD_LIMIT_S, color="#7F7F7F", linewidth=0.8, linestyle="--")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("size M x N (vertiports x aircraft), T = "
                      f"{', '.join(map(str, sorted(set(t['T']))))}")
        ax.set_ylabel("compute per case (s, one core)")
        # off the data
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        fig.tight_layout()
    return fig
