"""One SPEC section 8 instance file (deepdispatch.inputs.instances).

A study-regime case also has input ``regime``, the fitted parameters
(deepdispatch.inputs.regime): its tables are the default ones under those parameters.
"""

import json

import pandas as pd

from deepdispatch.inputs.instances import build_instance
from deepdispatch.inputs.regime import load_fit, regime_inputs
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    i, p = snakemake.input, snakemake.params
    tables = {
        "routes": pd.read_csv(i.routes),
        "daily": pd.read_csv(i.daily),
        "demand": pd.read_csv(i.by_step),
        "prices": pd.read_csv(i.prices),
        "aircraft": p.aircraft,
    }
    if "regime" in i.keys():
        params, base_size, suppliers = load_fit(i.regime)
        tables = regime_inputs(params, p.case["block"], **tables, suppliers=suppliers,
                               base_size=base_size)
        log.info("%s: study regime (parameters implied by the study's OPT profits, %s)",
                 p.case["case"], i.regime)
    data = build_instance(
        **p.case,
        vertiports=pd.read_csv(i.vertiports, dtype={"county_fips": str}),
        **tables,
        economics=p.economics,
        min_daily_demand=float(p.min_daily_demand),
    )
    with open(snakemake.output[0], "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")
    log.info("%s: %d routes, %d passengers over %d steps", data["case"], len(data["routes"]),
             sum(d["passengers"] for s in data["steps"] for d in s["demand"]),
             len(data["steps"]))  # fmt: skip
