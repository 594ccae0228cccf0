"""What a cheaper tuning of ``mpc_tuned`` would keep: fewer training days, a smaller grid, racing.

``mpc_tuned`` plays every scale of its grid on every training day and keeps the scale that
earned most on average (``deepdispatch.stochastic.tuned``); its record holds every scale's
profit on every day (``tuning.day_profits``). A tuning on the first d of those days, on a
subset of the grid, or by racing (every scale on the first d days, then the best h of them
on the rest) is therefore a question about those numbers alone: which scale it keeps, and
how many of the full tuning's day-runs (its CPU) it needs.

``rules``
    Per rule: the cases whose kept scale differs from the full tuning's, and the share of
    the day-runs; ``--out`` writes a CSV of the kept scale per (rule, case).
``score``
    The test-day profit of the scales that a rule keeps and the stage did not: each
    (case, scale) of ``--pairs`` is played by ``deepdispatch online mpc_tuned`` on the
    case's pilot and test scenario files, and its mean profit per day is set beside the
    stage's ``mpc_tuned`` rows on the same days (``results/tables/stochastic.csv``).

Usage::

    python benchmarks/bench_tuning_grid.py rules results --days 5 10 15 20 \\
        --grids 1.0,1.1,1.2,1.3 --race 10:2 10:3 --out /tmp/tuning_rules.csv
    python benchmarks/bench_tuning_grid.py score results --pairs M4_N10_HDB:1.2 --work /tmp/tg
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from deepdispatch.stochastic.tuned import kept_scale

METHOD = "mpc_tuned"


def read_records(results: Path, seed: int = 0) -> dict[str, dict]:
    """{case: the tuning of its record} of the stage's ``mpc_tuned`` runs of ``seed``."""
    out = {}
    for path in sorted((results / "stochastic" / "train" / METHOD / f"seed{seed}").glob(
            "*/hyperparameters.json")):
        tuning = json.loads(path.read_text())["tuning"]
        if not tuning.get("day_profits"):
            raise SystemExit(f"{path}: no tuning.day_profits (a record of an older version)")
        out[path.parent.name] = tuning
    if not out:
        raise SystemExit(f"{results}: "
                         f"no stochastic/train/{METHOD}/seed{seed}/*/hyperparameters.json")
    return out


def rule_outcome(tuning: dict, days: int | None = None, grid: list[float] | None = None,
                 race: tuple[int, int] | None = None) -> tuple[float, int]:
    """(kept scale, day-runs) of one rule on one case's tuning."""
    scales = [float(s) for s in tuning["scales"]]
    profits = np.asarray(tuning["day_profits"], dtype=float)  # scales x days
    n_days = profits.shape[1]
    idx = list(range(len(scales))) if grid is None else [
        i for i, s in enumerate(scales) if any(abs(s - g) < 1e-9 for g in grid)]
    if race is not None:
        first, keep = race
        head = [float(profits[i, :first].mean()) for i in idx]
        order = sorted(range(len(idx)), key=lambda j: (round(head[j], 6), -abs(scales[idx[j]] - 1)),
                       reverse=True)
        finalists = [idx[j] for j in order[:keep]]
        means = [float(profits[i].mean()) for i in finalists]
        return (kept_scale([scales[i] for i in finalists], means),
                len(idx) * first + len(finalists) * (n_days - first))
    d = n_days if days is None else min(days, n_days)
    means = [float(profits[i, :d].mean()) for i in idx]
    return kept_scale([scales[i] for i in idx], means), len(idx) * d


def rules(args: argparse.Namespace) -> None:
    records = read_records(Path(args.results), args.seed)
    specs: list[tuple[str, dict]] = [("full", {})]
    specs += [(f"first {d} days", {"days": d}) for d in args.days]
    for g in args.grids:
        grid = [float(x) for x in g.split(",")]
        specs.append((f"grid {g}", {"grid": grid}))
    for r in args.race:
        first, keep = (int(x) for x in r.split(":"))
        specs.append((f"race: all on {first} days, best {keep} on the rest",
                      {"race": (first, keep)}))
    kept_rows, table = [], []
    for name, spec in specs:
        changed, runs, full_runs = [], 0, 0
        for case, tuning in records.items():
            full_scale, full_n = rule_outcome(tuning)
            scale, n = rule_outcome(tuning, **spec)
            runs, full_runs = runs + n, full_runs + full_n
            kept_rows.append({"rule": name, "case": case, "scale": scale, "full_scale": full_scale})
            if abs(scale - full_scale) > 1e-9:
                changed.append(f"{case}:{scale:g}")
        table.append({"rule": name, "cases": len(records), "changed": len(changed),
                      "day_runs_pct": 100 * runs / full_runs, "changed_cases": " ".join(changed)})
    out = pd.DataFrame(table)
    with pd.option_context("display.width", 250, "display.max_colwidth", 200):
        print(out.to_string(index=False, float_format=lambda x: f"{x:.1f}"))
    full = pd.DataFrame(kept_rows).query("rule == 'full'")
    print("\nkept scale of the full tuning:", full["scale"].value_counts().sort_index().to_dict())
    seconds = [float(t["seconds"]) for t in records.values()]
    print(f"tuning CPU: mean {np.mean(seconds):.1f} s, max {np.max(seconds):.1f} s per case, "
          f"{np.sum(seconds):,.0f} s over {len(seconds)} cases")
    if args.out:
        pd.DataFrame(kept_rows).to_csv(args.out, index=False)


def score(args: argparse.Namespace) -> None:
    results, work = Path(args.results), Path(args.work)
    table = pd.read_csv(results / "tables" / "stochastic.csv")
    rows = []
    for pair in args.pairs:
        case, scale = pair.split(":")
        run = results / "stochastic" / "train" / METHOD / f"seed{args.seed}" / case
        record = json.loads((run / "hyperparameters.json").read_text())
        alt = work / f"{case}_{scale}"
        alt.mkdir(parents=True, exist_ok=True)
        (alt / "hyperparameters.json").write_text(json.dumps({**record, "scale": float(scale)}))
        days = []
        t0 = time.perf_counter()
        for kind in ("pilot", "test"):
            scenarios = results / "scenarios" / kind / f"{case}.csv"
            if not scenarios.exists():
                continue
            out_rows = alt / f"rows_{kind}.csv"
            subprocess.run([str(Path(sys.executable).parent / "deepdispatch"), "online", METHOD,
                            str(results / "instances" / f"{case}.json"), str(scenarios),
                            "--out", str(alt / f"plans_{kind}.csv"), "--rows", str(out_rows),
                            "--run", str(alt)], check=True, capture_output=True)
            days.append(pd.read_csv(out_rows))
        mine = pd.concat(days, ignore_index=True)[["scenario", "profit"]]
        stage = table[(table["method"] == METHOD) & (table["case"] == case)][["scenario", "profit"]]
        both = mine.merge(stage, on="scenario", suffixes=("_alt", "_stage"))
        diff = both["profit_alt"] - both["profit_stage"]
        half = 1.96 * diff.std(ddof=1) / np.sqrt(len(diff)) if len(diff) > 1 else float("nan")
        rows.append({"case": case, "scale": float(scale), "stage_scale": float(record["scale"]),
                     "days": len(both), "alt_minus_stage": float(diff.mean()), "ci95": float(half),
                     "seconds": time.perf_counter() - t0})
        print(rows[-1], flush=True)
    print(pd.DataFrame(rows).to_string(index=False, float_format=lambda x: f"{x:.2f}"))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("rules", help="the scale each cheaper tuning keeps, from the records")
    r.add_argument("results", help="the run's results/ folder")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--days", nargs="*", type=int, default=[5, 10, 15, 20])
    r.add_argument("--grids", nargs="*", default=[],
                   help="comma-separated scales, e.g. 1.0,1.1,1.2")
    r.add_argument("--race", nargs="*", default=[], help="FIRST:KEEP, e.g. 10:2")
    r.add_argument("--out", help="CSV of the kept scale per rule and case")
    r.set_defaults(func=rules)
    s = sub.add_parser("score", help="test-day profit of other scales against the stage's")
    s.add_argument("results")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--pairs", nargs="+", required=True, help="CASE:SCALE")
    s.add_argument("--work", required=True, help="folder for the runs' files")
    s.set_defaults(func=score)
    args = p.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
