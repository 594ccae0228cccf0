"""Mode-choice coefficients, values of time and eVTOL shares (deepdispatch.inputs.modechoice)."""

import pandas as pd

from deepdispatch.inputs.common import read_table
from deepdispatch.inputs.modechoice import (
    config_coefficients,
    estimate_coefficients,
    income_classes,
    mode_shares,
    values_of_time,
)
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    mc = snakemake.params.modechoice
    if mc["coefficients"]["source"] == "estimate":
        coef = estimate_coefficients()
        log.warning("SOURCE mode choice: coefficients estimated on statsmodels' modechoice data (log-lik %.2f)",
                    coef.attrs["loglik"])  # fmt: skip
    else:
        coef = config_coefficients(mc["coefficients"])
        log.warning("SOURCE mode choice: config coefficients (%s)", mc["coefficients"]["citation"])
    vot = values_of_time(coef)
    ctx = read_table(snakemake.input.context, ["fips", "median_household_income_usd"], dtype={"fips": str})
    classes = income_classes(ctx, mc["income_classes"], snakemake.input.context)
    vps = pd.read_csv(snakemake.input.vertiports, dtype={"county_fips": str})
    routes = pd.read_csv(snakemake.input.routes)
    fips = dict(zip(vps["id"], vps["county_fips"], strict=True))
    pairs = pd.DataFrame({"residence_fips": routes["origin"].map(fips), "workplace_fips": routes["destination"].map(fips),
                          "miles": routes["miles"]})  # fmt: skip
    shares = mode_shares(pairs, coef, classes, mc["attributes"], mc["applied_asc"], float(mc["transfer_penalty_ovt_minutes"]),
                         float(snakemake.params.fare_per_mile), float(snakemake.params.cruise_mph))  # fmt: skip
    coef.to_csv(snakemake.output.coefficients, index=False)
    vot.to_csv(snakemake.output.values_of_time, index=False)
    shares.to_csv(snakemake.output.shares, index=False)
    s = shares["share_evtol"]
    log.info("eVTOL share per county pair: min %.4f, median %.4f, max %.4f", s.min(), s.median(), s.max())
    if (s > 0.05).any():
        log.warning("eVTOL share above 5%% for %d county pairs: check attributes", int((s > 0.05).sum()))
