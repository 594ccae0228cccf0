"""Fit the study regime: parameters implied by the study's published OPT profits.

input: vertiports, routes, daily, by_step, prices (the default inputs tables), study (the
study's published profits, resources/study/profits.csv). params: cases (build_instance
arguments per case), aircraft, economics, min_daily_demand, suppliers (prices.suppliers),
base_size (vertiports of the ``base`` demand group), study_regime (the config section),
time_limit_s (HiGHS limit per solve). threads: solver processes.
output: parameters (JSON: the parameters, their label, the method and the fit's figures),
residuals (CSV, one row per case), trace (CSV, one row per coordinate search).
"""

import json
import logging
import time

import pandas as pd

from deepdispatch.inputs.calibrate import (
    FitSettings,
    RegimeBuilder,
    fit_regime,
    residual_table,
    score_regime,
)
from deepdispatch.inputs.regime import RegimeParameters
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    i, p = snakemake.input, snakemake.params
    # one warning per solve otherwise
    logging.getLogger("deepdispatch.inputs.prices").setLevel(logging.ERROR)
    tables = {
        "vertiports": pd.read_csv(i.vertiports, dtype={"county_fips": str}),
        "routes": pd.read_csv(i.routes),
        "daily": pd.read_csv(i.daily),
        "demand": pd.read_csv(i.by_step),
        "prices": pd.read_csv(i.prices),
    }
    builder = RegimeBuilder(list(p.cases), tables, aircraft=p.aircraft, economics=p.economics,
                            min_daily_demand=float(p.min_daily_demand), suppliers=p.suppliers,
                            base_size=int(p.base_size))  # fmt: skip
    study = pd.read_csv(i.study, comment="#")
    study = study[study["method"] == "opt"].set_index("case")["profit_usd"].astype(float).to_dict()
    targets = {c: study[c] for c in builder.cases if c in study}
    section = p.study_regime
    settings = FitSettings.from_config(section["fit"], float(p.time_limit_s))
    t0 = time.perf_counter()
    if section["parameters"] is None:
        source = "fit"
        result = fit_regime(builder, targets, settings, workers=int(snakemake.threads))
    else:
        source = "config"
        given = RegimeParameters.from_dict(section["parameters"], builder.blocks, builder.groups,
                                           p.suppliers)
        result = score_regime(builder, targets, given, settings, workers=int(snakemake.threads))
    seconds = time.perf_counter() - t0
    tol = float(section["fit"]["tolerance"])
    residuals = residual_table(result, targets, builder.cases, tol)
    residuals.to_csv(snakemake.output.residuals, index=False)
    result.trace.to_csv(snakemake.output.trace, index=False)
    within = int(residuals["within_tolerance"].sum())
    out = {
        "label": "implied by the study's published OPT profits (Table 3), not observed",
        "source": source,
        "parameters": result.parameters.to_dict(),
        "blocks": builder.blocks,
        "groups": builder.groups,
        "base_size": builder.base_size,
        "suppliers": p.suppliers,
        "tolerance": tol,
        "objective": result.objective,
        "start_objective": result.start_objective,
        "within_tolerance": within,
        "cases": len(residuals),
        "solves": result.solves,
        "seconds": round(seconds, 3),
        "settings": section["fit"],
        "method": (
            "Least squares on the relative error of our proven OPT profit against the study's "
            "published OPT profit, over the cases of the grid. Parameters: a demand multiplier per "
            "demand block and route group (routes among vertiports 1.."
            f"{builder.base_size}, then the routes each added vertiport brings), applied to the "
            "expected demand of every half-hour bin before the integer apportionment; a global "
            "factor on the geodesic route lengths (bounds "
            f"{settings.route_length_bounds}); a factor on the aircraft's range at the same "
            f"battery (bounds {settings.range_bounds}); and the prices of the periods of tariff "
            f"{settings.price_supplier} that are not published here (bounds "
            f"{settings.price_bounds} $/kWh), which join the mean electricity price. Search: "
            f"cyclic coordinate search, {settings.passes} passes, each coordinate a global 1-D "
            f"search ({settings.grid}-point grid over its bounds, then {settings.refine} "
            "golden-section steps), the exact optimiser (linopy + HiGHS, proven optimum) inside "
            "the fit."
            if source == "fit"
            else "Parameters given in config (study_regime.parameters); not fitted here."
        ),
    }
    with open(snakemake.output.parameters, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    log.info("study regime (%s): %d of %d cases within %.0f%% of the study's OPT; objective %.6f "
             "(start %.6f); %d solves, %.1f s -> %s", source, within, len(residuals), 100 * tol,
             result.objective, result.start_objective, result.solves, seconds,
             snakemake.output.parameters)  # fmt: skip
