"""End to end: the whole workflow on config/test.yaml in a temporary directory.

The run is the session's reference run (``tests/conftest.py``: ``reference_run``), which
``tests/test_infra.py`` compares its SLURM, interrupted and repeated runs against.
"""

from __future__ import annotations

import json

import pandas as pd
import pytest

from deepdispatch.config import cases, load_config
from deepdispatch.instance import load_instance
from deepdispatch.plans import read_plan, replay_plan
from tests.conftest import REPO, run_snakemake

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("reference_run")]  # tests/conftest.py

TEST_CONFIG = str(REPO / "config/test.yaml")


@pytest.fixture(scope="module")
def run_dir(reference_run):
    return reference_run


@pytest.fixture(scope="module")
def cfg():
    return load_config(REPO / "config/config.yaml", REPO / "config/test.yaml")


def test_instances_exist_and_load(run_dir, cfg):
    for c in cases(cfg):
        inst = load_instance(run_dir / f"results/instances/{c.id}.json")
        assert (inst.M, inst.N, inst.block) == (c.M, c.N, c.block)


def test_every_plan_replays_to_the_cent(run_dir):
    plans = sorted((run_dir / "results/plans").rglob("*.csv"))
    methods = {p.relative_to(run_dir / "results/plans").parts[0] for p in plans}
    assert {"opt", "greedy", "random", "ma_dqn", "sa_dqn", "ma_dqn_rollout", "sa_dqn_rollout",
            "ma_dqn_paper", "sa_dqn_paper"} <= methods, methods
    for p in plans:
        inst = load_instance(run_dir / f"results/instances/{p.stem}.json")
        rep = replay_plan(inst, read_plan(p, inst))
        assert rep.ok, (p, rep.summary())


def test_profit_table_has_every_method(run_dir, cfg):
    df = pd.read_csv(run_dir / "results/tables/profit.csv")
    ids = {c.id for c in cases(cfg)}
    assert set(df["case"]) == ids
    assert {"opt", "greedy", "random", "ma_dqn", "sa_dqn", "ma_dqn_paper", "sa_dqn_paper"} \
        <= set(df["method"])
    # the study's recipe trains with the paper profile, ours with the configured one
    assert set(df[df.method.str.endswith("_paper")]["profile"]) == {"paper"}
    assert set(df[df.method.isin(["ma_dqn", "sa_dqn"])]["profile"]) == {cfg["train"]["profile"]}
    opt = df[df.method == "opt"].set_index("case")["profit"]
    # nothing beats the proven optimum (to the cent)
    for _, row in df.iterrows():
        assert row["profit"] <= opt[row["case"]] + 0.01, row.to_dict()
    assert (df[df.method == "opt"]["status"] == "optimal").all()
    # a rollout plan never earns less than the greedy plan of the network it starts from
    for m in ("ma_dqn", "sa_dqn"):
        greedy = df[df.method == m].set_index(["case", "seed"])["profit"]
        ro = df[df.method == f"{m}_rollout"].set_index(["case", "seed"])
        assert len(ro) == len(greedy)
        assert (ro["greedy_profit"] - greedy).abs().max() < 1e-6
        assert (ro["profit"] >= greedy - 1e-6).all()
        # ... and the local search after the rollout never loses what the rollout found
        assert (ro["profit"] >= ro["rollout_profit"] - 1e-6).all()
        assert (ro["rollout_profit"] >= greedy - 1e-6).all()


def test_rerun_has_nothing_to_do(run_dir):
    res = run_snakemake(["-n", "--configfile", TEST_CONFIG], run_dir, timeout=300)
    assert res.returncode == 0
    assert "Nothing to be done" in res.stdout + res.stderr, (res.stdout + res.stderr)[-2000:]


def test_report_renders_every_figure_and_table(run_dir, reference_report):
    # reference_report: `snakemake --report run_dir/report.html` (it must succeed)
    out = reference_report
    html = out.read_text(errors="replace")
    figures = sorted((run_dir / "results/figures").glob("*.png"))
    assert figures, "no figures were produced"
    for f in figures:
        assert f.name in html, f"{f.name} missing from the report"
    meta = json.dumps(sorted(p.name for p in figures))
    assert len(html) > 10_000, meta
