"""Run one user's method (config custom_methods) on one case: plan CSV + profit row.

params: method (its name), policy (MODULE:FACTORY), case (grid id), seed (int, or None for
an unseeded method). input: instance (JSON), placement (the optimiser's plan; its t=0
locations), source (the policy's module file). output: plan (CSV, docs/spec.md section 8),
row (one-row profit CSV; solve_seconds: the policy's decision time over the day).
"""

from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.plans import read_placement, read_plan, replay_plan, write_plan
from deepdispatch.policy import make_policy, run_online
from deepdispatch.results import profit_row, write_row

with script_logging(snakemake) as log:
    p = snakemake.params
    inst = load_instance(snakemake.input.instance)
    placement = read_placement(snakemake.input.placement, inst)
    run = run_online(inst, make_policy(p.policy, inst, p.seed), placement)
    write_plan(snakemake.output.plan, inst, run.trajectory)
    report = replay_plan(inst, read_plan(snakemake.output.plan, inst))
    if not report.ok or abs(report.profit - run.profit) >= 0.005:
        raise RuntimeError(f"{p.method} plan does not replay to its profit ${run.profit:.2f}:\n{report.summary()}")
    log.info("%s (%s) on %s (seed %s): profit $%.2f, %.3f s deciding, status %s", p.method, p.policy, p.case,
             p.seed, report.profit, run.online_seconds, run.status)
    write_row(snakemake.output.row, profit_row(p.case, p.method, report.profit, seed=p.seed,
                                               solve_seconds=round(run.online_seconds, 6), status=run.status))
