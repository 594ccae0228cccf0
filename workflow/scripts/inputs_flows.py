"""County-to-county commute flows (deepdispatch.inputs.flows); the pairs of counties the
source does not cover modelled by the gravity model (deepdispatch.inputs.gravity).

input: vertiports (the network: its counties), acs (embedded table), lodes (when
configured), population (embedded 2020 county populations: the gravity model's).
output: the flows table, provenance.json (which source was used, and whether any pair
was modelled), gravity.json (the fit and the modelled counties; null when none).
"""

import json
from pathlib import Path

import pandas as pd

from deepdispatch.inputs.flows import acs_counties, build_flows
from deepdispatch.inputs.gravity import MODELLED_SOURCE, complete_flows, read_population
from deepdispatch.inputs.metadata import write_provenance
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    counties = list(pd.read_csv(snakemake.input.vertiports,
                                dtype={"county_fips": str})["county_fips"])
    counties = list(dict.fromkeys(counties))  # one entry per county, network order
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
    # LODES covers every California county; the embedded table only its five
    covered = (counties if set(table["source"]) == {"lodes2019"}
               else acs_counties(snakemake.input.acs))
    population = read_population(snakemake.input.population)
    table, fit = complete_flows(table, counties, covered, population,
                                where=str(snakemake.input.population))
    record = None
    if fit is not None:
        missing = [c for c in counties if c not in set(covered)]
        message += (f"; EXTRAPOLATION: the {len(missing)} counties {', '.join(missing)} have no "
                    "published flows, their pairs are modelled by a gravity model (PPML) fitted "
                    f"to {fit.n} published inter-county flows (pseudo-R^2 {fit.pseudo_r2:.3f})")
        record = {**fit.summary(), "modelled_counties": missing,
                  "fitted_on": sorted(set(covered) & set(counties)),
                  "population": Path(snakemake.input.population).name, "modelled_pairs":
                  int((table["source"] == MODELLED_SOURCE).sum())}
    log.warning("SOURCE %s", message)
    table.to_csv(snakemake.output[0], index=False)
    with open(snakemake.output.gravity, "w") as f:
        json.dump(record, f, indent=1)
        f.write("\n")
    write_provenance(snakemake.output.provenance, name="commute flows", requested=p.source,
                     used=sorted(table["source"].unique().tolist()), message=message)
    log.info("%d county pairs, %d commuters in all", len(table), int(table["commuters"].sum()))
