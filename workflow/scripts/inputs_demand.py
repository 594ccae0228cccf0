"""Daily eVTOL demand per route and passengers per 30-min step (deepdispatch.inputs.demand)."""

import pandas as pd

from deepdispatch.inputs.demand import daily_route_demand, demand_by_step
from deepdispatch.inputs.departures import validate_curves
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    fips = {"county_fips": str, "residence_fips": str, "workplace_fips": str}
    vps = pd.read_csv(snakemake.input.vertiports, dtype=fips)
    flows = pd.read_csv(snakemake.input.flows, dtype=fips)
    shares = pd.read_csv(snakemake.input.shares, dtype=fips)
    curves = validate_curves(pd.read_csv(snakemake.input.curves), snakemake.input.curves)
    daily = daily_route_demand(vps, flows, shares)
    by_step = demand_by_step(daily, curves)
    daily.to_csv(snakemake.output.daily, index=False)
    by_step.to_csv(snakemake.output.by_step, index=False)
    for r in daily.itertuples():
        log.info("route %d->%d (%s->%s): %d passengers/day", r.origin, r.destination, r.origin_icao,
                 r.destination_icao, r.daily_passengers)  # fmt: skip
