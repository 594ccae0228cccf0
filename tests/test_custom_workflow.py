"""The dispatcher of docs/extending.md run by the pipeline: config/test.yaml plus
docs/examples/custom_methods.yaml on a copy of the session's reference run, for the tables
(not the report), so that the new method's jobs and the tables run, no solve or training.
Its rows reach profit.csv, the gaps and stochastic.csv, its plans replay, its heat map is
drawn, and ``deepdispatch evaluate`` gives the same numbers. On the sampled days it runs
beside the hindsight bound only: the test days of a case depend on every method's pilot, so
a new method would rerun every other method's test days."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys

import pandas as pd
import pytest

from tests.conftest import REPO, TEST_CONFIG, snakemake_argv, snakemake_env

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("reference_run")]  # tests/conftest.py

EXAMPLES = REPO / "docs" / "examples"
CUSTOM_CONFIG = EXAMPLES / "custom_methods.yaml"
NAME, SPEC = "busiest_route", "busiest_route:make"


def _env():
    env = snakemake_env()
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(EXAMPLES), env.get("PYTHONPATH", "")) if p)
    return env


@pytest.fixture(scope="module")
def custom_run(reference_run, tmp_path_factory):
    work = tmp_path_factory.mktemp("custom_run") / "run"
    shutil.copytree(reference_run, work, symlinks=True)
    # on the sampled days beside hindsight only: a new method changes every case's test days
    # (they depend on every method's pilot), which would rerun every other method's days
    only_bound = work / "only_hindsight.yaml"
    only_bound.write_text("stochastic:\n  methods: [hindsight]\n")
    targets = ["results/tables/profit.csv", "results/tables/gaps.csv",
               "results/tables/replay_check.csv", "results/tables/stochastic.csv",
               "results/tables/stochastic_summary.csv", f"results/figures/gap_heatmap_{NAME}.png"]
    args = [*targets, "--cores", "2", "--configfile", str(TEST_CONFIG), str(CUSTOM_CONFIG),
            str(only_bound)]
    res = subprocess.run(snakemake_argv(args, work), capture_output=True, text=True, timeout=900,
                         env=_env(), cwd=work)
    assert res.returncode == 0, (res.stdout + res.stderr)[-5000:]
    return work, res.stdout + res.stderr


def test_only_the_new_method_and_the_tables_run(custom_run):
    _, log = custom_run
    ran = set(re.findall(r"^(?:localrule|rule) (\w+):", log, flags=re.M))
    assert f"custom_{NAME}" in ran and "profit_table" in ran
    assert not ran & {"solve_opt", "train_ma_dqn", "train_sa_dqn", "stochastic_train",
                      "build_instance"}
    assert "stochastic_method" in ran  # the new method's pilot (hindsight's is done)


def test_its_rows_reach_the_tables_and_its_plans_replay(custom_run):
    work, _ = custom_run
    profit = pd.read_csv(work / "results/tables/profit.csv")
    cases = sorted(set(profit["case"]))
    mine = profit[profit["method"] == NAME]
    assert sorted(mine["case"]) == cases and mine["seed"].isna().all()
    gaps = pd.read_csv(work / "results/tables/gaps.csv")
    assert sorted(gaps.loc[gaps["method"] == NAME, "case"]) == cases
    replay = pd.read_csv(work / "results/tables/replay_check.csv")
    assert replay.loc[replay["method"] == NAME, "ok"].all() \
        and (replay["method"] == NAME).sum() == len(cases)
    stoch = pd.read_csv(work / "results/tables/stochastic.csv")
    hind = stoch[stoch["method"] == "hindsight"]
    ours = stoch[stoch["method"] == NAME]
    assert len(ours) == len(hind) > 0  # every test day of every case of the stage
    assert (work / f"results/figures/gap_heatmap_{NAME}.png").exists()


def test_evaluate_agrees_with_the_pipeline_to_the_cent(custom_run, tmp_path):
    work, _ = custom_run
    profit = pd.read_csv(work / "results/tables/profit.csv")
    gaps = pd.read_csv(work / "results/tables/gaps.csv")
    stoch = pd.read_csv(work / "results/tables/stochastic.csv")
    case = sorted(set(stoch["case"]))[0]
    cli = [sys.executable, "-m", "deepdispatch.cli", "evaluate", f"results/instances/{case}.json",
           "--policy", SPEC, "--opt", f"results/plans/opt/{case}.csv", "--name", NAME]
    res = subprocess.run([*cli, "--out", str(tmp_path / "plan.csv")], capture_output=True,
                         text=True, env=_env(), cwd=work, timeout=300)
    assert res.returncode == 0, res.stderr
    row = profit[(profit["method"] == NAME) & (profit["case"] == case)].iloc[0]
    gap = gaps[(gaps["method"] == NAME) & (gaps["case"] == case)].iloc[0]
    assert f"profit ${row['profit']:,.2f};" in res.stdout
    assert f"gap {gap['gap_percent_mean']:.4f}%" in res.stdout
    rows_csv = tmp_path / "rows.csv"
    res = subprocess.run([*cli, "--days", f"results/scenarios/test/{case}.csv",
                          "--rows", str(rows_csv), "--out", str(tmp_path / "days.csv")],
                         capture_output=True, text=True, env=_env(), cwd=work, timeout=300)
    assert res.returncode == 0, res.stderr
    stage = stoch[(stoch["method"] == NAME) & (stoch["case"] == case)].sort_values("scenario")
    mine = pd.read_csv(rows_csv).sort_values("scenario")
    assert mine["scenario"].tolist() == stage["scenario"].tolist()
    assert (mine["profit"].round(2).to_numpy() == stage["profit"].round(2).to_numpy()).all()
    summary = pd.read_csv(work / "results/tables/stochastic_summary.csv")
    pct = summary[(summary["method"] == NAME)
                  & (summary["case"] == case)]["pct_hindsight_mean"].iloc[0]
    assert f"{pct:.2f}% of hindsight" in res.stdout
