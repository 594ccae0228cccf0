"""Figures of the inputs stage (deepdispatch.inputs.figures); the rule name picks the figure."""

import pandas as pd

from deepdispatch.inputs import figures
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    i, p = snakemake.input, snakemake.params
    out = [snakemake.output.png, snakemake.output.pdf]
    rule = snakemake.rule
    if rule == "plot_network_map":
        figures.plot_network_map(pd.read_csv(i.vertiports, dtype={"county_fips": str}),
                                 pd.read_csv(i.routes), pd.read_csv(i.daily),
                                 float(p.min_daily_demand), out)  # fmt: skip
    elif rule == "plot_demand_by_route":
        figures.plot_demand_by_route(pd.read_csv(i.by_step), pd.read_csv(i.vertiports),
                                     pd.read_csv(i.routes), dict(p.blocks), int(p.steps),
                                     out)  # fmt: skip
    elif rule == "plot_electricity_price":
        figures.plot_electricity_price(pd.read_csv(i.prices), list(p.suppliers), dict(p.blocks),
                                       int(p.steps), out)
    else:
        raise ValueError(f"inputs_figures.py: unknown rule {rule}")
    log.info("wrote %s", out)
