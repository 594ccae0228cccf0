"""Run one baseline (greedy or random) on one case: plan CSV + profit row.

params: method ("greedy" | "random"), case (grid id), seed (int, or None for greedy).
input: instance (JSON), placement (the optimiser's plan; its t=0 locations).
output: plan (CSV, SPEC section 8), row (one-row profit CSV).
"""

import time

from deepdispatch.baselines import run_baseline
from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.plans import read_placement, read_plan, replay_plan, write_plan
from deepdispatch.results import profit_row, write_row

with script_logging(snakemake) as log:
    method, case, seed = snakemake.params.method, snakemake.params.case, snakemake.params.seed
    inst = load_instance(snakemake.input.instance)
    placement = read_placement(snakemake.input.placement, inst)
    start = time.perf_counter()
    traj = run_baseline(inst, method, placement, seed=0 if seed is None else int(seed))
    seconds = time.perf_counter() - start
    write_plan(snakemake.output.plan, inst, traj)
    report = replay_plan(inst, read_plan(snakemake.output.plan, inst))
    if not report.ok:
        raise RuntimeError(f"{method} plan does not replay:\n{report.summary()}")
    log.info("%s on %s (seed %s): profit $%.2f in %.3f s", method, case, seed, report.profit,
             seconds)
    write_row(
        snakemake.output.row,
        profit_row(case, method, report.profit, seed=seed, solve_seconds=round(seconds, 6),
                   status="ok"),
    )
