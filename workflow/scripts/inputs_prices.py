"""Electricity price per 30-min step (deepdispatch.inputs.prices)."""

from deepdispatch.inputs.prices import price_table
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    sup = snakemake.params.suppliers
    table = price_table(sup)
    used = [k for k in sup if table[k].notna().any()]
    log.warning("SOURCE prices for %s: mean over suppliers with a price in force; "
                "priced: %s; unpriced: %s", snakemake.params.date, used,
                [k for k in sup if k not in used])  # fmt: skip
    table.to_csv(snakemake.output[0], index=False)
