"""Workflow: the inputs rules build an instance offline; a tariff edit replans only prices.

Runs snakemake on the tiny grid of config/test.yaml (one case) in a temporary directory,
through a wrapper Snakefile that includes only common.smk and inputs.smk, so the test does
not depend on the later stages' rule files.
"""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from deepdispatch.instance import load_instance
from tests.conftest import snakemake_env

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).with_name("snakemake")


def _wrapper(tmp: Path) -> Path:
    wf = tmp / "wf"
    wf.mkdir()
    (wf / "resources").symlink_to(ROOT / "resources")
    (wf / "Snakefile").write_text(
        f'configfile: "{ROOT}/config/config.yaml"\n'
        f'include: "{ROOT}/workflow/rules/common.smk"\n'
        f'include: "{ROOT}/workflow/rules/inputs.smk"\n'
    )
    return wf / "Snakefile"


def _smk(snakefile: Path, workdir: Path, *args: str, extra_config: Path | None = None) -> str:
    configs = [str(ROOT / "config" / "test.yaml")] + ([str(extra_config)] if extra_config else [])
    # --configfile takes several values, so it comes last, after the targets
    cmd = [str(SNAKEMAKE), *args, "--snakefile", str(snakefile), "--directory", str(workdir),
           "--cores", "1", "--configfile", *configs]  # fmt: skip
    env = {**snakemake_env(), "PATH": f"{SNAKEMAKE.parent}:{os.environ['PATH']}"}
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    return res.stdout + res.stderr


def _planned(out: str) -> set[str]:
    return set(re.findall(r"^(?:local)?rule (\w+):", out, flags=re.M))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("inputs_wf")
    snakefile = _wrapper(tmp)
    work = tmp / "run"
    work.mkdir()
    _smk(snakefile, work, "results/instances/M3_N5_HDB.json",
         "results/figures/electricity_price.png")
    return snakefile, work


def test_offline_build_writes_a_valid_instance_and_says_which_sources(built):
    _, work = built
    inst = load_instance(work / "results/instances/M3_N5_HDB.json")
    assert inst.M == 3 and inst.N == 5 and inst.T == 6 and inst.step_starts[0] == "15:30"
    assert inst.pads.tolist() == [0, 3, 3, 3]
    assert inst.feasible.sum() >= 1 and inst.demand.sum() > 0
    log = (work / "results/logs/build_flows/build_flows.log").read_text()
    assert "WARNING" in log and "flows:" in log


def test_tariff_change_replans_prices_not_demand(built, tmp_path):
    snakefile, work = built
    assert _planned(_smk(snakefile, work, "-n", "results/instances/M3_N5_HDB.json")) == set()
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    sup = cfg["prices"]["suppliers"]
    sup["amp_ev_tou"]["periods"][0]["price_per_kwh"] = 0.55
    extra = tmp_path / "tariff.yaml"
    extra.write_text(json.dumps({"prices": {"suppliers": sup}}))
    out = _smk(snakefile, work, "-n", "results/instances/M3_N5_HDB.json", extra_config=extra)
    planned = _planned(out)
    assert "build_prices" in planned and "build_instance" in planned
    assert not planned & {"build_flows", "build_departures", "build_modechoice", "build_demand",
                          "build_network"}


def test_a_network_beyond_the_study_counties_gets_modelled_flows(built, tmp_path):
    """Three more vertiports in counties the embedded flows lack (Marin, Napa, Santa Cruz):
    their pairs are modelled by the gravity model, said loudly and recorded; the study
    counties keep their published flows, so the 3-vertiport instance is unchanged."""
    import pandas as pd

    _, study = built
    # all published
    assert json.loads((study / "results/inputs/flows/gravity.json").read_text()) is None
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    vps = cfg["network"]["vertiports"] + [{"icao": "KDVO", "county_fips": "06041"},
                                          {"icao": "KAPC", "county_fips": "06055"},
                                          {"icao": "KWVI", "county_fips": "06087"}]
    extra = tmp_path / "network8.yaml"
    scale = [v for v in cfg["scale"]["vertiports"] if v not in vps]  # no airport twice
    extra.write_text(json.dumps({"network": {"vertiports": vps}, "scale": {"vertiports": scale}}))
    work = tmp_path / "run8"
    work.mkdir()
    _smk(_wrapper(tmp_path), work, "results/instances/M3_N5_HDB.json",
         "results/inputs/demand/daily_demand.csv", extra_config=extra)
    flows = pd.read_csv(work / "results/inputs/flows/county_flows.csv",
                        dtype={"residence_fips": str, "workplace_fips": str})
    published = pd.read_csv(study / "results/inputs/flows/county_flows.csv",
                            dtype={"residence_fips": str, "workplace_fips": str})
    key = ["residence_fips", "workplace_fips"]
    both = flows.merge(published, on=key, suffixes=("", "_study"))
    assert len(both) == 25 and (both["commuters"] == both["commuters_study"]).all()
    modelled = flows[flows["source"] == "gravity"]
    new = {"06041", "06055", "06087"}
    # every ordered pair of distinct counties touching a new one
    assert len(modelled) == 8 * 7 - 5 * 4
    assert (modelled["residence_fips"].isin(new) | modelled["workplace_fips"].isin(new)).all()
    assert (modelled["commuters"] >= 0).all()
    record = json.loads((work / "results/inputs/flows/gravity.json").read_text())
    assert record["modelled_counties"] == ["06041", "06055", "06087"] and record["pairs"] == 20
    assert record["modelled_pairs"] == len(modelled) and record["coef"]["log_miles"] < 0
    log = (work / "results/logs/build_flows/build_flows.log").read_text()
    assert "EXTRAPOLATION" in log and "06041, 06055, 06087" in log
    log = (work / "results/logs/build_modechoice/build_modechoice.log").read_text()
    assert "EXTRAPOLATION" in log and "['06041', '06055', '06087'] have no SAIPE 2018 income" in log
    daily = pd.read_csv(work / "results/inputs/demand/daily_demand.csv")
    assert len(daily) == 8 * 7
    assert (work / "results/instances/M3_N5_HDB.json").read_text() == \
        (study / "results/instances/M3_N5_HDB.json").read_text()


def test_a_scale_day_instance_from_the_scale_network(built):
    """M8_N50_DAY: the full day (06:00, 36 steps) on the first 8 vertiports of
    the scale network, whose routes among the study's five carry the study's demand."""
    import pandas as pd

    snakefile, work = built
    _smk(snakefile, work, "results/instances/M8_N50_DAY.json")
    inst = load_instance(work / "results/instances/M8_N50_DAY.json")
    assert (inst.M, inst.N, inst.T) == (8, 50, 36) and inst.step_starts[0] == "06:00"
    assert inst.step_starts[-1] == "23:30" and inst.pads.tolist() == [0] + [25] * 8
    study = pd.read_csv(work / "results/inputs/demand/daily_demand.csv")
    scale = pd.read_csv(work / "results/inputs/scale/demand/daily_demand.csv")
    assert len(scale) == 12 * 11
    both = study.merge(scale, on=["origin", "destination"], suffixes=("", "_scale"))
    assert len(both) == 20 and (both["daily_passengers"] == both["daily_passengers_scale"]).all()
    # the new vertiports have demand
    assert inst.demand[:, 6:, :].sum() + inst.demand[:, :, 6:].sum() > 0
