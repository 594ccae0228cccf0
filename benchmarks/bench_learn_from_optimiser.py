"""Do dispatchers that learn from the optimiser beat re-optimisation on uncertain days?

For each case: the optimum's placement, the stage's pilot test days (the first
``--days`` days of the test stream, Poisson around the mean day), and on them the hindsight
bound, ``mpc``, ``mpc_tuned`` (:func:`deepdispatch.stochastic.tuned.tune_forecast` on
``--tune-days`` training days of run seed ``--seed``, 0 by default) and ``ma_dagger``
(:func:`deepdispatch.stochastic.imitation.train_imitation`, the same seed) once per expert of
``--experts``: ``ma_dagger`` imitates the hindsight optimum, ``ma_dagger_mpc`` and
``ma_dagger_mpc_saa`` the non-clairvoyant experts. ``--saa`` adds ``mpc_saa`` itself (seed
0, the stage's futures) as a second reference. Training never sees a possible test day.
``--jobs`` cases at a time, one thread each.

Writes ``OUT/days.csv`` (one row per case, method, day: profit, hindsight, decision seconds
per step) and ``OUT/cases.csv`` (per case and method: mean % of hindsight, the mean paired
difference to mpc in dollars with its 95% interval, and to mpc_saa where it ran, decision
milliseconds per step, training CPU seconds, the learned scale), and prints the summary table.

Usage::

    python benchmarks/bench_learn_from_optimiser.py results/instances/M3_N5_HDB.json ... \\
        --jobs 2 --out /tmp/lfo
    python benchmarks/bench_learn_from_optimiser.py ... --experts hindsight mpc mpc_saa --saa
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

if TYPE_CHECKING:
    from deepdispatch.instance import Instance
    from deepdispatch.stochastic.scenarios import DemandModel


def dagger_name(expert: str) -> str:
    """The bench's name of ``ma_dagger`` trained on ``expert``'s labels."""
    return "ma_dagger" if expert == "hindsight" else f"ma_dagger_{expert}"


@dataclass(frozen=True)
class Pilot:
    """A case's mean instance and the stage's pilot days on it, with their hindsight bound."""

    mean: Instance
    placement: np.ndarray  # the optimum's, every method's start
    model: DemandModel  # Poisson around the mean day
    exclude: np.ndarray  # every day that can be a test day (training never meets one)
    days: list[Instance]  # the first n_days of them
    bound: np.ndarray  # the hindsight optimum's profit of each day


def pilot(path: str, n_days: int) -> Pilot:
    """The case of instance file ``path`` and its first ``n_days`` possible test days
    (the stage's pilot at 100), with the optimum's placement and the hindsight bound.

    Parameters
    ----------
    path : str
        The case's mean instance (JSON).
    n_days : int
        The test days.

    Returns
    -------
    Pilot
        The case and its days.
    """
    from deepdispatch.instance import load_instance
    from deepdispatch.optimize import solve
    from deepdispatch.stochastic.methods import run_method
    from deepdispatch.stochastic.scenario_files import Scenarios, scenario_instance
    from deepdispatch.stochastic.scenarios import DemandModel, possible_test_days

    mean = load_instance(path)
    placement = solve(mean).trajectory.location[0].copy()
    model = DemandModel()
    exclude = possible_test_days(mean, model, 0, 1000)
    test = exclude[:n_days]
    days = [scenario_instance(mean, d, s) for s, d in enumerate(test)]
    bound = np.array([r.profit for r in run_method("hindsight", mean, Scenarios(test), placement)])
    return Pilot(mean, placement, model, exclude, days, bound)


def run_case(path: str, n_days: int, tune_days: int, settings: dict,
             experts: tuple[str, ...] = ("hindsight",), saa: bool = False,
             seed: int = 0) -> pd.DataFrame:
    from deepdispatch.policy import run_online
    from deepdispatch.stochastic.defaults import DEFAULTS
    from deepdispatch.stochastic.imitation import (
        ImitationSettings,
        imitation_policy,
        train_imitation,
    )
    from deepdispatch.stochastic.methods import saa_futures
    from deepdispatch.stochastic.mpc import MPCPolicy, SAAPolicy, TunedMPCPolicy
    from deepdispatch.stochastic.scenario_files import scenario_instance
    from deepdispatch.stochastic.trained import stochastic_days
    from deepdispatch.stochastic.tuned import tune_forecast

    case = pilot(path, n_days)
    mean, placement, model, exclude = case.mean, case.placement, case.model, case.exclude
    days, bound = case.days, case.bound

    tuning_days, _ = stochastic_days(mean, model, 0, seed, tune_days, exclude)
    tuning = tune_forecast(mean, placement,
                           [scenario_instance(mean, d, k) for k, d in enumerate(tuning_days)])
    policies = {
        "mpc": (MPCPolicy(mean), 0.0, None),
        "mpc_tuned": (TunedMPCPolicy(mean, tuning.scale), tuning.seconds, tuning.scale),
    }
    if saa:
        futures = saa_futures(mean, model, 0, DEFAULTS["mpc_saa"]["futures"], run_seed=0,
                              exclude=exclude)
        policies["mpc_saa"] = (SAAPolicy(mean, futures), 0.0, None)
    kept = []
    for expert in experts:
        t0 = time.process_time()
        dagger = train_imitation(mean, seed, placement,
                                 settings=ImitationSettings(**settings, expert=expert),
                                 exclude=exclude)
        cpu, name = time.process_time() - t0, dagger_name(expert)
        policies[name] = (imitation_policy(mean, dagger.q, placement), cpu, None)
        kept.append(f"{name} round {dagger.best_round} {cpu:.1f} s")
    rows = []
    for name, (policy, train_cpu, scale) in policies.items():
        for s, day in enumerate(days):
            r = run_online(day, policy, placement)
            rows.append({"case": mean.case, "N": mean.N, "method": name, "scenario": s,
                         "profit": r.profit, "hindsight": bound[s],
                         "step_ms": 1000 * r.online_seconds / mean.T, "train_cpu_s": train_cpu,
                         "scale": scale})
    print(f"{mean.case}: scale {tuning.scale} (profits {[round(p, 1) for p in tuning.profits]}), "
          f"{', '.join(kept)}", flush=True)
    return pd.DataFrame(rows)


def summarise(days: pd.DataFrame) -> pd.DataFrame:
    """Per case and method: mean % of hindsight, the paired difference to ``mpc`` (and to
    ``mpc_saa`` where it ran) with its 95% interval, decision ms per step, training CPU."""
    out = []
    refs = [r for r in ("mpc", "mpc_saa") if (days.method == r).any()]
    base = {r: days[days.method == r].set_index(["case", "scenario"])["profit"] for r in refs}
    for (case, method), g in days.groupby(["case", "method"], sort=False):
        row = {"case": case, "method": method, "days": len(g),
               "pct_hindsight": 100 * (g.profit / g.hindsight).mean()}
        idx = g.set_index(["case", "scenario"])
        for r in refs:
            d = idx["profit"] - base[r].loc[idx.index]
            half = 1.96 * d.std(ddof=1) / np.sqrt(len(d)) if len(d) > 1 else float("nan")
            row |= {f"vs_{r}": d.mean(), f"vs_{r}_ci95": half,
                    f"ahead_of_{r}": bool(d.mean() - half > 0),
                    f"behind_{r}": bool(d.mean() + half < 0)}
        row |= {"step_ms": g.step_ms.mean(), "train_cpu_s": g.train_cpu_s.iloc[0],
                "scale": g.scale.iloc[0]}
        out.append(row)
    return pd.DataFrame(out)


def main(argv=None) -> int:
    from deepdispatch.stochastic.imitation import EXPERTS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("instances", nargs="+")
    ap.add_argument("--days", type=int, default=100, help="test days per case (the stage's pilot)")
    ap.add_argument("--tune-days", type=int, default=30, help="mpc_tuned's training days")
    ap.add_argument("--dagger-days", type=int, default=30,
                    help="ma_dagger's training days per round")
    ap.add_argument("--dagger-futures", type=int, default=None,
                    help="the mpc_saa expert's lookahead days (default: mpc_saa's own)")
    ap.add_argument("--dagger-rounds", type=int, default=4,
                    help="ma_dagger's DAgger rounds after round 0")
    ap.add_argument("--experts", nargs="+", default=["hindsight"],
                    choices=EXPERTS,
                    help="ma_dagger's experts, one training each")
    ap.add_argument("--saa", action="store_true", help="also mpc_saa, a second reference")
    ap.add_argument("--seed", type=int, default=0,
                    help="run seed of the trained methods (their training days)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    settings = {"days": args.dagger_days, "rounds": args.dagger_rounds}
    if args.dagger_futures is not None:
        settings["futures"] = args.dagger_futures
    with ProcessPoolExecutor(args.jobs) as pool:
        n = len(args.instances)
        frames = list(pool.map(run_case, args.instances, [args.days] * n, [args.tune_days] * n,
                               [settings] * n, [tuple(args.experts)] * n, [args.saa] * n,
                               [args.seed] * n))
    days = pd.concat(frames, ignore_index=True)
    days.to_csv(out / "days.csv", index=False)
    cases = summarise(days)
    cases.to_csv(out / "cases.csv", index=False)
    overall = cases.groupby("method", sort=False).agg(
        cases=("case", "size"), pct_hindsight=("pct_hindsight", "mean"), vs_mpc=("vs_mpc", "mean"),
        ahead=("ahead_of_mpc", "sum"), behind=("behind_mpc", "sum"), step_ms=("step_ms", "mean"),
        train_cpu_s=("train_cpu_s", "mean"),
        **({"vs_mpc_saa": ("vs_mpc_saa", "mean"), "ahead_of_saa": ("ahead_of_mpc_saa", "sum"),
            "behind_saa": ("behind_mpc_saa", "sum")} if "vs_mpc_saa" in cases else {}))
    pd.set_option("display.width", 200)
    print(cases.round(3).to_string(index=False))
    print(overall.round(3).to_string())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
