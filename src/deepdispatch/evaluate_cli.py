"""``deepdispatch evaluate --policy MODULE:FACTORY``: score a user's dispatcher as the pipeline does.

On a case (``INSTANCE.json``): the policy runs from the optimiser's placement with the case's
own requests (the rule of config ``custom_methods``); printed are its profit, the optimum
and the gap ``(optimum - profit) / optimum``, the numbers of its ``profit.csv`` row and
``gaps.csv`` gap. With ``--days DAYS.csv`` (sampled days, ``deepdispatch scenarios``): the
policy and the hindsight bound on every day, printed as the mean % of hindsight with its 95%
interval, the numbers of the uncertain-demand stage's summary; ``--rows`` writes the
per-day rows, those of ``results/tables/stochastic.csv``. Each step imports what it needs
inside its function, as the commands of :mod:`deepdispatch.cli` do (a light ``--help``).
"""  # noqa: E501 (the first line is the command's --help description, kept whole)

from __future__ import annotations

import argparse

from deepdispatch.stochastic.defaults import DEFAULTS

__all__ = ["add_evaluate_parser", "evaluate_cli"]


def add_evaluate_parser(sub, func) -> None:
    """Add the ``evaluate`` subcommand and its options to the command line.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommands of the ``deepdispatch`` parser.
    func : callable
        What the subcommand runs (``func(args) -> exit code``, :func:`evaluate_cli`).
    """
    e = sub.add_parser("evaluate",
                       help="score a policy (MODULE:FACTORY) on a case or on sampled days",
                       description=__doc__.splitlines()[0])
    e.add_argument("instance", help="instance JSON (results/instances/CASE.json)")
    e.add_argument("--policy", required=True,
                   help="MODULE:FACTORY, FACTORY(instance, seed) -> policy (docs/extending.md); "
                   "MODULE importable from PYTHONPATH or the working directory")
    e.add_argument("--seed", type=int, default=None,
                   help="seed handed to the factory (default: none)")
    e.add_argument("--opt",
                   help="the optimiser's plan CSV (results/plans/opt/CASE.csv): the placement "
                   "every method starts from and the optimum (default: solve the instance exactly)")
    e.add_argument("--days",
                   help="sampled days CSV (deepdispatch scenarios): score on these days against "
                   "hindsight instead of on the case itself")
    e.add_argument("--name", default="policy", help="method name in the plan and rows written")
    e.add_argument("--out", required=True, help="plan CSV to write (with --days: every day's plan)")
    e.add_argument("--rows", help="with --days: per-day rows CSV to write (docs/spec.md section 9)")
    e.add_argument("--time-limit", type=float, default=DEFAULTS["time_limit_s"],
                   help="HiGHS seconds per solve (the optimum, each day's hindsight; default: the "
                   "uncertain-demand stage's)")
    e.set_defaults(func=func)


def _optimum(args: argparse.Namespace, inst):
    """(placement, optimum profit) from --opt, or from an exact solve."""
    from deepdispatch.plans import read_placement, read_plan, replay_plan

    if args.opt:
        report = replay_plan(inst, read_plan(args.opt, inst))
        if not report.ok:
            raise ValueError(f"{args.opt}: the plan does not replay:\n{report.summary()}")
        return read_placement(args.opt, inst), report.profit
    from deepdispatch.optimize import solve

    result = solve(inst, time_limit_s=args.time_limit)
    if result.trajectory is None or not result.optimal:
        raise ValueError(f"{args.instance}: no proven optimum within {args.time_limit} s "
                         f"({result.status})")
    return result.trajectory.location[0].copy(), result.trajectory.total_profit


def evaluate_cli(args: argparse.Namespace) -> int:
    """Run ``deepdispatch evaluate``: score the policy on the case, or with ``--days`` on
    the sampled days against hindsight, write its plan(s) and print the result.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of :func:`add_evaluate_parser`.

    Returns
    -------
    int
        The exit code, 0.

    Raises
    ------
    ValueError
        When the ``--opt`` plan does not replay, or the exact solve proves no optimum
        within the time limit.
    """
    from deepdispatch.instance import load_instance
    from deepdispatch.policy import play_case

    inst = load_instance(args.instance)
    placement, optimum = _optimum(args, inst)
    if args.days:
        return _on_days(args, inst, placement)
    run, profit = play_case(inst, args.policy, placement, args.out, seed=args.seed)
    gap = 100.0 * (optimum - profit) / optimum if optimum else float("nan")
    print(f"{args.name} on {inst.case}: profit ${profit:,.2f}; optimum ${optimum:,.2f}; gap "
          f"{gap:.4f}% ({run.online_seconds:.3f} s deciding, status {run.status}) -> {args.out}")
    return 0


def _on_days(args: argparse.Namespace, inst, placement) -> int:
    import pandas as pd

    from deepdispatch.stochastic.methods import hindsight_rows, score_method
    from deepdispatch.stochastic.scenario_files import read_scenarios
    from deepdispatch.stochastic.summary import summary_frame

    days = read_scenarios(args.days, inst)
    rows = score_method(args.name, inst, days, placement, args.out, seed=args.seed,
                        policy=args.policy)
    bound = hindsight_rows(inst, days, placement, time_limit_s=args.time_limit)
    both = pd.concat([bound, rows], ignore_index=True)
    if args.rows:
        rows.to_csv(args.rows, index=False)
    s = summary_frame(both).set_index(["case", "method"]).loc[(inst.case, args.name)]
    print(f"{args.name} on {inst.case}, {len(days)} days: {s['pct_hindsight_mean']:.2f}% of "
          f"hindsight (95% interval +-{s['pct_hindsight_ci95']:.2f}), mean profit "
          f"${s['profit_mean']:,.2f} -> {args.out}")
    return 0
