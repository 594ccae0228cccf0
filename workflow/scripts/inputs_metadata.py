"""Provenance of the inputs stage (deepdispatch.inputs.metadata)."""

import json

from deepdispatch.inputs.metadata import inputs_metadata
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    meta = inputs_metadata(
        list(snakemake.input.provenance),
        snakemake.input.coefficients,
        snakemake.input.prices,
        dict(snakemake.params.suppliers),
        gravity_json=snakemake.input.gravity,
        incomes_json=snakemake.input.incomes,
        network=snakemake.params.network,
    )
    with open(snakemake.output[0], "w") as fh:
        json.dump(meta, fh, indent=1)
        fh.write("\n")
    for d in meta["deviations"]:
        log.warning("DEVIATION %s", d)
