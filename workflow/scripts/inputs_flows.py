"""County-to-county commute flows (deepdispatch.inputs.flows)."""

import pandas as pd

from deepdispatch.inputs.flows import build_flows
from deepdispatch.inputs.metadata import write_provenance
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    counties = list(pd.read_csv(snakemake.input.vertiports, dtype={"county_fips": str})["county_fips"])
    p = snakemake.params
    table, message = build_flows(
        p.source,
        counties,
        acs_path=snakemake.input.acs,
        lodes_path=snakemake.input.get("lodes"),
        lodes_url=p.lodes_url,
        download_dest=p.download_dest,
        timeout_s=float(p.timeout_s),
    )
    log.warning("SOURCE %s", message)
    table.to_csv(snakemake.output[0], index=False)
    write_provenance(snakemake.output.provenance, name="commute flows", requested=p.source,
                     used=sorted(table["source"].unique().tolist()), message=message)
    log.info("%d county pairs, %d commuters in all", len(table), int(table["commuters"].sum()))
