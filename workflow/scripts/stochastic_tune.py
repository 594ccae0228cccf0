"""Learn mpc_tuned's forecast scale on one case and seed (deepdispatch.stochastic.tuned).

params: case (grid id), seed (int: which training days), days (training days each scale
is played on), scales (the grid), demand ({distribution, dispersion, sigma}: the training
days' model), scenario_seed (seed of the day streams), max_days (the test stream's first
max_days days, every day that can be a test day, are never training days), time_limit_s
(HiGHS limit per re-solve). input: instance (JSON: the mean), placement (the optimiser's
plan; its t=0 locations). output: hyper (the run's record: the kept scale, every scale's
mean profit on the training days).
"""

from pathlib import Path

from deepdispatch.logs import script_logging
from deepdispatch.stochastic.trained import training_case
from deepdispatch.stochastic.tuned import train_forecast

with script_logging(snakemake) as log:
    p = snakemake.params
    inst, placement, demand, test = training_case(snakemake.input.instance,
                                                  snakemake.input.placement, p.demand,
                                                  p.scenario_seed, p.max_days)
    run = train_forecast(inst, int(p.seed), placement, Path(snakemake.output.hyper).parent,
                         days=int(p.days), scales=list(p.scales), demand=demand,
                         scenario_seed=int(p.scenario_seed), exclude=test,
                         time_limit_s=float(p.time_limit_s))
    tuning = run.record["tuning"]
    log.info("mpc_tuned on %s (seed %s): scale %s kept; mean profit on %d training "
             "days by scale %s; %.1f s", p.case, p.seed, run.scale, tuning["days"],
             {s: round(v, 2) for s, v in zip(tuning["scales"], tuning["profits"], strict=True)},
             tuning["seconds"])
