"""One SPEC section 8 instance file (deepdispatch.inputs.instances)."""

import json

import pandas as pd

from deepdispatch.inputs.instances import build_instance
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    i, p = snakemake.input, snakemake.params
    data = build_instance(
        **p.case,
        vertiports=pd.read_csv(i.vertiports, dtype={"county_fips": str}),
        routes=pd.read_csv(i.routes),
        daily=pd.read_csv(i.daily),
        demand=pd.read_csv(i.by_step),
        prices=pd.read_csv(i.prices),
        aircraft=p.aircraft,
        economics=p.economics,
        min_daily_demand=float(p.min_daily_demand),
    )
    with open(snakemake.output[0], "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")
    log.info("%s: %d routes, %d passengers over %d steps", data["case"], len(data["routes"]),
             sum(d["passengers"] for s in data["steps"] for d in s["demand"]), len(data["steps"]))  # fmt: skip
