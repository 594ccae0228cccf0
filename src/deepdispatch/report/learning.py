"""The stage's question on the report's page: does learning beat re-optimisation?

The methods that learn (the stage's trained methods: a network, or a forecast learned from
realised profit) against the re-optimisers (``mpc``, ``mpc_saa``), on the same test days:

- :func:`training_frame`: one row per training run (method, seed, case, training seconds
  from the run's own record);
- :func:`learning_frame`: one row per method over the cases it ran on: the mean % of
  hindsight, the paired difference to MPC per case (its mean over cases, and the cases
  whose 95% interval lies above or below zero), the same to MPC-SAA on the cases both ran
  on, the mean decision time per step and the mean training seconds per case;
- :func:`learning_section`: the page's section, every number read from that frame.

Every method that ran is kept in the table, those that lose included.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from deepdispatch import registry
from deepdispatch.report import rst
from deepdispatch.stochastic.summary import summary_frame

__all__ = ["TITLE", "LEARNING_COLUMNS", "training_frame", "learning_frame", "learning_section"]

TITLE = "Does learning beat re-optimisation?"
REOPTIMISERS = registry.names("stochastic", family="online_optimiser", trained=False)  # mpc, mpc_saa
LEARNERS = registry.names("stochastic", trained=True)
LEARNING_COLUMNS = ["method", "cases", "pct_mean", "vs_mpc", "above_mpc", "below_mpc", "saa_cases", "vs_saa",
                    "above_saa", "below_saa", "step_ms", "train_seconds"]


def training_frame(records: Sequence[tuple[str, int, str, str | Path]]) -> pd.DataFrame:
    """(method, seed, case, train_seconds) of each training run ``(method, seed, case,
    record file)``; ValueError naming the file when its record has no ``train_seconds``."""
    rows = []
    for method, seed, case, path in records:
        record = json.loads(Path(path).read_text())
        if "train_seconds" not in record:
            raise ValueError(f"{path}: key 'train_seconds' missing (expected a training run's record)")
        rows.append({"method": method, "seed": int(seed), "case": case, "train_seconds": float(record["train_seconds"])})
    return pd.DataFrame(rows, columns=["method", "seed", "case", "train_seconds"])


def _paired(summary: pd.DataFrame, method: str, reference: str) -> tuple[int, float, int, int]:
    """(cases, mean over cases of the mean paired difference, cases above 0, below 0)."""
    g = summary[(summary["method"] == method) & (summary["case"] != "all")]
    col = f"diff_{reference}_mean"
    if g.empty or col not in g:
        return 0, float("nan"), 0, 0
    mean = pd.to_numeric(g[col], errors="coerce").to_numpy()
    half = pd.to_numeric(g[f"diff_{reference}_ci95"], errors="coerce").to_numpy()
    ok = np.isfinite(mean)
    both = ok & np.isfinite(half)
    return (int(ok.sum()), float(np.nanmean(mean)) if ok.any() else float("nan"),
            int((both & (mean - half > 0)).sum()), int((both & (mean + half < 0)).sum()))


def learning_frame(table: pd.DataFrame, training: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per re-optimiser and learning method in ``table`` (the stage's per-day rows,
    ``results/tables/stochastic.csv``), in the registry's order (module docstring);
    ``training``: :func:`training_frame` (None: no training seconds)."""
    methods = [m for m in (*REOPTIMISERS, *LEARNERS) if m in set(table["method"])]
    if not methods:
        return pd.DataFrame(columns=LEARNING_COLUMNS)
    by_mpc = summary_frame(table, reference="mpc")
    saa = "mpc_saa"
    saa_cases = sorted(set(table.loc[table["method"] == saa, "case"]))
    by_saa = summary_frame(table[table["case"].isin(saa_cases)], reference=saa) if saa_cases else None
    rows = []
    for m in methods:
        g = by_mpc[(by_mpc["method"] == m) & (by_mpc["case"] != "all")]
        _, vs_mpc, above, below = _paired(by_mpc, m, "mpc")
        s_cases, vs_saa, s_above, s_below = (_paired(by_saa, m, saa) if by_saa is not None and m != saa
                                             else (0, float("nan"), 0, 0))
        secs = float("nan")
        if training is not None and len(training):
            t = training[training["method"] == m]
            secs = float(t.groupby("case")["train_seconds"].mean().mean()) if len(t) else float("nan")
        rows.append({"method": m, "cases": int(g["case"].nunique()),
                     "pct_mean": float(pd.to_numeric(g["pct_hindsight_mean"], errors="coerce").mean()),
                     "vs_mpc": vs_mpc if m != "mpc" else 0.0, "above_mpc": above, "below_mpc": below,
                     "saa_cases": s_cases, "vs_saa": vs_saa, "above_saa": s_above, "below_saa": s_below,
                     "step_ms": 1000 * float(pd.to_numeric(g["decision_seconds_mean"], errors="coerce").mean()),
                     "train_seconds": secs})
    return pd.DataFrame(rows, columns=LEARNING_COLUMNS)


def _num(x: float, fmt: str) -> str:
    return format(x, fmt) if np.isfinite(x) else "-"


def _verdict(r) -> str:
    name = registry.label(r.method)
    if not np.isfinite(r.vs_mpc):
        return f"{name}: no MPC rows on its cases."
    text = (f"{name}: {r.pct_mean:.2f}% of hindsight on {r.cases} case(s), {r.vs_mpc:+,.2f} $/day against MPC; "
            f"ahead with its 95% interval on {r.above_mpc}, behind on {r.below_mpc}")
    if r.saa_cases:
        text += (f"; {r.vs_saa:+,.2f} $/day against MPC-SAA on its {r.saa_cases} case(s), ahead on "
                 f"{r.above_saa}, behind on {r.below_saa}")
    return text + "."


def learning_section(frame: pd.DataFrame) -> list[str]:
    """The page's section (reST lines) from :func:`learning_frame`; empty without rows."""
    if frame.empty:
        return []
    lines = rst.section(TITLE)
    lines += [rst.cell(
        "The methods that learn (a trained network, or MPC's forecast learned from the profit it realises on "
        "training days, never on a test day) against re-optimisation on the same days. Differences are paired "
        "per day, in dollars per day: the mean over cases of each case's mean, and the cases whose 95% interval "
        "lies above or below zero; against MPC-SAA on the cases MPC-SAA ran on. Decision: the mean wall time of "
        "one step's decision. Training: the mean over cases of the seconds of each case's training run, from the "
        "run's own record (a seeded method: the mean over its seeds)."), ""]
    lines += rst.list_table(
        ["method", "cases", "% of hindsight", "vs MPC ($/day)", "ahead / behind MPC", "vs MPC-SAA ($/day)",
         "ahead / behind MPC-SAA", "decision (ms/step)", "training (s/case)"],
        [[rst.cell(registry.label(r.method)), str(r.cases), _num(r.pct_mean, ".2f"),
          "-" if r.method == "mpc" else _num(r.vs_mpc, "+,.2f"),
          "-" if r.method == "mpc" else f"{r.above_mpc} / {r.below_mpc}",
          _num(r.vs_saa, "+,.2f") if r.saa_cases else "-",
          f"{r.above_saa} / {r.below_saa} of {r.saa_cases}" if r.saa_cases else "-",
          _num(r.step_ms, ".1f"), _num(r.train_seconds, ".1f")] for r in frame.itertuples()])
    learners = [r for r in frame.itertuples() if r.method in LEARNERS]
    lines += [*rst.bullets([rst.cell(_verdict(r)) for r in learners]), ""]
    ahead = [registry.label(r.method) for r in learners if np.isfinite(r.vs_mpc) and r.vs_mpc > 0
             and r.above_mpc > r.below_mpc]
    lines += [rst.cell("Ahead of MPC on average and on more cases than behind: "
                       + (", ".join(ahead) if ahead else "none of them") + "."), ""]
    return lines
