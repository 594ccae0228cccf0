"""The recipe ablation's tables: one row per run and network, and each variant's mean gap.

:func:`ablation_rows` reads the runs of ``snakemake --cores 2 recipe_ablation``
(:mod:`deepdispatch.agents.ablation`), replays both plans of each run and gives one row
per (variant, selection, regime, case, seed): ``selection`` is ``final`` (the final
network, the recipe as published) or ``best`` (the best greedy evaluation, keep-best). The
gap is a fraction of the optimum (0.0175 is 1.75%). :func:`ablation_summary` gives each
(variant, selection, regime) its mean gap with a 95% bootstrap interval over (case, seed)
beside the study's published MA-DQN gap on the same cases and its interval over them;
:func:`ablation_table` lays it out, :func:`readme_block` writes the README's block.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from deepdispatch.agents.ablation import EVALUATION, SELECTIONS
from deepdispatch.agents.common import FINAL_PLAN_FILE
from deepdispatch.config import parse_case
from deepdispatch.evaluate import StudyFigures, mean_ci, study_values
from deepdispatch.instance import load_instance
from deepdispatch.plans import read_plan, replay_plan
from deepdispatch.report.render import Table, fmt_number

__all__ = ["HYPER_COLUMNS", "ROW_COLUMNS", "SUMMARY_COLUMNS", "ablation_rows",
           "ablation_summary", "ablation_table", "smallest_change", "readme_block"]

# The hyperparameters shown in each row (the recipe's unstated choices and what a variant
# may change), read from the run's hyperparameters.json.
HYPER_COLUMNS = ["reward", "learning_rate", "gamma", "exploration_fraction", "learning_starts",
                 "train_freq", "target_update_interval", "batch_size", "buffer_size",
                 "episodes", "max_timesteps"]
ROW_COLUMNS = ["variant", "selection", "regime", "case", "M", "N", "block", "seed", "profit",
               "opt_profit", "gap", "changes", "n_changes", "timesteps_trained", "best_episode",
               "train_seconds", *HYPER_COLUMNS]
SUMMARY_COLUMNS = ["variant", "selection", "regime", "changes", "n_changes", "runs", "cases",
                   "gap_percent_mean", "gap_percent_low", "gap_percent_high",
                   "gap_percent_max", "study_cases", "study_gap_percent_mean",
                   "study_gap_percent_low", "study_gap_percent_high", "within_study_interval"]
# What keep-best adds to a variant's changes, in the summary's words.
KEEP_BEST = "keep-best"


def _changes_text(changes: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in changes.items()) or "none"


def _replayed_profit(inst, path: Path) -> float:
    report = replay_plan(inst, read_plan(path, inst))
    if not report.ok:
        raise RuntimeError(f"{path}: the plan does not replay to its profit:\n{report.summary()}")
    return report.profit


def ablation_rows(runs: Sequence[dict[str, Any]], changes: dict[str, dict[str, Any]]
                  ) -> pd.DataFrame:
    """Two rows per run (the final and the best network), both plans replayed.

    Parameters
    ----------
    runs : Sequence[dict[str, Any]]
        The runs, each with ``variant``, ``regime``, ``case`` (grid id), ``seed`` and the
        paths ``run_dir`` (its hyperparameters.json, plan.csv, final_plan.csv),
        ``instance`` (JSON) and ``opt_row`` (the optimum's row CSV, column ``profit``).
    changes : dict[str, dict[str, Any]]
        Each variant's changes from the recipe (``recipe_ablation.variants``), by name.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`ROW_COLUMNS`, in the order of ``runs``, final before best.

    Raises
    ------
    RuntimeError
        When a plan does not replay to its profit, or its replayed profit differs from the
        one the run recorded (``profit`` or ``final_profit``) by more than a cent.
    ValueError
        When a run's hyperparameters.json is not that of an ablation run (no keep-best, or
        not every episode evaluated).
    """
    out = []
    for run in runs:
        run_dir = Path(run["run_dir"])
        hyper = json.loads((run_dir / "hyperparameters.json").read_text())
        wrong = {k: hyper.get(k) for k, v in EVALUATION.items() if hyper.get(k) != v}
        if wrong:
            raise ValueError(f"{run_dir}/hyperparameters.json: {wrong}, expected {EVALUATION} "
                             "(an ablation run reports its final and its best network)")
        inst = load_instance(run["instance"])
        opt = float(pd.read_csv(run["opt_row"])["profit"].iloc[0])
        case = parse_case(run["case"])
        plans = {"final": (run_dir / FINAL_PLAN_FILE, hyper["final_profit"]),
                 "best": (run_dir / "plan.csv", hyper["profit"])}
        for selection in SELECTIONS:
            path, recorded = plans[selection]
            profit = _replayed_profit(inst, path)
            if abs(profit - float(recorded)) > 0.005:
                raise RuntimeError(f"{path}: replays to ${profit:,.2f}, the run recorded "
                                   f"${float(recorded):,.2f}")
            out.append({
                "variant": run["variant"], "selection": selection, "regime": run["regime"],
                "case": case.id, "M": case.M, "N": case.N, "block": case.block,
                "seed": int(run["seed"]), "profit": round(profit, 6), "opt_profit": opt,
                "gap": (opt - profit) / opt if opt else float("nan"),
                "changes": _changes_text(changes.get(run["variant"], {})),
                "n_changes": len(changes.get(run["variant"], {})),
                "timesteps_trained": hyper["timesteps_trained"],
                "best_episode": hyper["best_episode"] if selection == "best" else None,
                "train_seconds": hyper["train_seconds"],
                **{k: hyper[k] for k in HYPER_COLUMNS},
            })
    return pd.DataFrame(out, columns=ROW_COLUMNS)


def _study_gaps(study: StudyFigures | None, cases: Sequence[str]) -> np.ndarray:
    sv = study_values(study, "gap", "ma_dqn")
    if sv is None:
        return np.array([])
    return sv.loc[sv["case"].isin(list(cases)), "value"].to_numpy(dtype=float)


def ablation_summary(rows: pd.DataFrame, study: StudyFigures | None = None) -> pd.DataFrame:
    """Each (variant, selection, regime): its mean gap over (case, seed) with a 95% interval.

    Parameters
    ----------
    rows : pandas.DataFrame
        :func:`ablation_rows`.
    study : StudyFigures, optional
        The study's figures: its MA-DQN gap on the same cases, and that gap's 95% bootstrap
        interval over the cases (None: those columns are NaN).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`SUMMARY_COLUMNS` (gaps in percent), in the order the variants,
        selections and regimes first appear in ``rows``. ``within_study_interval``: the
        mean gap lies within the study's interval.
    """
    out = []
    keys = ["variant", "selection", "regime"]
    for key, g in rows.groupby(keys, sort=False):
        gaps = 100.0 * g["gap"].to_numpy(dtype=float)
        low, high = mean_ci(gaps)
        study_gaps = _study_gaps(study, sorted(g["case"].unique()))
        s_low, s_high = mean_ci(study_gaps) if study_gaps.size else (np.nan, np.nan)
        mean = float(np.mean(gaps))
        changes, n_changes = g["changes"].iloc[0], int(g["n_changes"].iloc[0])
        if key[1] == "best":
            changes = KEEP_BEST if changes == "none" else f"{changes}, {KEEP_BEST}"
            n_changes += 1
        out.append({
            **dict(zip(keys, key, strict=True)), "changes": changes, "n_changes": n_changes,
            "runs": len(g),
            "cases": g["case"].nunique(), "gap_percent_mean": mean, "gap_percent_low": low,
            "gap_percent_high": high, "gap_percent_max": float(np.max(gaps)),
            "study_cases": int(study_gaps.size),
            "study_gap_percent_mean": float(study_gaps.mean()) if study_gaps.size else np.nan,
            "study_gap_percent_low": s_low, "study_gap_percent_high": s_high,
            "within_study_interval": bool(s_low <= mean <= s_high) if study_gaps.size else False,
        })
    return pd.DataFrame(out, columns=SUMMARY_COLUMNS)


def _interval(mean: float, low: float, high: float) -> str:
    return f"{fmt_number(mean)} [{fmt_number(low)}, {fmt_number(high)}]"


def ablation_table(summary: pd.DataFrame) -> Table:
    """The summary as the report's table: a row per variant and network, a column per regime.

    Parameters
    ----------
    summary : pandas.DataFrame
        :func:`ablation_summary`.

    Returns
    -------
    Table
        ``recipe_ablation_summary``: each cell the mean gap (%) [95% interval] over
        (case, seed), and the study's gap on the same cases with its interval over them.
    """
    regimes = list(dict.fromkeys(summary["regime"]))
    names = {"default": "ours, our inputs", "study_regime": "ours, implied inputs"}
    body_rows, index = [], []
    for (variant, selection), g in summary.groupby(["variant", "selection"], sort=False):
        cells = {}
        for regime in regimes:
            r = g[g["regime"] == regime]
            cells[names.get(regime, regime)] = (
                _interval(*r[["gap_percent_mean", "gap_percent_low", "gap_percent_high"]]
                          .iloc[0]) if len(r) else "–")
        first = g.iloc[0]
        cells["study (same cases)"] = (
            _interval(first["study_gap_percent_mean"], first["study_gap_percent_low"],
                      first["study_gap_percent_high"]) if first["study_cases"] else "–")
        cells["runs"] = str(int(g["runs"].iloc[0]))
        body_rows.append(cells)
        index.append((variant, "final network" if selection == "final" else "best kept",
                      first["changes"]))
    body = pd.DataFrame(body_rows, index=pd.MultiIndex.from_tuples(
        index, names=["variant", "network", "changes from the recipe"]))
    notes = ["Mean optimality gap (%) over the (case, seed) runs with its 95% percentile "
             "bootstrap interval; the study's MA-DQN gap is its published one on the same "
             "cases, with the interval over those cases.",
             "final network: the recipe as published; best kept: the network whose greedy "
             "plan earned most in the evaluations after every episode (the same run)."]
    return Table(name="recipe_ablation_summary",
                 title="The study's recipe, one unstated choice at a time", data=summary,
                 body=body, notes=notes)


def smallest_change(summary: pd.DataFrame) -> pd.Series | None:
    """The variant with the fewest changes whose mean gap lies within the study's interval.

    Parameters
    ----------
    summary : pandas.DataFrame
        :func:`ablation_summary`.

    Returns
    -------
    pandas.Series or None
        Its summary row (the first in order among those with as few changes; keep-best
        counts as one), or None when no variant reaches the study's interval in every
        regime it ran in.
    """
    ok = summary.groupby(["variant", "selection"], sort=False)["within_study_interval"].all()
    if not ok.any():
        return None
    first = summary.drop_duplicates(["variant", "selection"]).set_index(["variant", "selection"])
    cand = first.loc[ok[ok].index]
    return cand.sort_values("n_changes", kind="stable").iloc[0]


def readme_block(summary: pd.DataFrame, table: Table) -> str:
    """The README's recipe-ablation block: the table and the smallest change, if any.

    Parameters
    ----------
    summary : pandas.DataFrame
        :func:`ablation_summary`.
    table : Table
        :func:`ablation_table` of it.

    Returns
    -------
    str
        Markdown, ending with a newline.
    """
    runs = int(summary["runs"].iloc[0]) if len(summary) else 0
    lines = ["Results of `snakemake --cores 2 recipe_ablation` (generated by "
             "`scripts/update_readme_status.py`; do not edit by hand).", "",
             f"The study's MA-DQN recipe (profile `paper`) on {runs} (case, seed) runs per "
             "regime, one unstated choice changed at a time.", "", table.to_markdown().rstrip(),
             ""]
    best = smallest_change(summary)
    if best is None:
        lines.append("No variant brings the recipe's mean gap within the study's interval.")
    else:
        lines.append(f"Smallest change that brings the mean gap within the study's interval: "
                     f"{best['changes']} (variant `{best.name[0]}`, {best.name[1]} network).")
    return "\n".join(lines) + "\n"
