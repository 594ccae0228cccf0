"""ma_dqn_stoch variants on one case's test days: % of hindsight and the paired
difference to mpc, against the mean-day network (``ma_dqn``) and opt_plan.

The case's test days are drawn as the stage draws them (``stochastic.seed`` 0, Poisson);
hindsight, mpc and opt_plan run once on them (cached under ``--work``). For each seed:
the pipeline's ``ma_dqn`` network (trained here under ``--work`` when missing), then each
variant: ``train.profile``'s MA-DQN with the stage's ``stochastic.ma_dqn_stoch.overrides``
and the variant's own (``--variant NAME key=value ...``, repeatable; ``default``: none),
trained on sampled training days (:func:`deepdispatch.stochastic.trained.train_stochastic`)
and run online on the test days. One core.

Usage::

    python benchmarks/bench_stochastic_train.py M4_N10_LDB --results results --days 100 --seeds 0 1 \\
        --variant default --variant half episodes=1000 max_timesteps=75000
"""  # noqa: E501

from __future__ import annotations

import argparse
import json
import logging
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from deepdispatch.agents.profiles import DEFAULT_TRAIN, resolve_hyper, with_overrides  # noqa: E402
from deepdispatch.agents.train import train  # noqa: E402
from deepdispatch.instance import load_instance  # noqa: E402
from deepdispatch.plans import plan_actions, read_placement, read_plan  # noqa: E402
from deepdispatch.stochastic.defaults import DEFAULTS  # noqa: E402
from deepdispatch.stochastic.methods import run_method  # noqa: E402
from deepdispatch.stochastic.scenario_files import Scenarios, scenario_instance  # noqa: E402
from deepdispatch.stochastic.scenarios import DemandModel, sample_days  # noqa: E402
from deepdispatch.stochastic.trained import load_run, train_stochastic  # noqa: E402


def _variant(spec: list[str]) -> tuple[str, dict]:
    name, *pairs = spec
    return name, {k: yaml.safe_load(v) for k, v in (p.split("=", 1) for p in pairs)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case")
    ap.add_argument("--results", default="results",
                    help="the pipeline's results (instances, opt plans)")
    ap.add_argument("--work", default="bench_stochastic_train",
                    help="folder for the runs and the cache")
    ap.add_argument("--days", type=int, default=DEFAULTS["test_days"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--variant", nargs="+", action="append", metavar="NAME [KEY=VALUE ...]",
                    help="a variant of ma_dqn_stoch's hyperparameters (repeatable)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    res, work = Path(args.results), Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    mean = load_instance(res / f"instances/{args.case}.json")
    opt_file = res / f"plans/opt/{args.case}.csv"
    placement = read_placement(opt_file, mean)
    _, opt_actions = plan_actions(read_plan(opt_file, mean), mean)
    test = sample_days(mean, DemandModel(), DEFAULTS["seed"], args.days, "test")
    scenarios = Scenarios(demand=test)
    days = [scenario_instance(mean, test[s], s) for s in range(args.days)]
    cache = work / f"{args.case}_{args.days}_days.json"
    if cache.exists():
        base = json.loads(cache.read_text())
    else:
        base = {m: [r.profit for r in run_method(m, mean, scenarios, placement,
                                                 opt_actions=opt_actions, days=days)]
                for m in ("hindsight", "mpc", "opt_plan")}
        cache.write_text(json.dumps(base))
    hindsight, mpc = np.array(base["hindsight"]), np.array(base["mpc"])

    def line(label: str, profits: list[float], extra: str = "") -> None:
        p = np.array(profits)
        d = p - mpc
        half = 1.96 * d.std(ddof=1) / np.sqrt(d.size)
        print(f"{args.case} {label}: {100 * np.mean(p / hindsight):.2f}% of hindsight, "
              f"{d.mean():+.1f} +- {half:.1f} $/day vs mpc{extra}", flush=True)

    line("mpc", base["mpc"])
    line("opt_plan", base["opt_plan"])
    stage = dict(DEFAULTS["ma_dqn_stoch"]["overrides"])
    for seed in args.seeds:
        mean_day = work / f"ma_dqn/seed{seed}/{args.case}"
        if not (mean_day / "model.zip").exists():
            train(mean, "ma_dqn", seed, mean_day, None, placement)
        run = load_run(mean_day, mean)
        line(f"seed {seed} ma_dqn",
             [r.profit for r in run_method("ma_dqn", mean, scenarios, placement, days=days,
                                            run=run)])
        for spec in args.variant or [["default"]]:
            name, over = _variant(spec)
            hyper = with_overrides(resolve_hyper(DEFAULT_TRAIN, "ma_dqn"), {**stage, **over},
                                   where=name)
            out = work / f"{name}/seed{seed}/{args.case}"
            t0 = time.perf_counter()
            trained = train_stochastic(mean, seed, out, hyper, placement,
                                       profile=DEFAULT_TRAIN["profile"],
                                       eval_days=DEFAULTS["ma_dqn_stoch"]["eval_days"],
                                       exclude=test)
            sec = time.perf_counter() - t0
            stoch = load_run(out, mean)
            line(f"seed {seed} ma_dqn_stoch {name}",
                 [r.profit for r in run_method("ma_dqn_stoch", mean, scenarios, placement,
                                               days=days, run=stoch)],
                 f", trained {sec:.1f} s, kept episode {trained.best_episode}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
