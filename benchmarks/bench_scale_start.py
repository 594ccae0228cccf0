"""What the MIP start buys on the scale cases: the whole-day exact model from no start, from
the greedy plan, and from the rolling horizon's plan (the scale stage's optimiser).

Usage::

    .venv/bin/python benchmarks/bench_scale_start.py [--cases M5_N20_DAY,M8_N50_DAY]
        [--time-limit 120] [--starts none,greedy,rolling] [--out results/benchmarks/scale_start.csv]

Reads ``results/instances/{case}.json`` (``snakemake --cores 2 scale_instances``). One
process, one HiGHS thread, the solves one after another. Columns: ``start`` the MIP start,
``start_profit`` its model value ($; for ``rolling`` the time to build it is
``start_seconds``), ``status``/``profit``/``bound`` of the solve (the bound is HiGHS' dual
bound on the exact model: certified), ``bracket_pct`` = 100 (bound - profit) / bound,
``solve_seconds`` HiGHS' time, ``total_seconds`` start + build + solve. The rolling
horizon uses ``scale.rolling`` of ``config/config.yaml``.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import pandas as pd

from deepdispatch.config import load_config
from deepdispatch.instance import load_instance
from deepdispatch.optimize import solve
from deepdispatch.optimize.rolling import rolling_horizon

ROOT = Path(__file__).resolve().parents[1]


def run_case(case: str, starts: list[str], time_limit_s: float, rolling: dict) -> list[dict]:
    inst = load_instance(ROOT / "results/instances" / f"{case}.json")
    out = []
    for start in starts:
        t0 = time.perf_counter()
        flow, start_s, start_profit = None, 0.0, math.nan
        if start == "rolling":
            rh = rolling_horizon(inst, window=int(rolling["window"]), commit=int(rolling["commit"]),
                                 time_limit_s=float(rolling["time_limit_s"]))
            flow, start_s, start_profit = rh.flow, rh.seconds, rh.objective
        res = solve(inst, time_limit_s=time_limit_s,
                    start=flow if start == "rolling" else (None if start == "none" else start))
        if start == "greedy":
            start_profit = res.stats["start_objective"]
        profit = res.replay_profit if res.replay_profit is not None else math.nan
        row = {"case": case, "M": inst.M, "N": inst.N, "T": inst.T, "start": start,
               "start_profit": round(start_profit, 2), "start_seconds": round(start_s, 2),
               "status": res.status, "profit": round(profit, 2), "bound": round(res.bound, 2),
               "bracket_pct": (round(100 * (res.bound - profit) / abs(res.bound), 4)
                               + 0.0  # no -0.0
                               if not math.isnan(profit) else math.nan),
               "solve_seconds": round(res.solve_seconds, 2),
               "total_seconds": round(time.perf_counter() - t0, 2)}
        print(row, flush=True)
        out.append(row)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases",
                    default=",".join(load_config(ROOT / "config/config.yaml")["scale"]["cases"]))
    ap.add_argument("--starts", default="none,greedy,rolling")
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--out", default=str(ROOT / "results/benchmarks/scale_start.csv"))
    a = ap.parse_args()
    rolling = load_config(ROOT / "config/config.yaml")["scale"]["rolling"]
    rows = []
    for case in a.cases.split(","):
        rows += run_case(case, a.starts.split(","), a.time_limit, rolling)
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    df = pd.DataFrame(rows)
    df.to_csv(out, index=False)
    print(df.to_markdown(index=False))


if __name__ == "__main__":
    main()
