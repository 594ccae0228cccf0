# Helpers of the study-regime stage (workflow/rules/study_regime.smk): its cases' instance
# parameters, the methods it compares, and the files of its tables.

from types import SimpleNamespace

# Methods run on the study regime's instances: those of study_regime.methods that the
# default run has (opt always), in the default run's order.
REGIME_METHODS = [m for m in METHODS_RUN if m in config["study_regime"]["methods"] or m == "opt"]
REGIME_GAP_METHODS = [m for m in REGIME_METHODS if m != "opt"]
REGIME_INSTANCES = expand(f"results/instances/{REGIME}/{{case}}.json", case=CASE_IDS)


def regime_case_params():
    """build_instance arguments of every case of the grid (the calibration builds them all)."""
    return [_case_params(SimpleNamespace(case=c)) for c in CASE_IDS]


# The default inputs tables and the params that build the grid's instances from them under a
# parameter set (deepdispatch.inputs.calibrate.RegimeBuilder): the calibration's, and the
# report's (its per-aircraft bound).
REGIME_TABLES = {
    "vertiports": "results/inputs/network/vertiports.csv",
    "routes": "results/inputs/network/routes.csv",
    "daily": "results/inputs/demand/daily_demand.csv",
    "by_step": "results/inputs/demand/demand_by_step.csv",
    "prices": "results/inputs/prices/price_by_step.csv",
}
REGIME_BUILD_PARAMS = {
    "cases": regime_case_params(),
    "aircraft": config["aircraft"],
    "economics": config["economics"],
    "min_daily_demand": config["network"]["min_daily_demand"],
    "suppliers": config["prices"]["suppliers"],
    "base_size": min(config["grid"]["M"]),
}


def regime_table(name, cap, formats=("md", "tex", "html")):
    """Output files of one study-regime table, its HTML shown in the report."""
    out = {}
    for ext in formats:
        path = f"{TABLES}/{REGIME}/{name}.{ext}"
        key = f"{name}_{ext}"
        out[key] = report(path, caption=caption(cap), category="6 Study regime") if ext == "html" else path
    return out
