# Helpers of the inputs stage (workflow/rules/inputs.smk): the sources table, the download
# folder, the inputs each build rule reads, and the parameters of one case's instance.

import yaml

from deepdispatch.config import DAY_BLOCK, check_pads, parse_case, scale_vertiports

SOURCES = yaml.safe_load((RESOURCES / "sources.yaml").read_text())
# network -> (folder of its inputs, its vertiports): the study's; the scale grid's,
# the study's vertiports first
NETWORKS = {
    "study": ("results/inputs", config["network"]["vertiports"]),
    "scale": ("results/inputs/scale", scale_vertiports(config)),
}
DOWNLOADS = RESOURCES / "downloads"


def _flows_inputs(wildcards):
    out = {"acs": RESOURCES / "acs_2009_2013_county_flows.csv",
           "population": RESOURCES / "county_population_2020.csv"}
    if config["demand"]["flows"]["source"] == "lodes2019":
        out["lodes"] = DOWNLOADS / "ca_od_main_JT00_2019.csv.gz"
    return out


def _departures_inputs(wildcards):
    out = {"census": RESOURCES / "census2000_time_leaving_home.csv"}
    if config["demand"]["departures"]["source"] == "nhts2017":
        out["nhts"] = DOWNLOADS / "nhts2017_csv.zip"
    return out


def _network_inputs(wildcards):
    """The network tables a case's instance is built from: a DAY case's are the scale network's."""
    scale = parse_case(bare_case(wildcards)).block == DAY_BLOCK
    d = NETWORKS["scale" if scale else "study"][0]
    return {"vertiports": f"{d}/network/vertiports.csv", "routes": f"{d}/network/routes.csv",
            "daily": f"{d}/demand/daily_demand.csv", "by_step": f"{d}/demand/demand_by_step.csv"}


def _case_params(wildcards):
    c = parse_case(bare_case(wildcards))
    day = c.block == DAY_BLOCK
    return {
        "case": c.id,
        "M": c.M,
        "N": c.N,
        "block": c.block,
        "block_start": config["scale"]["day"]["start"] if day else config["episode"]["blocks"][c.block],
        "steps": config["scale"]["day"]["steps"] if day else config["episode"]["steps"],
        "step_minutes": config["episode"]["step_minutes"],
        "pads": check_pads(config, c, source="workflow config"),
    }


def _regime_inputs(wildcards):
    """A study-regime case's instance also reads the fitted parameters."""
    if wildcards.case.startswith(f"{REGIME}/"):
        return {"regime": f"results/inputs/{REGIME}/parameters.json"}
    return {}
