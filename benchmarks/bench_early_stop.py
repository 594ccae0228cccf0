"""What stopping a DQN training early, or evaluating it less often, would keep: traces of full
runs, and the rules on them.

A greedy evaluation never changes training (no random numbers, its own environment) and a
stopped run is the full run cut short: the exploration and team-spirit schedules are
fractions of the planned timesteps, not of the timesteps run. So the network that keep-best
keeps under an early-stopping rule is the best of the full run's evaluations up to the
point where the rule stops, and one full run per (case, seed) answers every rule exactly:
its gap and the CPU seconds it would have taken. The same holds for evaluating every k-th
episode instead of every one: the network kept is the best of those evaluations (and of
the one after training), and the CPU saved is what the skipped evaluations cost.

Traces come from one of two steps:

``run``
    Full trainings of the profile (as the pipeline trains them, from the optimum's initial
    placement), ``--jobs`` at a time, one torch thread each. Writes ``OUT/runs.csv`` (one
    row per run: optimum, profit, CPU seconds, timesteps) and ``OUT/evals/{method}/seed{S}/
    {case}.csv`` (every evaluation: episode, timesteps, greedy profit, CPU seconds).
``collect``
    The same two files from a finished pipeline run (its ``results/``): every training run's
    ``evaluations.csv`` and ``hyperparameters.json``; a run's CPU seconds are those of its
    last evaluation (the training itself, without the job's start and the files written).
``rules``
    Reads those files and prints, per rule ``(start, patience)`` (stop at the first
    evaluation past ``start`` x the planned timesteps after which ``patience`` evaluations
    in a row have not beaten the best), the mean gap over runs, the worst case's mean gap
    over seeds, the worst run, the runs whose gap grew, and the CPU seconds kept, beside
    the full runs (``rule = full``); ``--every K ...`` adds the rules "evaluate every K-th
    episode"; ``--by-n`` splits the runs by fleet size. ``--out`` writes the table as CSV.

Usage::

    python benchmarks/bench_early_stop.py run results/instances/*.json --methods ma_dqn \\
        --seeds 0 1 2 --jobs 2 --out /tmp/es
    python benchmarks/bench_early_stop.py rules /tmp/es --starts 0.5 0.6 0.7 \\
        --patience 50 100 200 400
    python benchmarks/bench_early_stop.py collect results --methods ma_dqn --out /tmp/es_run
    python benchmarks/bench_early_stop.py rules /tmp/es_run --starts --patience --every 2 3 4
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

RUN_COLUMNS = ["method", "case", "seed", "opt", "profit", "gap", "timesteps", "episodes",
               "best_episode", "cpu_seconds", "train_seconds"]


def _train_one(instance: str, opt_plan: str, method: str, seed: int, profile: str,
               config: list[str] | None) -> tuple[dict, pd.DataFrame]:
    """One full training run in this process: its row of runs.csv and its evaluations."""
    from deepdispatch.agents.callbacks import EVAL_COLUMNS
    from deepdispatch.agents.profiles import DEFAULT_TRAIN, resolve_hyper
    from deepdispatch.agents.train import train
    from deepdispatch.instance import load_instance
    from deepdispatch.plans import read_placement, read_plan, replay_plan

    train_cfg = DEFAULT_TRAIN
    if config:
        from deepdispatch.config import load_config

        base = Path(__file__).resolve().parents[1] / "config" / "config.yaml"
        train_cfg = load_config(base, *config)["train"]
    inst = load_instance(instance)
    opt = replay_plan(inst, read_plan(opt_plan, inst)).profit
    placement = read_placement(opt_plan, inst)
    hyper = resolve_hyper(train_cfg, method, profile)
    c0 = time.process_time()
    res = train(inst, method, seed, None, hyper, placement, profile=profile, threads=1)
    row = {"method": method, "case": inst.case, "seed": seed, "opt": opt, "profit": res.profit,
           "gap": (opt - res.profit) / opt, "timesteps": res.timesteps,
           "episodes": res.hyper["episodes_trained"], "best_episode": res.best_episode,
           "cpu_seconds": time.process_time() - c0, "train_seconds": res.train_seconds}
    return row, pd.DataFrame(res.evaluations, columns=EVAL_COLUMNS)


def run(args: argparse.Namespace) -> None:
    from deepdispatch.config import parse_case

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs_file = out / "runs.csv"
    done = set()
    if runs_file.exists():
        old = pd.read_csv(runs_file)
        done = set(zip(old["method"], old["case"], old["seed"], strict=True))
    jobs = []
    for f in args.instances:
        case = Path(f).stem
        for method in args.methods:
            if method == "sa_dqn" and case not in args.sa_cases:
                continue
            for seed in args.seeds:
                if (method, case, seed) not in done:
                    jobs.append((f, str(Path(args.opt_dir) / f"{case}.csv"), method, seed))
    # longest first: SA runs, then MA runs by fleet size
    jobs.sort(key=lambda j: (j[2] != "sa_dqn", -parse_case(Path(j[0]).stem).N))
    print(f"{len(jobs)} runs ({len(done)} already in {runs_file})", flush=True)
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(_train_one, *j, args.profile, args.config) for j in jobs]
        for fut in as_completed(futures):
            row, evals = fut.result()
            trace = out / "evals" / row["method"] / f"seed{row['seed']}" / f"{row['case']}.csv"
            trace.parent.mkdir(parents=True, exist_ok=True)
            evals.to_csv(trace, index=False)
            pd.DataFrame([row], columns=RUN_COLUMNS).to_csv(
                runs_file, mode="a", header=not runs_file.exists(), index=False)
            print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                           for k, v in row.items()), flush=True)


def collect(args: argparse.Namespace) -> None:
    from deepdispatch.instance import load_instance
    from deepdispatch.plans import read_plan, replay_plan

    src, out = Path(args.results), Path(args.out)
    rows, optimum = [], {}
    for method in args.methods:
        for trace in sorted((src / "train" / method).glob("seed*/*/evaluations.csv")):
            case, seed = trace.parent.name, int(trace.parent.parent.name.removeprefix("seed"))
            record = json.loads((trace.parent / "hyperparameters.json").read_text())
            if case not in optimum:
                inst = load_instance(src / "instances" / f"{case}.json")
                optimum[case] = replay_plan(inst, read_plan(src / "plans" / "opt" / f"{case}.csv",
                                                            inst)).profit
            evals = pd.read_csv(trace)
            dest = out / "evals" / method / f"seed{seed}" / f"{case}.csv"
            dest.parent.mkdir(parents=True, exist_ok=True)
            evals.to_csv(dest, index=False)
            opt = optimum[case]
            rows.append({"method": method, "case": case, "seed": seed, "opt": opt,
                         "profit": record["profit"], "gap": (opt - record["profit"]) / opt,
                         "timesteps": record["timesteps"], "episodes": record["episodes_trained"],
                         "best_episode": record["best_episode"],
                         "cpu_seconds": float(evals["cpu_seconds"].iloc[-1]),
                         "train_seconds": record["train_seconds"]})
    if not rows:
        raise SystemExit(f"{src}: no train/<method>/seed*/<case>/evaluations.csv for "
                         f"{args.methods}")
    out.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows, columns=RUN_COLUMNS).to_csv(out / "runs.csv", index=False)
    print(f"{len(rows)} runs -> {out / 'runs.csv'}")


def every_outcome(evals: pd.DataFrame, every: int) -> tuple[float, float]:
    """(kept value, CPU seconds saved) of evaluating every ``every``-th episode only: the best
    of the evaluations at episodes divisible by ``every`` and of the last row (the evaluation
    after training), and the CPU seconds of the evaluations skipped (``eval_seconds``)."""
    kept = (evals["episode"] % every == 0).to_numpy().copy()
    kept[-1] = True
    skipped = float(evals.loc[~kept, "eval_seconds"].sum())
    return float(evals.loc[kept, "value"].max()), skipped


def stop_outcome(evals: pd.DataFrame, total: int, start: float,
                 patience: int) -> tuple[float, float]:
    """(kept value, CPU seconds) of a run stopped by the rule: at the first evaluation at or
    past ``start`` x ``total`` timesteps after which the last ``patience`` evaluations have
    not beaten the best so far (strictly, by more than 1e-9, as keep-best compares). Without
    a stop: the best of all evaluations and the CPU seconds of the last one."""
    values = evals["value"].to_numpy()
    steps = evals["timesteps"].to_numpy()
    cpu = evals["cpu_seconds"].to_numpy()
    best, since = -np.inf, 0
    for i, v in enumerate(values):
        if v > best + 1e-9:
            best, since = v, 0
        else:
            since += 1
        if steps[i] >= start * total and since >= patience:
            return best, float(cpu[i])
    return best, float(cpu[-1])


def rules(args: argparse.Namespace) -> None:
    from deepdispatch.config import parse_case

    src = Path(args.dir)
    runs = pd.read_csv(src / "runs.csv")
    out_rows = []
    rule_list = ([(None, None)] + [(s, p) for s in args.starts for p in args.patience]
                 + [("every", k) for k in args.every])
    for (start, patience) in rule_list:
        rows = []
        for r in runs.itertuples():
            evals = pd.read_csv(src / "evals" / r.method / f"seed{r.seed}" / f"{r.case}.csv")
            if start is None:
                kept, cpu = r.profit, r.cpu_seconds
            elif start == "every":
                kept, saved = every_outcome(evals, patience)
                cpu = r.cpu_seconds - saved
            else:
                kept, cpu = stop_outcome(evals, int(r.timesteps), start, patience)
                # the run's CPU beyond its last evaluation (saving the files, the final plan)
                cpu += r.cpu_seconds - float(evals["cpu_seconds"].iloc[-1])
            rows.append({"method": r.method, "case": r.case, "seed": r.seed,
                         "gap": (r.opt - kept) / r.opt, "full_gap": r.gap, "cpu": cpu,
                         "full_cpu": r.cpu_seconds})
        df = pd.DataFrame(rows)
        df["group"] = (df["case"].map(lambda c: f"N = {parse_case(c).N}") if args.by_n else "all")
        for (method, group), d in df.groupby(["method", "group"]):
            per_case = d.groupby("case")["gap"].mean()
            out_rows.append({
                "method": method, "cases": group,
                "rule": ("full" if start is None else f"evaluate every {patience} episodes"
                         if start == "every" else f"start {start:g}, patience {patience}"),
                "runs": len(d), "mean_gap_pct": 100 * d["gap"].mean(),
                "worst_case_mean_pct": 100 * per_case.max(), "worst_case": per_case.idxmax(),
                "worst_run_pct": 100 * d["gap"].max(),
                "runs_worse": int((d["gap"] > d["full_gap"] + 1e-12).sum()),
                "cpu_s": d["cpu"].sum(),
                "cpu_kept_pct": 100 * d["cpu"].sum() / d["full_cpu"].sum()})
    table = pd.DataFrame(out_rows).sort_values(["method", "cases"], kind="stable")
    with pd.option_context("display.width", 200, "display.max_rows", 500):
        print(table.to_string(index=False, float_format=lambda x: f"{x:.2f}"))
    if args.out:
        table.to_csv(args.out, index=False)
    if args.markdown:
        Path(args.markdown).write_text(markdown(table))


def markdown(table: pd.DataFrame) -> str:
    """The rules table in Markdown (gaps in %, CPU in seconds and % of the full runs')."""
    lines = ["| method | cases | rule | runs | mean gap (%) | worst case mean (%) | worst case | "
             "worst run (%) | runs worse | CPU (s) | CPU kept (%) |", "|" + "---|" * 11]
    for r in table.itertuples():
        lines.append(f"| {r.method} | {r.cases} | {r.rule} | {r.runs} | {r.mean_gap_pct:.2f} | "
                     f"{r.worst_case_mean_pct:.2f} | {r.worst_case} | {r.worst_run_pct:.2f} | "
                     f"{r.runs_worse} | {r.cpu_s:,.0f} | {r.cpu_kept_pct:.1f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="full trainings with their evaluation traces")
    r.add_argument("instances", nargs="+", help="instance JSON files")
    r.add_argument("--opt-dir", default="results/plans/opt",
                   help="the optimum's plans (placement, profit)")
    r.add_argument("--methods", nargs="+", default=["ma_dqn"])
    r.add_argument("--sa-cases", nargs="+", default=["M3_N5_HDB", "M3_N5_MDB", "M3_N5_LDB"])
    r.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    r.add_argument("--profile", default="improved")
    r.add_argument("--config", nargs="+", help="config YAMLs merged on top of config/config.yaml")
    r.add_argument("--jobs", type=int, default=2)
    r.add_argument("--out", required=True,
                   help="folder of runs.csv and evals/ (runs there are kept)")
    r.set_defaults(func=run)
    c = sub.add_parser("collect", help="the traces of a finished pipeline run's trainings")
    c.add_argument("results", help="the run's results/ folder")
    c.add_argument("--methods", nargs="+", default=["ma_dqn"])
    c.add_argument("--out", required=True, help="folder of runs.csv and evals/")
    c.set_defaults(func=collect)
    q = sub.add_parser("rules",
                       help="stopping and evaluation rules on the traces of `run` or `collect`")
    q.add_argument("dir")
    q.add_argument("--starts", nargs="*", type=float, default=[0.5, 0.6, 0.7])
    q.add_argument("--patience", nargs="*", type=int, default=[50, 100, 200, 400])
    q.add_argument("--every", nargs="*", type=int, default=[],
                   help="rules 'evaluate every K-th episode' (needs eval_seconds in the traces)")
    q.add_argument("--by-n", action="store_true", help="one row per fleet size N as well as rule")
    q.add_argument("--out", help="CSV of the table")
    q.add_argument("--markdown", help="Markdown file of the table")
    q.set_defaults(func=rules)
    args = p.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
