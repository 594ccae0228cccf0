"""Plans scored per second by the plan-space local search (``deepdispatch.localsearch``).

For each instance: the greedy baseline's plan from the default placement, then
:func:`~deepdispatch.localsearch.improve_plan` with ``--evals`` plans at most, once as a
plain descent and once with kicks of ``--kick`` cells. Printed per run: profit before and
after, plans scored, moves, kicks, seconds, microseconds per plan and a hash of the
result plan (the same hash at two revisions = the same search). Run it at two revisions
to compare them (``git stash`` / a worktree with its own ``PYTHONPATH=src``).

Usage::

    python benchmarks/bench_localsearch.py results/instances/{M3_N5_MDB,M4_N10_LDB,M5_N20_MDB}.json \\
        --evals 20000 --kick 2
"""  # noqa: E501

from __future__ import annotations

import argparse
import hashlib
import time

from deepdispatch.baselines import run_baseline
from deepdispatch.instance import load_instance
from deepdispatch.localsearch import improve_plan
from deepdispatch.plans import default_placement


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("instances", nargs="+", help="instance JSON files")
    ap.add_argument("--evals", type=int, default=20000, help="most plans scored per search")
    ap.add_argument("--kick", type=int, default=2, help="cells per kick of the iterated search")
    args = ap.parse_args(argv)
    for path in args.instances:
        inst = load_instance(path)
        place = default_placement(inst)
        start = run_baseline(inst, "greedy", place).actions
        for kick in (0, args.kick):
            t0 = time.perf_counter()
            r = improve_plan(inst, place, start, max_evals=args.evals, kick=kick, seed=0)
            sec = time.perf_counter() - t0
            digest = hashlib.md5(r.actions.tobytes()).hexdigest()[:10]
            print(f"{inst.case} kick={kick} profit {r.start_profit:.2f} -> {r.profit:.2f} "
                  f"evals={r.evals} moves={r.moves} kicks={r.kicks} seconds={sec:.2f} "
                  f"us_per_plan={1e6 * sec / max(r.evals, 1):.0f} plan={digest}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
