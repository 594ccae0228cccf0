"""Run one user's method (config custom_methods) on one case: plan CSV + profit row.

params: method (its name), policy (MODULE:FACTORY), case (grid id), seed (int, or None for
an unseeded method). input: instance (JSON), placement (the optimiser's plan; its t=0
locations), source (the policy's module file). output: plan (CSV, docs/spec.md section 8),
row (one-row profit CSV; solve_seconds: the policy's decision time over the day).
"""

from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.plans import read_placement
from deepdispatch.policy import play_case
from deepdispatch.results import profit_row, write_row

with script_logging(snakemake) as log:
    p = snakemake.params
    inst = load_instance(snakemake.input.instance)
    placement = read_placement(snakemake.input.placement, inst)
    run, profit = play_case(inst, p.policy, placement, snakemake.output.plan, seed=p.seed)
    log.info("%s (%s) on %s (seed %s): profit $%.2f, %.3f s deciding, status %s", p.method,
             p.policy, p.case, p.seed, profit, run.online_seconds, run.status)
    write_row(snakemake.output.row, profit_row(p.case, p.method, profit, seed=p.seed,
                                               solve_seconds=round(run.online_seconds, 6),
                                               status=run.status))
