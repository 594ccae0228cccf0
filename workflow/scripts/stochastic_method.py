"""One method of the stochastic stage on every day of one case's scenario file: plans + rows.

params: run = {method, case, seed (None unless seeded), demand (the days' model), and
where the method uses them time_limit_s (solvers) and scenario_seed, futures,
exclude_test_days (mpc_saa: its futures avoid the test stream's first days, all that can
be test days; absent: the days of scenarios)} (deepdispatch.stochastic.methods.score_settings).
input: instance (the mean), scenarios (the days: the pilot's, or a sweep's), opt_plan (its
t=0 locations are the placement; opt_plan executes its actions), run (the trained methods:
q_network.npz and hyperparameters.json of their training run; empty for the others).
output: plan (plan columns plus scenario), rows (one row per day). Every day's plan is
replayed on that day; the script fails if one does not reproduce its profit.
"""

from pathlib import Path

from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.plans import plan_actions, read_placement, read_plan
from deepdispatch.stochastic.methods import score_method, score_settings
from deepdispatch.stochastic.scenario_files import read_scenarios

with script_logging(snakemake) as log:
    r = dict(snakemake.params.run)
    inst = load_instance(snakemake.input.instance)
    scenarios = read_scenarios(snakemake.input.scenarios, inst)
    placement = read_placement(snakemake.input.opt_plan, inst)
    _, actions = plan_actions(read_plan(snakemake.input.opt_plan, inst), inst)
    run_dir = Path(snakemake.input.run[0]).parent if len(snakemake.input.run) else None
    rows = score_method(
        r["method"], inst, scenarios, placement, snakemake.output.plan, opt_actions=actions,
        threads=int(snakemake.threads), run_dir=run_dir, log=log, **score_settings(r, inst),
    )
    rows.to_csv(snakemake.output.rows, index=False)
