"""Benchmark the optimiser on every instance of a folder: per-case build and solve times.

Usage::

    .venv/bin/python benchmarks/bench_optimize.py [results/instances] [--threads 1] [--out FILE.csv]
    .venv/bin/python benchmarks/bench_optimize.py --synthetic   # 36 random M<=5, N<=20, T=6 cases

Times are wall-clock seconds in this one process, run one case after another:
``build`` = energy-state graph + linopy model, ``solve`` = HiGHS, ``total`` = load +
build + solve + flow decomposition + replay through the dynamics. The target
is the 36 study cases to proven optimality in <= 30 s in total on the 2-core machine.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folder", nargs="?", default="results/instances")
    p.add_argument("--synthetic", action="store_true",
                   help="36 synthetic cases instead of a folder")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--time-limit", type=float, default=120.0, help="seconds per case")
    p.add_argument("--out", help="CSV to write the per-case table to")
    a = p.parse_args(argv)

    import pandas as pd

    from deepdispatch.instance import load_instance
    from deepdispatch.optimize import solve
    from deepdispatch.synthetic import synthetic_instance

    if a.synthetic:
        specs = [(M, N, b) for M in (3, 4, 5) for N in (5, 10, 15, 20) for b in range(3)]
        loaders = [(f"SYN_M{M}_N{N}_s{b}", lambda M=M, N=N, b=b: synthetic_instance(M, N, 6, b))
                   for M, N, b in specs]
    else:
        files = sorted(Path(a.folder).glob("*.json"))
        if not files:
            print(f"no instance files in {a.folder}; try --synthetic", file=sys.stderr)
            return 1
        loaders = [(f.stem, lambda f=f: load_instance(f)) for f in files]

    rows = []
    t_all = time.perf_counter()
    for name, load in loaders:
        t0 = time.perf_counter()
        inst = load()
        res = solve(inst, time_limit_s=a.time_limit, threads=a.threads, seed=0)
        total = time.perf_counter() - t0
        rows.append({
            "case": name, "M": inst.M, "N": inst.N, "T": inst.T,
            "energy_states": res.stats["energy_states"], "arcs": res.stats["arcs"],
            "status": res.status, "profit": res.replay_profit, "gap": res.gap,
            "build_s": res.build_seconds, "solve_s": res.solve_seconds, "total_s": total,
        })
        print(f"{name:>16}  {res.status:>10}  profit {res.replay_profit:>11,.2f}  "
              f"build {res.build_seconds:6.3f} s  solve {res.solve_seconds:6.3f} s  "
              f"total {total:6.3f} s", flush=True)
    wall = time.perf_counter() - t_all
    df = pd.DataFrame(rows)
    n_opt = int((df["status"] == "optimal").sum())
    print(f"\n{len(df)} cases, {n_opt} proven optimal; build {df['build_s'].sum():.2f} s, "
          f"solve {df['solve_s'].sum():.2f} s, total wall {wall:.2f} s "
          f"(max case {df['total_s'].max():.2f} s)")
    if a.out:
        df.to_csv(a.out, index=False)
    return 0 if n_opt == len(df) else 2


if __name__ == "__main__":
    sys.exit(main())
