"""Train one run of the recipe ablation: MA-DQN with a variant's hyperparameters.

params: variant (its name), seed (int), hyper (the run's hyperparameters as a dict:
deepdispatch.agents.ablation.variant_hyper).
input: instance (JSON), placement (the optimiser's plan; its t=0 locations).
output: the run's files (deepdispatch.agents.train): qnet, curve, evals, hyper, plan (the
best evaluated network's plan), final_plan (the final network's).
"""

from pathlib import Path

from deepdispatch.agents.profiles import hyper_from_dict
from deepdispatch.agents.train import train
from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.plans import read_placement

with script_logging(snakemake) as log:
    p = snakemake.params
    inst = load_instance(snakemake.input.instance)
    placement = read_placement(snakemake.input.placement, inst)
    hyper = hyper_from_dict("ma_dqn", dict(p.hyper), source=f"variant {p.variant}")
    res = train(inst, "ma_dqn", int(p.seed), Path(snakemake.output.hyper).parent, hyper,
                placement, profile=f"paper, variant {p.variant}", threads=int(snakemake.threads))
    log.info("variant %s on %s (seed %s): best $%.2f, final $%.2f, trained %.1f s", p.variant,
             inst.case, p.seed, res.profit, res.hyper["final_profit"], res.train_seconds)
