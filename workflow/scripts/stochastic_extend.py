"""One method on all of a case's test days: the pilot's plans and rows, then the method on
the days after the pilot's (deepdispatch.stochastic.precision.extend_run).

params: run (as stochastic_method's). input: instance, days (the case's days JSON of
stochastic_test_days), scenarios (the test days), pilot (the pilot's days), pilot_plan,
pilot_rows (the run on the pilot's days), opt_plan, run (the trained methods' network
files). output: plan, rows (results/stochastic/{plans,rows}/{run}/{case}.csv, every test
day; each day's plan replayed to its profit). A case whose pilot is enough (most of them)
gets the pilot's files as they are, without the method's imports.
"""

import json
import shutil

from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    r, i, o = dict(snakemake.params.run), snakemake.input, snakemake.output
    with open(i.days) as fh:
        days = json.load(fh)
    if days["days"] == days["pilot_days"]:  # what extend_run does then, at a job's least cost
        shutil.copyfile(i.pilot_plan, o.plan)
        shutil.copyfile(i.pilot_rows, o.rows)
        log.info("%s on %s: the pilot's %d days are the test days", r["method"], r["case"],
                 days["days"])
    else:
        from pathlib import Path

        import pandas as pd

        from deepdispatch.instance import load_instance
        from deepdispatch.plans import plan_actions, read_placement, read_plan
        from deepdispatch.stochastic.methods import score_settings
        from deepdispatch.stochastic.precision import extend_run
        from deepdispatch.stochastic.scenario_files import read_scenarios

        inst = load_instance(i.instance)
        test, pilot = read_scenarios(i.scenarios, inst), read_scenarios(i.pilot, inst)
        if len(test) != days["days"]:
            raise RuntimeError(f"{i.scenarios}: {len(test)} days, {i.days} says {days['days']}")
        placement = read_placement(i.opt_plan, inst)
        _, actions = plan_actions(read_plan(i.opt_plan, inst), inst)
        run_dir = Path(i.run[0]).parent if len(i.run) else None
        rows = extend_run(r["method"], inst, test, pilot, pilot_plan=i.pilot_plan,
                          pilot_rows=pd.read_csv(i.pilot_rows), placement=placement,
                          out_plan=o.plan, opt_actions=actions, threads=int(snakemake.threads),
                          run_dir=run_dir, log=log, **score_settings(r, inst))
        rows.to_csv(o.rows, index=False)
        log.info("%s on %s: %d test days (%d in the pilot)", r["method"], inst.case, len(test),
                 len(pilot))
