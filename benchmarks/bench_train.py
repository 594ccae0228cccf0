"""Training time and optimality gap of the DQN dispatchers on given instances.

For each instance file: the optimum (``--opt-dir`` plans, ``results/plans/opt/{case}.csv``
by default, or solved here with :func:`deepdispatch.optimize.solve` when missing), then
one training run per (profile, method, seed) from the optimum's initial placement. Prints
one line per run and a summary (mean/max gap per profile and method); ``--out`` writes
the rows as CSV. One core, one training at a time.

Usage::

    python benchmarks/bench_train.py results/instances/M3_N5_*.json \\
        --profiles paper improved --methods ma_dqn --seeds 0 --out gaps.csv
    python benchmarks/bench_train.py --synthetic 3x5 4x10 5x20   # synthetic instances
    python benchmarks/bench_train.py results/instances/M3_N10_LDB.json \
        --config benchmarks/configs/team_spirit.yaml --profiles own team_ramp improved
"""

from __future__ import annotations

import argparse
import logging
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import pandas as pd  # noqa: E402

from deepdispatch.agents.profiles import DEFAULT_TRAIN, resolve_hyper  # noqa: E402
from deepdispatch.agents.train import train  # noqa: E402
from deepdispatch.instance import load_instance  # noqa: E402


def _optimum(inst, opt_dir: Path | None):
    """(profit, placement) of the optimum: from a plan file if present, else solved."""
    from deepdispatch.plans import read_placement, read_plan, replay_plan

    if opt_dir is not None:
        plan = opt_dir / f"{inst.case}.csv"
        if plan.exists():
            rep = replay_plan(inst, read_plan(plan, inst))
            return rep.profit, read_placement(plan, inst)
    from deepdispatch.optimize import solve

    res = solve(inst, time_limit_s=600)
    return res.replay_profit, res.placement


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("instances", nargs="*", help="instance JSON files")
    p.add_argument("--synthetic", nargs="*", default=[], help="MxN synthetic instances, e.g. 3x5")
    p.add_argument("--opt-dir", default="results/plans/opt", help="optimal plans directory")
    p.add_argument("--profiles", nargs="+", default=["paper", "improved"])
    p.add_argument("--methods", nargs="+", default=["ma_dqn"])
    p.add_argument("--seeds", nargs="+", type=int, default=[0])
    p.add_argument("--timesteps", type=int, help="override the profiles' training length")
    p.add_argument("--config", nargs="+", help="config YAMLs merged on top of config/config.yaml "
                   "(as Snakemake's --configfile); their train section gives the profiles")
    p.add_argument("--out", help="CSV of the runs")
    args = p.parse_args()
    logging.basicConfig(level=logging.WARNING)
    train_cfg = DEFAULT_TRAIN
    if args.config:
        from deepdispatch.config import load_config

        base = Path(__file__).resolve().parents[1] / "config" / "config.yaml"
        train_cfg = load_config(base, *args.config)["train"]

    insts = [load_instance(f) for f in args.instances]
    if args.synthetic:
        from deepdispatch.synthetic import synthetic_instance

        insts += [synthetic_instance(*map(int, s.split("x")), seed=1) for s in args.synthetic]
    rows = []
    for inst in insts:
        opt, placement = _optimum(inst, Path(args.opt_dir) if args.opt_dir else None)
        for method in args.methods:
            if method == "sa_dqn" and (inst.M + 1) ** inst.N > train_cfg["sa_max_actions"]:
                continue
            for profile in args.profiles:
                for seed in args.seeds:
                    hyper = resolve_hyper(train_cfg, method, profile)
                    t0, c0 = time.perf_counter(), time.process_time()
                    res = train(inst, method, seed, None, hyper, placement, profile=profile,
                                threads=1, timesteps=args.timesteps)
                    gap = (opt - res.profit) / opt if opt else float("nan")
                    row = {"case": inst.case, "method": method, "profile": profile, "seed": seed,
                           "opt": round(opt, 2), "profit": round(res.profit, 2),
                           "gap_pct": round(100 * gap, 3),
                           "train_seconds": round(res.train_seconds, 1),
                           "wall_seconds": round(time.perf_counter() - t0, 1),
                           "cpu_seconds": round(time.process_time() - c0, 1),
                           "timesteps": res.timesteps, "best_episode": res.best_episode}
                    rows.append(row)
                    print(" ".join(f"{k}={v}" for k, v in row.items()), flush=True)
    df = pd.DataFrame(rows)
    if not df.empty:
        print(df.groupby(["method", "profile"])["gap_pct"]
              .agg(["mean", "max", "count"]).to_string())
        print(df.groupby(["method", "profile"])[["train_seconds", "cpu_seconds"]]
              .agg(["mean", "max"]).to_string())
    if args.out:
        df.to_csv(args.out, index=False)


if __name__ == "__main__":
    main()
