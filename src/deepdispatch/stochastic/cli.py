"""``deepdispatch online METHOD INSTANCE.json SCENARIOS.csv --out PLANS.csv`` and
``deepdispatch scenarios INSTANCE.json --days K --out SCENARIOS.csv``.

``scenarios`` draws days with the stage's own sampler (:mod:`deepdispatch.stochastic.scenarios`):
with the pipeline's seed and demand model, day s is the pipeline's day s of the same stream.

Runs one method of the stochastic stage (:mod:`deepdispatch.stochastic.methods`) on every
day of a scenario file (SPEC section 9 format), writes the days' plans (plan columns plus
``scenario``), replays each day's plan on that day, and prints the mean profit; the
per-day rows (``results/tables/stochastic.csv`` columns) go to ``--rows`` if given.
The initial placement (and opt_plan's plan) is the t = 0 ``location`` (and the actions)
of ``--placement``, by default the deterministic optimum of the instance, solved here;
the trained methods act with their training run, ``--run DIR`` (``hyperparameters.json``
and, for a network, ``q_network.npz``), and start by default from the placement it was
trained from. Only the standard library, :mod:`deepdispatch.stochastic.defaults` and the
demand model's names of :mod:`deepdispatch.stochastic.scenarios` (numpy, no pandas) are
imported at module level: ``deepdispatch --help`` stays fast.
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

from deepdispatch.stochastic.defaults import DEFAULTS, METHODS, TRAINED_METHODS
from deepdispatch.stochastic.scenarios import DISTRIBUTIONS, STREAMS

__all__ = ["add_online_parser", "online_cli", "add_scenarios_parser", "scenarios_cli"]


def add_online_parser(sub, func) -> None:
    """Add the ``online`` subcommand to the subparsers ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The main parser's subparsers.
    func : Callable
        The subcommand's handler (:func:`online_cli`).
    """
    o = sub.add_parser("online", help="run one online method (or hindsight) on sampled days")
    o.add_argument("method", choices=list(dict.fromkeys([*METHODS, *TRAINED_METHODS])),
                   help="the online method, or hindsight (each day solved knowing it)")
    o.add_argument("instance", help="instance JSON: its demand is the mean day")
    o.add_argument("scenarios", help="scenario CSV of the days (the stage's: "
                   "results/scenarios/pilot/CASE.csv, then results/scenarios/test/CASE.csv)")
    o.add_argument("--out", required=True, help="plans CSV to write (plan columns plus scenario)")
    o.add_argument("--placement",
                   help="plan CSV whose t=0 locations give the initial placement and whose "
                   "actions opt_plan executes (default: the instance's optimum, solved here; for a "
                   "trained method, its run's placement)")
    o.add_argument("--rows", help="CSV of one row per day (results/tables/stochastic.csv columns)")
    o.add_argument("--time-limit", type=float, default=DEFAULTS["time_limit_s"],
                   help="HiGHS limit per (re-)solve, seconds")
    o.add_argument("--seed", type=int, default=0, help="mpc_saa: run seed (which training days)")
    o.add_argument("--futures", type=int, default=DEFAULTS["mpc_saa"]["futures"],
                   help="mpc_saa: sampled futures K")
    o.add_argument("--scenario-seed", type=int, default=DEFAULTS["seed"],
                   help="mpc_saa: seed of the training stream its futures come from")
    _add_demand_arguments(o, "demand model of the days (labels the rows; mpc_saa draws its "
                             "futures from it)")
    o.add_argument("--run",
                   help="training run directory of a trained method (ma_dqn: trained on the mean "
                   "day, e.g. results/train/ma_dqn/seed0/CASE; the stage's own, trained on sampled "
                   "days: results/stochastic/train/METHOD/seed0/CASE)")
    o.set_defaults(func=func)


def _add_demand_arguments(parser, what: str) -> None:
    parser.add_argument("--distribution", choices=list(DISTRIBUTIONS),
                        default=DEFAULTS["demand"]["distribution"], help=what)
    parser.add_argument("--dispersion", type=float, default=DEFAULTS["demand"]["dispersion"],
                        help="negative binomial k of that model")
    parser.add_argument("--sigma", type=float, default=DEFAULTS["demand"]["sigma"],
                        help="sd of the log of that model's day-level shock (0: none)")


def add_scenarios_parser(sub, func) -> None:
    """Add the ``scenarios`` subcommand to the subparsers ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The main parser's subparsers.
    func : Callable
        The subcommand's handler (:func:`scenarios_cli`).
    """
    s = sub.add_parser("scenarios",
                       help="draw sampled days of uncertain demand around INSTANCE.json")
    s.add_argument("instance", help="instance JSON: its demand is the mean day")
    s.add_argument("--days", type=int, required=True, help="how many days (scenarios 0..K-1)")
    s.add_argument("--out", required=True, help="scenario CSV to write (docs/spec.md section 9)")
    s.add_argument("--seed", type=int, default=DEFAULTS["seed"],
                   help="seed of the streams (the pipeline's: stochastic.seed)")
    s.add_argument("--stream", choices=list(STREAMS), default="test",
                   help="test days, or the separate stream training days come from")
    s.add_argument("--first", type=int, default=0, help="number of the first day of the stream")
    _add_demand_arguments(s, "demand model of the days")
    s.set_defaults(func=func)


def scenarios_cli(args: argparse.Namespace) -> int:
    """``deepdispatch scenarios``: draw days with the stage's sampler and write their file.

    Prints the days' passengers per day against the mean day's.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``scenarios`` arguments (:func:`add_scenarios_parser`).

    Returns
    -------
    int
        0, the exit status.

    Raises
    ------
    ValueError
        When ``--days`` < 1 or ``--first`` < 0.
    """
    # local, see the module docstring: scenario_files imports pandas (about 0.6 s)
    from deepdispatch.instance import load_instance
    from deepdispatch.stochastic.scenario_files import write_scenarios
    from deepdispatch.stochastic.scenarios import DemandModel, sample_days

    if args.days < 1 or args.first < 0:
        raise ValueError(f"--days must be >= 1 and --first >= 0, got {args.days} and {args.first}")
    inst = load_instance(args.instance)
    model = DemandModel(args.distribution, args.dispersion, args.sigma)
    days = sample_days(inst, model, args.seed, args.days, stream=args.stream, first=args.first)
    write_scenarios(args.out, inst, days)
    totals = days.sum(axis=(1, 2, 3))
    print(f"{args.days} {args.stream} day(s) of {inst.case} ({args.distribution}), passengers per "
          f"day {totals.min()}..{totals.max()} (mean day {int(inst.demand.sum())}) -> {args.out}")
    return 0


def online_cli(args: argparse.Namespace) -> int:
    """``deepdispatch online``: score one method on the days of a scenario file (module
    docstring).

    The scenario file is read and checked before any work. Prints the mean profit and the
    decision seconds per step, and a warning naming the statuses of days that did not end
    ``ok`` or ``optimal``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``online`` arguments (:func:`add_online_parser`).

    Returns
    -------
    int
        0, the exit status.

    Raises
    ------
    ValueError
        When ``--run`` is given to a method that is not trained or missing for one that is,
        when the run's record has no placement, or when the instance's optimum has no plan.
    FileNotFoundError
        When a trained method's run has no ``hyperparameters.json``.
    """
    # local, see the module docstring: these load pandas, about 1.2 s
    from deepdispatch.instance import load_instance
    from deepdispatch.optimize import solve
    from deepdispatch.plans import plan_actions, read_placement, read_plan
    from deepdispatch.stochastic.methods import score_method
    from deepdispatch.stochastic.scenario_files import read_scenarios
    from deepdispatch.stochastic.scenarios import DemandModel

    trained = args.method in TRAINED_METHODS
    if trained != bool(args.run):
        raise ValueError(f"{args.method}: --run DIR is for the trained methods "
                         f"({', '.join(TRAINED_METHODS)}), and they need it")
    inst = load_instance(args.instance)
    scenarios = read_scenarios(args.scenarios, inst)  # checked before any work
    actions = None
    if args.placement:
        placement = read_placement(args.placement, inst)
        _, actions = plan_actions(read_plan(args.placement, inst), inst)
    elif trained:
        hyper = Path(args.run) / "hyperparameters.json"
        if not hyper.exists():
            raise FileNotFoundError(f"{args.method} needs a training run; missing {hyper}")
        placement = json.loads(hyper.read_text()).get("placement")
        if placement is None:
            raise ValueError(f"{hyper}: key 'placement' missing (expected the file "
                             "written by train)")
    else:
        res = solve(inst)
        if res.actions is None:
            raise ValueError(f"{args.instance}: no plan for the initial placement ({res.status})")
        placement, actions = res.placement, res.actions
    rows = score_method(
        args.method, inst, scenarios, placement, args.out, opt_actions=actions,
        seed=args.seed if args.method == "mpc_saa" else None, run_dir=args.run,
        demand=DemandModel(args.distribution, args.dispersion, args.sigma),
        scenario_seed=args.scenario_seed, futures=args.futures, time_limit_s=args.time_limit,
        log=logging.getLogger("deepdispatch.online"),
    )
    if args.rows:
        rows.to_csv(args.rows, index=False)
    steps = rows["online_seconds"] / rows["steps"]
    print(f"{args.method}: {len(rows)} days, mean profit ${rows['profit'].mean():,.2f} "
          f"(min ${rows['profit'].min():,.2f}, max ${rows['profit'].max():,.2f}), decision "
          f"{steps.mean():.4f} s per step (max {rows['max_step_seconds'].max():.4f}) -> {args.out}")
    bad = rows[~rows["status"].isin(["ok", "optimal"])]
    if not bad.empty:
        print(f"warning: {len(bad)} day(s) with status {sorted(set(bad['status']))}")
    return 0
