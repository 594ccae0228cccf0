"""``mpc``'s re-solves with and without HiGHS's feasibility jump, on the stage's pilot days.

Each case's pilot days (``results/scenarios/pilot/CASE.csv``) are played by ``mpc``
(:class:`deepdispatch.stochastic.mpc.MPCPolicy`) from the optimum's placement twice per
repeat, the heuristic on (HiGHS's default) and off, in turn, in one process. Per case:
the mean HiGHS time of a re-solve each way, the days whose profit differs (a re-solve
ends at the same optimum either way, not always at the same optimal flow) and the mean
difference of the profit per day.

Usage::

    python benchmarks/bench_feasibility_jump.py results --cases M3_N10_MDB M4_N15_MDB \\
        --repeat 2 --out /tmp/fj.csv
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from deepdispatch.instance import load_instance
from deepdispatch.plans import read_placement
from deepdispatch.policy import run_online
from deepdispatch.stochastic.mpc import MPCPolicy
from deepdispatch.stochastic.scenario_files import read_scenarios, scenario_instance


def measure(results: Path, case: str, repeat: int) -> dict:
    """One case's row: mean solve seconds with the heuristic on and off, profit changes."""
    inst = load_instance(results / "instances" / f"{case}.json")
    placement = read_placement(results / "plans" / "opt" / f"{case}.csv", inst)
    sc = read_scenarios(results / "scenarios" / "pilot" / f"{case}.csv", inst)
    days = [scenario_instance(inst, sc.demand[s], s) for s in range(len(sc))]
    seconds: dict[bool, list[float]] = {True: [], False: []}
    profits: dict[bool, np.ndarray] = {}
    for _ in range(repeat):
        for jump in (True, False):
            pol = MPCPolicy(inst, feasibility_jump=jump)
            runs = [run_online(day, pol, placement) for day in days]
            if any(r.status != "ok" for r in runs):
                raise SystemExit(f"{case}: a day did not end ok with feasibility_jump={jump}")
            seconds[jump].extend(pol.resolver.solve_seconds)
            profits[jump] = np.array([r.profit for r in runs])
    diff = profits[False] - profits[True]
    on, off = float(np.mean(seconds[True])), float(np.mean(seconds[False]))
    return {"case": case, "days": len(days), "solves": len(seconds[True]) // repeat,
            "ms_per_solve_on": 1e3 * on, "ms_per_solve_off": 1e3 * off,
            "saved_pct": 100 * (1 - off / on),
            "days_differing": int((np.abs(diff) > 0.005).sum()),
            "mean_profit_on": float(profits[True].mean()),
            "mean_difference": float(diff.mean())}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results", type=Path, help="a run's results/ folder")
    ap.add_argument("--cases", nargs="+", help="case ids (default: every pilot file's case)")
    ap.add_argument("--repeat", type=int, default=1, help="on/off pairs per case")
    ap.add_argument("--out", type=Path, help="CSV of the per-case rows")
    args = ap.parse_args(argv)
    cases = args.cases or sorted(p.stem for p in (args.results / "scenarios" / "pilot").glob(
        "*.csv"))
    if not cases:
        raise SystemExit(f"{args.results}: no scenarios/pilot/*.csv")
    rows = pd.DataFrame([measure(args.results, c, args.repeat) for c in cases])
    if args.out:
        rows.to_csv(args.out, index=False)
    print(rows.to_markdown(index=False, floatfmt=".2f"))
    total_on = (rows["ms_per_solve_on"] * rows["solves"]).sum()
    total_off = (rows["ms_per_solve_off"] * rows["solves"]).sum()
    print(f"\n{len(rows)} cases: HiGHS {total_on / 1e3:.1f} s with the feasibility jump, "
          f"{total_off / 1e3:.1f} s without ({100 * (1 - total_off / total_on):.0f}% less); "
          f"days differing {int(rows['days_differing'].sum())} of {int(rows['days'].sum())}, "
          f"mean profit difference ${rows['mean_difference'].mean():+.2f} a day")


if __name__ == "__main__":
    main()
