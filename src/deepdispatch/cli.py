"""Command line: ``deepdispatch <command> ...`` on any instance file (docs/spec.md, section 8).

The pipeline's workflow scripts call the same library functions as these commands.
Each command's body lives in one small function here; the work is in the library.
Each command imports what it needs inside its function, so that ``deepdispatch --help``
and the light commands do not load torch, linopy or stable-baselines3.
"""

from __future__ import annotations

import argparse
import logging
import sys

from deepdispatch import __version__, registry
from deepdispatch.agents.profiles import DEFAULT_TRAIN, HYPER_CLASSES
from deepdispatch.evaluate_cli import add_evaluate_parser, evaluate_cli
from deepdispatch.stochastic.cli import (
    add_online_parser,
    add_scenarios_parser,
    online_cli,
    scenarios_cli,
)

__all__ = ["main", "build_parser"]


def _cmd_replay(args: argparse.Namespace) -> int:
    """Replay a plan through the dynamics and report its profit and any disagreement."""
    # local, see the module docstring: plans imports pandas (about 0.7 s)
    from deepdispatch.instance import load_instance
    from deepdispatch.plans import read_plan, replay_plan

    inst = load_instance(args.instance)
    report = replay_plan(inst, read_plan(args.plan, inst))
    print(report.summary())
    return 0 if report.ok else 1


def _cmd_baseline(args: argparse.Namespace) -> int:
    """Run a baseline policy and write its plan."""
    # local, see the module docstring: plans imports pandas (about 0.7 s)
    from deepdispatch.baselines import run_baseline
    from deepdispatch.instance import load_instance
    from deepdispatch.plans import default_placement, read_placement, write_plan

    inst = load_instance(args.instance)
    placement = read_placement(args.placement, inst) if args.placement else default_placement(inst)
    traj = run_baseline(inst, args.policy, placement, seed=args.seed)
    write_plan(args.out, inst, traj)
    print(f"{args.policy}: profit ${traj.total_profit:,.2f} -> {args.out}")
    return 0


def _cmd_solve(args: argparse.Namespace) -> int:
    """Solve an instance to proven optimality and write the optimal plan."""
    # local, see the module docstring: plans imports pandas (about 0.7 s)
    from deepdispatch.instance import load_instance
    from deepdispatch.optimize import solve
    from deepdispatch.plans import write_plan

    inst = load_instance(args.instance)
    result = solve(inst, time_limit_s=args.time_limit, mip_rel_gap=args.gap, threads=args.threads,
                   seed=args.seed)
    print(result.summary())
    if result.trajectory is not None and args.out:
        write_plan(args.out, inst, result.trajectory)
    return 0 if result.optimal else 2


def _cmd_train(args: argparse.Namespace) -> int:
    """Train a DQN dispatcher on an instance; write model, training curve and plan."""
    # local, see the module docstring: torch and stable-baselines3, about 4 s
    from deepdispatch.agents.train import train_cli

    return train_cli(args)


def _cmd_rollout(args: argparse.Namespace) -> int:
    """Improve a trained run's greedy plan by rollout; write the plan."""
    # local, see the module docstring: rollout and plans import pandas (about 0.7 s)
    from deepdispatch.agents.rollout import rollout_run
    from deepdispatch.instance import load_instance
    from deepdispatch.plans import read_placement, write_plan

    inst = load_instance(args.instance)
    placement = read_placement(args.placement, inst) if args.placement else None
    res = rollout_run(args.run, inst, placement, passes=args.passes, beam=args.beam,
                      local_search_evals=args.local_search_evals,
                      local_search_kick=args.local_search_kick)
    traj = res.trajectory
    write_plan(args.out, inst, traj)
    searched = (f", local search from ${res.rollout_profit:,.2f} ({res.search_evals} plans scored)"
                if res.rollout_profit is not None else "")
    print(f"rollout: profit ${traj.total_profit:,.2f} (greedy ${res.base_profit:,.2f}{searched}), "
          f"{res.passes} pass(es), {res.completions} completions, {res.seconds:.1f} s "
          f"-> {args.out}")
    return 0


def _cmd_online(args: argparse.Namespace) -> int:
    """Run one method of the stochastic stage on every day of a scenario file."""
    return online_cli(args)


def _cmd_scenarios(args: argparse.Namespace) -> int:
    """Draw sampled days around an instance's demand and write a scenario file."""
    return scenarios_cli(args)


def build_parser() -> argparse.ArgumentParser:
    """The ``deepdispatch`` argument parser, one subcommand per command.

    The commands: replay, baseline, solve, train, rollout, and the scenarios, online and
    evaluate commands of :mod:`deepdispatch.stochastic.cli` and
    :mod:`deepdispatch.evaluate_cli`.

    Returns
    -------
    argparse.ArgumentParser
        The parser; each subcommand sets ``func``, the function that runs it.
    """
    p = argparse.ArgumentParser(prog="deepdispatch", description=__doc__.splitlines()[0])
    p.add_argument("-v", "--verbose", action="store_true", help="log at DEBUG level")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("replay", help="replay PLAN.csv on INSTANCE.json and print its profit")
    r.add_argument("instance", help="instance JSON (results/instances/CASE.json)")
    r.add_argument("plan", help="plan CSV (results/plans/METHOD/.../CASE.csv)")
    r.set_defaults(func=_cmd_replay)

    b = sub.add_parser("baseline", help="run a baseline policy (greedy or random)")
    b.add_argument("policy", choices=registry.names(family="baseline"), help="the baseline")
    b.add_argument("instance", help="instance JSON")
    b.add_argument("--out", required=True, help="plan CSV to write")
    b.add_argument("--placement",
                   help="plan CSV whose t=0 locations give the initial placement, e.g. "
                   "the optimiser's plan, from which the pipeline starts every method (default: a "
                   "deterministic fill of the pads, deepdispatch.plans.default_placement)")
    b.add_argument("--seed", type=int, default=0, help="random: the draws' seed")
    b.set_defaults(func=_cmd_baseline)

    s = sub.add_parser("solve", help="solve INSTANCE.json exactly (linopy + HiGHS)")
    s.add_argument("instance", help="instance JSON")
    s.add_argument("--out", help="plan CSV to write")
    s.add_argument("--time-limit", type=float, default=600.0, help="HiGHS time limit, seconds")
    s.add_argument("--gap", type=float, default=0.0, help="relative MIP gap at which HiGHS stops")
    s.add_argument("--threads", type=int, default=1, help="HiGHS threads")
    s.add_argument("--seed", type=int, default=0, help="HiGHS random seed")
    s.set_defaults(func=_cmd_solve)

    t = sub.add_parser("train", help="train ma_dqn or sa_dqn on INSTANCE.json")
    t.add_argument("instance", help="instance JSON")
    t.add_argument("--method", choices=list(HYPER_CLASSES), default="ma_dqn",
                   help="multi-agent (one shared network, aircraft in turn) or joint-action DQN")
    t.add_argument("--seed", type=int, default=0, help="training seed")
    t.add_argument("--out", required=True, help="output directory")
    t.add_argument("--placement", help="plan CSV whose t=0 locations give the initial placement")
    t.add_argument("--timesteps", type=int, help="override the configured training steps")
    t.add_argument("--config", help="YAML file with the train section (default: package defaults)")
    t.add_argument("--profile", help="hyperparameter profile (default: the config's train.profile)")
    t.set_defaults(func=_cmd_train)

    o = sub.add_parser("rollout", help="improve a trained run's greedy plan by rollout")
    o.add_argument("run", help="training output directory (q_network.npz, hyperparameters.json)")
    o.add_argument("instance", help="instance JSON")
    o.add_argument("--out", required=True, help="plan CSV to write")
    o.add_argument("--placement", help="plan CSV whose t=0 locations give the initial placement "
                   "(default: the run's own)")
    o.add_argument("--passes", type=int, default=3, help="searches along the incumbent plan")
    o.add_argument("--beam", type=int, default=1, help="plans kept per decision")
    o.add_argument("--local-search-evals", type=int,
                   default=DEFAULT_TRAIN["rollout"]["local_search_evals"],
                   help="then a local search of the plan scoring at most this many plans (0: none)")
    o.add_argument("--local-search-kick", type=int,
                   default=DEFAULT_TRAIN["rollout"]["local_search_kick"],
                   help="> 0: iterated local search, kicks of this many random cells until the "
                   "budget is spent (0: stop at the first local optimum)")
    o.set_defaults(func=_cmd_rollout)
    add_scenarios_parser(sub, _cmd_scenarios)
    add_online_parser(sub, _cmd_online)
    add_evaluate_parser(sub, evaluate_cli)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the command of ``argv``.

    Bad input (a ValueError or FileNotFoundError) is one clear line on stderr, no traceback.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``deepdispatch``; None reads ``sys.argv``.

    Returns
    -------
    int
        The exit status: the command's own (0 on success), 2 on bad input.
    """
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError) as exc:  # bad input: one clear line, no traceback
        print(f"deepdispatch {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
