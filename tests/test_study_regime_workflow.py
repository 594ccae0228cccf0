"""The study-regime target on config/test.yaml, in a copy of the reference run.

The copy keeps the reference run's files and Snakemake metadata, so the target has to
add the study regime (fit, instances, methods, tables) without rerunning any job of the
default regime; and neutral parameters given in config must rebuild the default
instance byte for byte.
"""

from __future__ import annotations

import json
import shutil

import pandas as pd
import pytest

from deepdispatch.instance import load_instance
from deepdispatch.plans import read_plan, replay_plan
from tests.conftest import TEST_CONFIG, run_snakemake

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("reference_run")]  # tests/conftest.py

CASE = "M3_N5_HDB"
# a quick fit of the one test case: one pass, 3-point grids, no refinement
QUICK_FIT = {"study_regime": {"fit": {"passes": 1, "grid": 3, "refine": 0}}}


def _copy(reference_run, tmp_path, name):
    work = tmp_path / name
    shutil.copytree(reference_run, work, symlinks=True)
    return work


def _config(tmp_path, data, name):
    path = tmp_path / f"{name}.yaml"
    path.write_text(json.dumps(data))
    return path


@pytest.fixture(scope="module")
def regime_run(reference_run, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("study_regime")
    work = _copy(reference_run, tmp, "run")
    default_files = {p: p.stat().st_mtime_ns for p in (work / "results").rglob("*") if p.is_file()}
    extra = _config(tmp, QUICK_FIT, "quick_fit")
    res = run_snakemake(["study_regime", "--cores", "2", "--configfile", str(TEST_CONFIG),
                         str(extra)], work, timeout=1200)  # fmt: skip
    assert res.returncode == 0, (res.stdout + res.stderr)[-5000:]
    return work, default_files, res.stdout + res.stderr


def test_the_target_adds_the_regime_and_reruns_nothing_of_the_default(regime_run):
    work, default_files, log = regime_run
    changed = [str(p) for p, t in default_files.items() if p.exists() and p.stat().st_mtime_ns != t]
    # Snakemake's own bookkeeping aside, no file of the default regime was rewritten
    assert not [c for c in changed if "/logs/" not in c and "/benchmarks/" not in c], changed
    outputs = [line.split("output:", 1)[1] for line in log.splitlines() if "output:" in line]
    # every job was the regime's
    assert outputs and all("study_regime" in o for o in outputs), outputs


def test_fit_report_is_labelled_implied_and_scores_every_case(regime_run):
    work, _, _ = regime_run
    fit = json.loads((work / "results/inputs/study_regime/parameters.json").read_text())
    assert "implied" in fit["label"] and "not observed" in fit["label"]
    assert fit["source"] == "fit" and fit["cases"] == 1
    assert fit["objective"] <= fit["start_objective"]
    res = pd.read_csv(work / "results/inputs/study_regime/residuals.csv")
    assert res["case"].tolist() == [CASE]
    assert abs(res["implied_rel_error"].iloc[0]) <= abs(res["default_rel_error"].iloc[0])
    trace = pd.read_csv(work / "results/inputs/study_regime/fit_trace.csv")
    # one pass over: the demand multiplier of each (block, group), the length and range factors,
    # each price
    n_demand = sum(len(g) for g in fit["parameters"]["demand"].values())
    assert n_demand == 1 and fit["groups"] == ["base"]  # grid M = [3]: the base group only
    assert len(trace) == n_demand + 2 + len(fit["parameters"]["prices"])


def test_regime_plans_replay_on_the_regime_instances(regime_run):
    work, _, _ = regime_run
    inst = load_instance(work / f"results/instances/study_regime/{CASE}.json")
    plans = sorted((work / "results/plans").rglob(f"study_regime/{CASE}.csv"))
    methods = {p.relative_to(work / "results/plans").parts[0] for p in plans}
    assert methods == {"opt", "greedy", "ma_dqn", "ma_dqn_rollout", "sa_dqn", "sa_dqn_rollout"}
    for p in plans:
        rep = replay_plan(inst, read_plan(p, inst))
        assert rep.ok, (p, rep.summary())
    profit = pd.read_csv(work / "results/tables/study_regime/profit.csv")
    assert set(profit["case"]) == {CASE} and set(profit["method"]) == methods
    check = pd.read_csv(work / "results/tables/study_regime/replay_check.csv")
    assert len(check) == len(plans)


def test_two_regime_tables_and_figures(regime_run):
    work, _, _ = regime_run
    gaps = pd.read_csv(work / "results/tables/regime_gaps.csv")
    assert set(gaps["method"]) == {"greedy", "ma_dqn", "ma_dqn_rollout", "sa_dqn", "sa_dqn_rollout"}
    assert gaps["default_gap"].notna().all() and gaps["implied_gap"].notna().all()
    default = pd.read_csv(work / "results/tables/profit.csv").set_index(["method"])
    regime = pd.read_csv(work / "results/tables/study_regime/profit.csv").set_index(["method"])
    g = gaps.set_index("method").loc["greedy"]
    for col, prof in (("default_gap", default), ("implied_gap", regime)):
        opt, greedy = float(prof.loc["opt", "profit"]), float(prof.loc["greedy", "profit"])
        assert g[col] == pytest.approx(100 * (opt - greedy) / opt, abs=1e-6)
    for name in ("regime_gap_ma_dqn", "regime_fit", "regime_parameters", "regime_gap_summary"):
        for ext in ("md", "tex", "html"):
            assert (work / f"results/tables/study_regime/{name}.{ext}").stat().st_size > 0
    for fig in ("regime_profit_vs_n", "regime_fit"):
        assert (work / f"results/figures/{fig}.png").stat().st_size > 0
    notes = (work / "results/tables/study_regime/notes.rst").read_text()
    assert "implied" in notes


def test_neutral_parameters_rebuild_the_default_instance_byte_for_byte(reference_run, tmp_path):
    work = _copy(reference_run, tmp_path, "neutral")
    neutral = {"demand": {"HDB": {"base": 1.0}}, "route_length_factor": 1.0, "range_factor": 1.0,
               "price_supplier": None, "prices": {}}  # fmt: skip
    extra = _config(tmp_path, {"study_regime": {"parameters": neutral}}, "neutral")
    res = run_snakemake([f"results/instances/study_regime/{CASE}.json", "--cores", "1",
                         "--configfile", str(TEST_CONFIG), str(extra)], work,
                        timeout=600)  # fmt: skip
    assert res.returncode == 0, (res.stdout + res.stderr)[-3000:]
    a = (work / f"results/instances/{CASE}.json").read_bytes()
    b = (work / f"results/instances/study_regime/{CASE}.json").read_bytes()
    assert a == b
    fit = json.loads((work / "results/inputs/study_regime/parameters.json").read_text())
    assert fit["source"] == "config"
