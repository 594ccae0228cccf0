"""Train ma_dqn_stoch on one case and seed: MA-DQN on sampled training days.

params: case (grid id), seed (int), profile (train.profile), hyper (ma_dqn's resolved
hyperparameters with the stage's eval_every_episodes, as a dict), demand ({distribution,
dispersion, sigma}: the training days' model), scenario_seed (seed of the day streams),
eval_days (training days held out for keep-best), max_days (the test stream's first
max_days days, every day that can be a test day, are never training days). threads: torch
threads. input: instance (JSON: the mean), placement (the optimiser's plan; its t=0
locations). output: model, curve, hyper, plan (the
run directory; plan.csv: the greedy plan on the mean day, replay-checked).
"""

from pathlib import Path

from deepdispatch.agents.profiles import hyper_from_dict
from deepdispatch.logs import script_logging
from deepdispatch.plans import read_plan, replay_plan
from deepdispatch.stochastic.trained import train_stochastic, training_case

with script_logging(snakemake) as log:
    p = snakemake.params
    inst, placement, demand, test = training_case(snakemake.input.instance,
                                                  snakemake.input.placement, p.demand,
                                                  p.scenario_seed, p.max_days)
    hyper = hyper_from_dict("ma_dqn", dict(p.hyper), source="params of rule stochastic_train")
    out_dir = Path(snakemake.output.model).parent
    res = train_stochastic(inst, int(p.seed), out_dir, hyper, placement, profile=p.profile,
                           demand=demand, scenario_seed=int(p.scenario_seed),
                           eval_days=int(p.eval_days), exclude=test, threads=int(snakemake.threads))
    report = replay_plan(inst, read_plan(snakemake.output.plan, inst))
    if not report.ok:
        raise RuntimeError("ma_dqn_stoch plan on the mean day does not replay:\n"
                           f"{report.summary()}")
    log.info("ma_dqn_stoch on %s (seed %s): mean online profit $%.2f on %d held-out training days, "
             "$%.2f on the mean day, trained %.1f s", p.case, p.seed,
             res.hyper["training_demand"]["best_eval_profit"], int(p.eval_days), report.profit,
             res.train_seconds)
