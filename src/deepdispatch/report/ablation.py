"""The recipe ablation's tables: one row per run and network, and each variant's mean gap.

:func:`ablation_rows` reads the runs of ``snakemake --cores 2 recipe_ablation``
(:mod:`deepdispatch.agents.ablation`), replays both plans of each run and gives one row
per (variant, selection, regime, case, seed): ``selection`` is ``final`` (the final
network, the recipe as published) or ``best`` (the best greedy evaluation, keep-best). The
gap is a fraction of the optimum (0.0175 is 1.75%). :func:`ablation_summary` gives each
(variant, selection, regime) its mean gap with a 95% bootstrap interval over (case, seed)
beside the study's published MA-DQN gap on the same cases and its interval over them;
:func:`ablation_table` lays it out, :func:`readme_block` writes the README's block.

Whether the training is long enough: :func:`training_progress` reads every run's greedy
evaluations (one after every episode) and gives the greedy plan's mean gap over the middle
and the last tenth of them, and the best plan's gap so far at half, three quarters and the
end of the training; :func:`progress_summary` averages them per (variant, regime), with a
95% bootstrap interval of the change from the middle to the last tenth, and
:func:`progress_table` lays that out.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from deepdispatch.agents.ablation import EVALUATION, SELECTIONS
from deepdispatch.agents.callbacks import EVALS_FILE
from deepdispatch.agents.common import FINAL_PLAN_FILE
from deepdispatch.config import parse_case
from deepdispatch.evaluate import StudyFigures, mean_ci, study_values
from deepdispatch.instance import load_instance
from deepdispatch.plans import read_plan, replay_plan
from deepdispatch.report.render import Table, fmt_number

__all__ = ["HYPER_COLUMNS", "ROW_COLUMNS", "SUMMARY_COLUMNS", "PROGRESS_COLUMNS",
           "PROGRESS_SUMMARY_COLUMNS", "ablation_rows", "ablation_summary", "ablation_table",
           "smallest_change", "readme_block", "training_progress", "progress_summary",
           "progress_table"]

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
# The best plan's gap so far at these fractions of a run's evaluations (column: fraction).
BEST_SO_FAR = {"best_gap_half": 0.5, "best_gap_three_quarters": 0.75, "best_gap_end": 1.0}
# The regimes' names in the tables: the default inputs, and those the study's regime implies.
REGIME_NAMES = {"default": "our inputs", "study_regime": "implied inputs"}
# One row per run: gaps in percent of the optimum.
PROGRESS_COLUMNS = ["variant", "regime", "case", "seed", "evaluations", "greedy_gap_middle",
                    "greedy_gap_last", *BEST_SO_FAR]
PROGRESS_SUMMARY_COLUMNS = ["variant", "regime", "runs", "greedy_gap_middle", "greedy_gap_last",
                            "change", "change_low", "change_high", "runs_improving",
                            *BEST_SO_FAR]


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
    names = {r: f"ours, {n}" for r, n in REGIME_NAMES.items()}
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


def training_progress(runs: Sequence[dict[str, Any]]) -> pd.DataFrame:
    """How far each run's greedy plan was from the optimum along its training.

    Parameters
    ----------
    runs : Sequence[dict[str, Any]]
        The runs, as :func:`ablation_rows` takes them (``run_dir`` holds the run's
        ``evaluations.csv``: one greedy evaluation after every episode, column ``value``
        its profit).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`PROGRESS_COLUMNS`, one row per run in the order of ``runs``, gaps in
        percent of the optimum: ``greedy_gap_middle`` and ``greedy_gap_last``, the mean gap
        of the greedy plans over the middle and the last tenth of the evaluations (at least
        one each); ``best_gap_half``, ``best_gap_three_quarters`` and ``best_gap_end``, the
        gap of the best plan evaluated up to that fraction of them.

    Raises
    ------
    ValueError
        When a run's evaluations.csv has no ``value`` column or no rows.
    """
    out = []
    for run in runs:
        path = Path(run["run_dir"]) / EVALS_FILE
        evals = pd.read_csv(path)
        if "value" not in evals.columns or evals.empty:
            raise ValueError(f"{path}: expected a column 'value' with a row per evaluation, "
                             f"got columns {list(evals.columns)} and {len(evals)} rows")
        opt = float(pd.read_csv(run["opt_row"])["profit"].iloc[0])
        value = evals["value"].to_numpy(dtype=float)
        gap = 100.0 * (opt - value) / opt
        best = 100.0 * (opt - np.maximum.accumulate(value)) / opt
        n = value.size
        k = max(n // 10, 1)
        start = (n - k) // 2
        out.append({
            "variant": run["variant"], "regime": run["regime"],
            "case": parse_case(run["case"]).id, "seed": int(run["seed"]), "evaluations": n,
            "greedy_gap_middle": float(gap[start:start + k].mean()),
            "greedy_gap_last": float(gap[-k:].mean()),
            **{c: float(best[max(int(np.ceil(f * n)) - 1, 0)]) for c, f in BEST_SO_FAR.items()},
        })
    return pd.DataFrame(out, columns=PROGRESS_COLUMNS)


def progress_summary(progress: pd.DataFrame) -> pd.DataFrame:
    """Each (variant, regime): the mean of :func:`training_progress` over its runs.

    Parameters
    ----------
    progress : pandas.DataFrame
        :func:`training_progress`.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`PROGRESS_SUMMARY_COLUMNS`, in the order the (variant, regime) pairs
        first appear: the means (percent), ``change`` the mean of greedy_gap_last -
        greedy_gap_middle (points; negative: the greedy plan still improved) with its 95%
        bootstrap interval, and ``runs_improving`` the runs whose last tenth is closer to
        the optimum than their middle one.
    """
    out = []
    for (variant, regime), g in progress.groupby(["variant", "regime"], sort=False):
        change = (g["greedy_gap_last"] - g["greedy_gap_middle"]).to_numpy(dtype=float)
        low, high = mean_ci(change)
        out.append({
            "variant": variant, "regime": regime, "runs": len(g),
            "greedy_gap_middle": float(g["greedy_gap_middle"].mean()),
            "greedy_gap_last": float(g["greedy_gap_last"].mean()),
            "change": float(change.mean()), "change_low": low, "change_high": high,
            "runs_improving": int((change < 0).sum()),
            **{c: float(g[c].mean()) for c in BEST_SO_FAR},
        })
    return pd.DataFrame(out, columns=PROGRESS_SUMMARY_COLUMNS)


def progress_table(summary: pd.DataFrame) -> Table:
    """:func:`progress_summary` as the report's table: a row per variant and regime.

    Parameters
    ----------
    summary : pandas.DataFrame
        :func:`progress_summary`.

    Returns
    -------
    Table
        ``recipe_ablation_progress``: the greedy plan's mean gap (%) in the middle and the
        last tenth of the training, the change with its interval and the runs that
        improved, and the best plan's gap so far at half, three quarters and the end.
    """
    body = pd.DataFrame({
        "greedy, middle tenth": [fmt_number(v) for v in summary["greedy_gap_middle"]],
        "greedy, last tenth": [fmt_number(v) for v in summary["greedy_gap_last"]],
        "change (points)": [_interval(*r) for r in summary[["change", "change_low",
                                                              "change_high"]].to_numpy()],
        "runs improving": [f"{int(i)} of {int(n)}"
                           for i, n in summary[["runs_improving", "runs"]].to_numpy()],
        "best so far, half": [fmt_number(v) for v in summary["best_gap_half"]],
        "three quarters": [fmt_number(v) for v in summary["best_gap_three_quarters"]],
        "end": [fmt_number(v) for v in summary["best_gap_end"]],
    }, index=pd.MultiIndex.from_arrays(
        [summary["variant"], [REGIME_NAMES.get(r, r) for r in summary["regime"]]],
        names=["variant", "instances"]))
    notes = ["Mean optimality gap (%) over the (case, seed) runs of the greedy plans evaluated "
             "after every episode: over the middle and the last tenth of the training, and "
             "of the best plan evaluated so far at half, three quarters and the end (the "
             "kept network's). Change: last tenth minus middle tenth, with its 95% "
             "percentile bootstrap interval over the runs; negative while the training "
             "still improves the greedy plan."]
    return Table(name="recipe_ablation_progress",
                 title="The study's recipe along its training: is it long enough?",
                 data=summary, body=body, notes=notes)
