"""A learned forecast for the rolling horizon: a scale of the mean, or the mean plus a share
of the demand's standard deviation.

``mpc_tuned`` plans against ``scale`` x the mean demand after step t, the scale the one of
its grid that earns most on training days (:mod:`deepdispatch.stochastic.tuned`). Under
Poisson demand a route-step of mean m has standard deviation sqrt(m), so a scale raises a
thin route's forecast by less than its spread and a busy one's by more. This benchmark
tries the other shape: ``mean + z x sqrt(mean)``, the z of a grid that earns most on the
same training days (ties to the smallest |z|; z = 0 is ``mpc``), beside ``mpc_tuned``'s
scale tuned here on those days, ``mpc``, and the better of the two shapes by their best
training profit (``either``).

Per case: the training days are the stage's (seed 0's training stream, none equal to a
day of the case's pilot or test scenario files, :func:`deepdispatch.stochastic.trained.
stochastic_days`); the test days are the pilot's (``results/scenarios/pilot/CASE.csv``),
every method from the optimum's placement, on one flow model (re-solves without HiGHS's
feasibility jump, as the stage's); % of hindsight from the stage's pilot rows of
``hindsight`` (``results/stochastic/pilot/rows/hindsight/CASE.csv``). Paired differences per
day with their 95% interval (1.96 standard errors).

Usage::

    python benchmarks/bench_forecast_quantile.py results --cases M4_N10_MDB M5_N20_LDB \\
        --out /tmp/fq.csv
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from deepdispatch.instance import load_instance
from deepdispatch.optimize.resolve import FlowResolver
from deepdispatch.plans import read_placement
from deepdispatch.policy import run_online
from deepdispatch.stochastic.defaults import DEFAULTS
from deepdispatch.stochastic.mpc import ONE_FUTURE_FEASIBILITY_JUMP, _RollingPolicy
from deepdispatch.stochastic.scenario_files import read_scenarios, scenario_instance
from deepdispatch.stochastic.scenarios import DemandModel
from deepdispatch.stochastic.trained import stochastic_days
from deepdispatch.stochastic.tuned import kept_scale

SCALES = tuple(DEFAULTS["mpc_tuned"]["scales"])
ZS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.25)


def forecast(mean: np.ndarray, kind: str, value: float) -> np.ndarray:
    """The demand planned against after step t: ``value`` x mean (``scale``), or
    mean + ``value`` x sqrt(mean) (``z``)."""
    m = np.asarray(mean, dtype=float)
    return value * m if kind == "scale" else m + value * np.sqrt(m)


def play(resolver: FlowResolver, plan_for: np.ndarray, days, placement) -> np.ndarray:
    """Each day's profit of the rolling horizon planning against ``plan_for``."""
    pol = _RollingPolicy(resolver, plan_for[None])
    runs = [run_online(day, pol, placement) for day in days]
    if any(r.status != "ok" for r in runs):
        raise SystemExit(f"{resolver.mean.case}: a day did not end ok")
    return np.array([r.profit for r in runs])


def _interval(d: np.ndarray) -> tuple[float, float]:
    return float(d.mean()), float(1.96 * d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else 0.0


def measure(results: Path, case: str, train_days: int) -> dict:
    """One case's row."""
    inst = load_instance(results / "instances" / f"{case}.json")
    placement = read_placement(results / "plans" / "opt" / f"{case}.csv", inst)
    pilot = read_scenarios(results / "scenarios" / "pilot" / f"{case}.csv", inst)
    test_file = results / "scenarios" / "test" / f"{case}.csv"
    exclude = pilot.demand
    if test_file.exists():
        exclude = np.concatenate([exclude, read_scenarios(test_file, inst).demand])
    train, _ = stochastic_days(inst, DemandModel(), 0, 0, train_days, exclude)
    train_insts = [scenario_instance(inst, d, k) for k, d in enumerate(train)]
    test_insts = [scenario_instance(inst, pilot.demand[s], s) for s in range(len(pilot))]
    hind = pd.read_csv(results / "stochastic" / "pilot" / "rows" / "hindsight" / f"{case}.csv")
    hindsight = hind.sort_values("scenario")["profit"].to_numpy()
    resolver = FlowResolver(inst, 1, feasibility_jump=ONE_FUTURE_FEASIBILITY_JUMP)
    t0 = time.process_time()
    scale_means = [play(resolver, forecast(inst.demand, "scale", s), train_insts,
                        placement).mean() for s in SCALES]
    t1 = time.process_time()
    z_means = [play(resolver, forecast(inst.demand, "z", z), train_insts, placement).mean()
               for z in ZS]
    t2 = time.process_time()
    scale = kept_scale(SCALES, scale_means)
    z = ZS[max(range(len(ZS)), key=lambda i: (round(z_means[i], 6), -abs(ZS[i])))]
    mpc = play(resolver, forecast(inst.demand, "scale", 1.0), test_insts, placement)
    tuned = play(resolver, forecast(inst.demand, "scale", scale), test_insts, placement)
    quant = play(resolver, forecast(inst.demand, "z", z), test_insts, placement)
    d_mpc, h_mpc = _interval(quant - mpc)
    d_tuned, h_tuned = _interval(quant - tuned)
    d_tm, h_tm = _interval(tuned - mpc)
    # the better shape by training profit (ties to the scale, mpc_tuned's)
    quant_wins = round(max(z_means), 6) > round(max(scale_means), 6)
    either = quant if quant_wins else tuned
    d_em, h_em = _interval(either - mpc)
    pct = [100 * float(x.sum() / hindsight.sum()) for x in (mpc, tuned, quant, either)]
    return {"case": case, "test_days": len(test_insts), "scale": scale, "z": z,
            "train_scale_profit": max(scale_means), "train_z_profit": max(z_means),
            "either_shape": "z" if quant_wins else "scale",
            "mpc_pct": pct[0], "mpc_tuned_pct": pct[1], "quantile_pct": pct[2],
            "either_pct": pct[3], "either_minus_mpc": d_em, "either_minus_mpc_hw": h_em,
            "tuned_minus_mpc": d_tm, "tuned_minus_mpc_hw": h_tm,
            "quantile_minus_mpc": d_mpc, "quantile_minus_mpc_hw": h_mpc,
            "quantile_minus_tuned": d_tuned, "quantile_minus_tuned_hw": h_tuned,
            "tune_cpu_scale": t1 - t0, "tune_cpu_z": t2 - t1}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results", type=Path, help="a run's results/ folder")
    ap.add_argument("--cases", nargs="+", help="case ids (default: every pilot file's case)")
    ap.add_argument("--train-days", type=int, default=DEFAULTS["mpc_tuned"]["days"])
    ap.add_argument("--out", type=Path, help="CSV of the per-case rows")
    args = ap.parse_args(argv)
    cases = args.cases or sorted(p.stem for p in (args.results / "scenarios" / "pilot").glob(
        "*.csv"))
    rows = []
    for case in cases:
        rows.append(measure(args.results, case, args.train_days))
        print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                       for k, v in rows[-1].items()), flush=True)
    table = pd.DataFrame(rows)
    if args.out:
        table.to_csv(args.out, index=False)
    ahead = ((table["quantile_minus_mpc"] - table["quantile_minus_mpc_hw"]) > 0).sum()
    behind = ((table["quantile_minus_mpc"] + table["quantile_minus_mpc_hw"]) < 0).sum()
    t_ahead = ((table["tuned_minus_mpc"] - table["tuned_minus_mpc_hw"]) > 0).sum()
    e_ahead = ((table["either_minus_mpc"] - table["either_minus_mpc_hw"]) > 0).sum()
    print(f"\n{len(table)} cases: % of hindsight mpc {table['mpc_pct'].mean():.2f}, "
          f"mpc_tuned {table['mpc_tuned_pct'].mean():.2f} (ahead of mpc on {t_ahead}), "
          f"quantile {table['quantile_pct'].mean():.2f} (ahead of mpc on {ahead}, behind on "
          f"{behind}); quantile - mpc_tuned ${table['quantile_minus_tuned'].mean():+.1f} a day; "
          f"the better shape on training days {table['either_pct'].mean():.2f} (ahead of mpc "
          f"on {e_ahead})")


if __name__ == "__main__":
    main()
