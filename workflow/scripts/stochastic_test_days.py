"""A case's test days by Stein's two-stage rule (deepdispatch.stochastic.precision).

params: case, demand ({distribution, dispersion, sigma}), seed (of the day streams),
halfwidth (target points, or None), assurance (or None), max_days. input: instance (the mean), pilot
(the pilot's days), rows (every run's rows on the pilot's days). output: days (JSON: the
pilot's days, the case's days, each method's pilot half-width and days needed), scenarios
(results/scenarios/test/{case}.csv: days 0..n-1 of the test stream, the pilot's first).
"""

import json

from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.stochastic.precision import stein_days
from deepdispatch.stochastic.scenario_files import read_scenarios, write_scenarios
from deepdispatch.stochastic.scenarios import DemandModel, sample_days
from deepdispatch.stochastic.summary import check_rows, collect_rows

with script_logging(snakemake) as log:
    p, i, o = snakemake.params, snakemake.input, snakemake.output
    inst = load_instance(i.instance)
    pilot = read_scenarios(i.pilot, inst)
    rows = collect_rows(list(i.rows))
    check_rows(rows)
    days = stein_days(rows, p.halfwidth, int(p.max_days), p.assurance)
    if days["pilot_days"] != len(pilot):
        raise RuntimeError(f"{p.case}: the pilot rows cover {days['pilot_days']} days, "
                           f"{i.pilot} has {len(pilot)}")
    model = DemandModel.from_dict(dict(p.demand))
    demand = sample_days(inst, model, int(p.seed), days["days"], stream="test")
    if (demand[:len(pilot)] != pilot.demand).any():
        raise RuntimeError(f"{i.pilot}: not the first days of the test stream "
                           f"(seed {p.seed}, {model.label()})")
    write_scenarios(o.scenarios, inst, demand)
    with open(o.days, "w") as fh:
        json.dump(days, fh, indent=2)
        fh.write("\n")
    widest = max(days["methods"].items(), key=lambda kv: kv[1]["days_needed"], default=(None, {}))
    log.info("%s: %d test days (pilot %d; target +-%s points; %s needs %s%s)", p.case, days["days"],
             days["pilot_days"], p.halfwidth, widest[0], widest[1].get("days_needed"),
             ", capped at max_days" if days["capped"] else "")
