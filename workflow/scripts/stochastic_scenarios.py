"""Draw one case's test days: results/scenarios/test/{case}.csv (SPEC section 9).

params: case (grid id), demand ({distribution, dispersion, sigma}), days (count), seed.
input: instance (JSON; its demand is the mean). output: the scenario CSV.
"""

from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.stochastic.scenario_files import read_scenarios, write_scenarios
from deepdispatch.stochastic.scenarios import DemandModel, sample_days

with script_logging(snakemake) as log:
    p = snakemake.params
    inst = load_instance(snakemake.input.instance)
    model = DemandModel.from_dict(dict(p.demand))
    demand = sample_days(inst, model, int(p.seed), int(p.days), stream="test")
    write_scenarios(snakemake.output[0], inst, demand)
    back = read_scenarios(snakemake.output[0], inst)
    log.info("%s: %d test days (%s, seed %s), mean passengers per day %.1f (instance %d)", p.case,
             len(back), model.label(), p.seed, back.demand.sum(axis=(1, 2, 3)).mean(),
             int((inst.demand * inst.feasible).sum()))
