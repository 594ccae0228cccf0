"""Mode-choice coefficients, values of time and eVTOL shares (deepdispatch.inputs.modechoice).

The income class of a network county that county_context.csv (SAIPE 2018) lacks comes
from the ACS 2014-2018 table (input ``acs_income``) rescaled to the SAIPE level, said
loudly (complete_incomes).
"""

import json
from pathlib import Path

import pandas as pd

from deepdispatch.inputs.common import read_table
from deepdispatch.inputs.modechoice import (
    complete_incomes,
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
        log.warning("SOURCE mode choice: coefficients estimated on statsmodels' "
                    "modechoice data (log-lik %.2f)", coef.attrs["loglik"])  # fmt: skip
    else:
        coef = config_coefficients(mc["coefficients"])
        log.warning("SOURCE mode choice: config coefficients (%s)", mc["coefficients"]["citation"])
    vot = values_of_time(coef)
    ctx = read_table(snakemake.input.context, ["fips", "median_household_income_usd"],
                     dtype={"fips": str})
    vps = pd.read_csv(snakemake.input.vertiports, dtype={"county_fips": str})
    other = read_table(snakemake.input.acs_income, ["fips", "median_household_income_usd"],
                       dtype={"fips": str})
    ctx, rescaled = complete_incomes(ctx, other, list(vps["county_fips"]),
                                     str(snakemake.input.acs_income))
    if rescaled is not None:
        log.warning("SOURCE mode choice: EXTRAPOLATION: counties %s have no SAIPE 2018 income; "
                    "their ACS 2014-2018 incomes x %.4f (the mean SAIPE / ACS ratio of %s): %s",
                    rescaled["counties"], rescaled["ratio"], rescaled["matched_on"],
                    rescaled["income"])
    classes = income_classes(ctx, mc["income_classes"], snakemake.input.context,
                             counties=list(vps["county_fips"]))
    routes = pd.read_csv(snakemake.input.routes)
    fips = dict(zip(vps["id"], vps["county_fips"], strict=True))
    pairs = pd.DataFrame({"residence_fips": routes["origin"].map(fips),
                          "workplace_fips": routes["destination"].map(fips),
                          "miles": routes["miles"]})  # fmt: skip
    shares = mode_shares(pairs, coef, classes, att=mc["attributes"], applied_asc=mc["applied_asc"],
                         transfer_penalty_ovt_minutes=float(mc["transfer_penalty_ovt_minutes"]),
                         fare_per_mile=float(snakemake.params.fare_per_mile),
                         cruise_mph=float(snakemake.params.cruise_mph))
    coef.to_csv(snakemake.output.coefficients, index=False)
    vot.to_csv(snakemake.output.values_of_time, index=False)
    shares.to_csv(snakemake.output.shares, index=False)
    if rescaled is not None:  # the file's name, not this machine's path
        rescaled = {**rescaled, "source": Path(rescaled["source"]).name}
    with open(snakemake.output.incomes, "w") as f:  # the extrapolation record (null: none)
        json.dump(rescaled, f, indent=1)
        f.write("\n")
    s = shares["share_evtol"]
    log.info("eVTOL share per county pair: min %.4f, median %.4f, max %.4f", s.min(), s.median(),
             s.max())
    if (s > 0.05).any():
        log.warning("eVTOL share above 5%% for %d county pairs: check attributes",
                    int((s > 0.05).sum()))
