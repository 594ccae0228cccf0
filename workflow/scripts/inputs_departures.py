"""Departure-time curves (deepdispatch.inputs.departures)."""

from deepdispatch.inputs.departures import build_departures
from deepdispatch.inputs.metadata import write_provenance
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    p = snakemake.params
    curves, message = build_departures(
        p.source,
        census_path=snakemake.input.census,
        return_shift_hours=float(p.return_shift_hours),
        states=list(p.states),
        cbsas=list(p.cbsas) if p.cbsas else None,
        nhts_path=snakemake.input.get("nhts"),
        nhts_url=p.nhts_url,
        download_dest=p.download_dest,
        timeout_s=float(p.timeout_s),
    )
    log.warning("SOURCE %s", message)
    curves.to_csv(snakemake.output[0], index=False)
    write_provenance(snakemake.output.provenance, name="departure curves", requested=p.source,
                     used=[message], message=message)
