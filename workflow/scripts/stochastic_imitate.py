"""Train ma_dagger on one case and seed: imitation of hindsight with DAgger
(deepdispatch.stochastic.imitation).

params: case (grid id), seed (int), settings (stochastic.ma_dagger: days, rounds,
eval_days), demand ({distribution, dispersion, sigma}: the training days' model),
scenario_seed (seed of the day streams), max_days (the test stream's first max_days days,
every day that can be a test day, are never training days), time_limit_s (HiGHS limit of
each expert solve). threads: torch threads. input: instance (JSON: the mean), placement
(the optimiser's plan; its t=0 locations). output: qnet (the kept network), hyper (the
run's record, per round: states labelled, held-out profit, seconds).
"""

from pathlib import Path

from deepdispatch.logs import script_logging
from deepdispatch.stochastic.imitation import ImitationSettings, train_imitation
from deepdispatch.stochastic.trained import training_case

with script_logging(snakemake) as log:
    p = snakemake.params
    inst, placement, demand, test = training_case(snakemake.input.instance,
                                                  snakemake.input.placement, p.demand,
                                                  p.scenario_seed, p.max_days)
    settings = ImitationSettings.from_dict({**dict(p.settings),
                                            "time_limit_s": float(p.time_limit_s)})
    run = train_imitation(inst, int(p.seed), placement, Path(snakemake.output.qnet).parent,
                          settings=settings, demand=demand, scenario_seed=int(p.scenario_seed),
                          exclude=test, threads=int(snakemake.threads))
    log.info("ma_dagger on %s (seed %s): round %d kept, mean online profit $%.2f on %d held-out "
             "training days; %.1f s", p.case, p.seed, run.best_round,
             run.rounds[run.best_round]["eval_profit"], settings.eval_days, run.train_seconds)
