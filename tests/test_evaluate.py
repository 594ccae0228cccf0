"""Evaluation: gap math, seeds statistics, the study's layout, the transcribed study figures,
and the plan replay check."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from deepdispatch.evaluate import (
    failed_replays,
    gap_summary,
    gap_table,
    load_study,
    mean_ci,
    replay_check,
    run_gaps,
    run_stats,
    sort_cases,
    study_layout,
    study_values,
)
from deepdispatch.registry import block_rank
from tests.conftest import REPO

FIXTURES = Path(__file__).parent / "fixtures" / "report"


@pytest.fixture
def profit() -> pd.DataFrame:
    return pd.read_csv(FIXTURES / "profit_small.csv")


@pytest.fixture(scope="module")
def study():
    return load_study(REPO / "resources/study")


def test_gap_per_seed_then_mean_and_std(profit):
    g = gap_table(profit).set_index(["case", "method"])
    r = g.loc[("M3_N5_HDB", "ma_dqn")]
    # seeds: (1000 - 990) / 1000 = 1 %, (1000 - 970) / 1000 = 3 %
    assert r["n_runs"] == 2
    assert r["opt_profit"] == 1000.0
    assert r["gap_percent_mean"] == pytest.approx(2.0, abs=1e-12)
    assert r["gap_percent_std"] == pytest.approx(math.sqrt(2.0), abs=1e-12)
    assert r["profit_mean"] == pytest.approx(980.0)
    assert g.loc[("M3_N5_MDB", "ma_dqn"), "gap_percent_mean"] == pytest.approx(2.5)
    assert g.loc[("M3_N5_MDB", "greedy"), "gap_percent_mean"] == pytest.approx(25.0)
    # a single run has no standard deviation
    assert math.isnan(g.loc[("M3_N5_HDB", "greedy"), "gap_percent_std"])
    assert g.loc[("M3_N5_HDB", "ma_dqn"), "opt_status"] == "optimal"
    assert "opt" not in set(g.index.get_level_values("method"))


def test_gap_undefined_for_a_non_positive_optimum(profit):
    g = gap_table(profit).set_index(["case", "method"])
    assert math.isnan(g.loc[("M4_N5_HDB", "ma_dqn"), "gap_percent_mean"])


def test_gap_table_drops_cases_without_optimum(profit):
    g = gap_table(profit[profit["case"] != "M3_N10_HDB"].pipe(
        lambda d: d[~((d["case"] == "M3_N5_HDB") & (d["method"] == "opt"))]))
    assert set(g["case"]) == {"M3_N5_MDB", "M4_N5_HDB"}


def test_gap_table_rejects_two_optima_for_a_case(profit):
    dup = pd.concat([profit, profit[profit["method"] == "opt"].head(1)])
    with pytest.raises(ValueError, match="more than one 'opt' row"):
        gap_table(dup)


def test_gap_summary_mean_max_min(profit, study):
    s = gap_summary(gap_table(profit), study).set_index("method")
    ma = s.loc["ma_dqn"]
    assert ma["cases"] == 3  # M4_N5_HDB has no defined gap
    assert ma["gap_percent_mean"] == pytest.approx((2.0 + 2.5 + 1.5) / 3)
    assert ma["gap_percent_max"] == pytest.approx(2.5)
    assert ma["case_max"] == "M3_N5_MDB"
    assert ma["gap_percent_min"] == pytest.approx(1.5)
    assert ma["case_min"] == "M3_N10_HDB"
    # the study's published summary sits beside ours
    assert ma["study_gap_percent_mean"] == 1.75
    assert ma["study_gap_percent_max"] == 4.05
    assert s.loc["greedy", "gap_percent_mean"] == pytest.approx(20.0)
    assert list(s.index) == ["ma_dqn", "greedy"]


def test_run_gaps_and_the_worst_seed(profit):
    r = run_gaps(profit)
    ma = r[(r["method"] == "ma_dqn") & (r["case"] == "M3_N5_MDB")].set_index("seed")
    assert ma.loc[0, "gap_percent"] == pytest.approx(0.0) \
        and ma.loc[1, "gap_percent"] == pytest.approx(5.0)
    assert len(r) == len(profit) - (profit["method"] == "opt").sum()
    g = gap_table(profit).set_index(["case", "method"])
    assert g.loc[("M3_N5_MDB", "ma_dqn"), "gap_percent_max"] == pytest.approx(5.0)


def test_mean_ci_is_a_seeded_percentile_bootstrap():
    rng = np.random.default_rng(1)
    x = rng.normal(2.0, 1.0, size=200)
    lo, hi = mean_ci(x)
    assert lo < x.mean() < hi and hi - lo == pytest.approx(2 * 1.96 / np.sqrt(200), rel=0.25)
    assert mean_ci(x) == (lo, hi)  # deterministic
    assert mean_ci([3.0, 3.0, 3.0]) == (3.0, 3.0) and mean_ci([1.5]) == (1.5, 1.5)
    assert all(math.isnan(v) for v in mean_ci([]))


def test_gap_summary_over_runs(profit, study):
    s = gap_summary(gap_table(profit), study, runs=run_gaps(profit)).set_index("method")
    ma = s.loc["ma_dqn"]
    assert ma["runs"] == 6 and ma["seeds"] == "2"  # M4_N5_HDB's gaps are undefined
    assert ma["gap_percent_run_max"] == pytest.approx(5.0)
    assert ma["case_run_max"] == "M3_N5_MDB" and ma["seed_run_max"] == 1
    assert ma["gap_percent_ci_low"] < ma["gap_percent_mean"] < ma["gap_percent_ci_high"]
    assert ma["gap_percent_seed_std"] \
        == pytest.approx(np.mean([math.sqrt(2), math.sqrt(12.5), math.sqrt(0.5)]))
    assert math.isnan(s.loc["greedy", "gap_percent_seed_std"])
    paper = profit[profit["method"] == "ma_dqn"].assign(method="ma_dqn_paper")
    both = pd.concat([profit, paper], ignore_index=True)
    s = gap_summary(gap_table(both), study).set_index("method")
    assert s.loc["ma_dqn_paper", "study_gap_percent_mean"] == 1.75  # the study's own MA-DQN figure


def test_run_stats_mean_std_and_times(profit):
    st = run_stats(profit).set_index(["case", "method"])
    r = st.loc[("M3_N5_MDB", "ma_dqn")]
    assert r["profit_mean"] == pytest.approx(1950.0)
    assert r["profit_std"] == pytest.approx(np.std([2000.0, 1900.0], ddof=1))
    assert r["train_seconds_mean"] == pytest.approx(50.0)
    assert st.loc[("M3_N10_HDB", "opt"), "solve_seconds_mean"] == pytest.approx(8.0)


def test_sort_cases_uses_study_block_order():
    df = pd.DataFrame({"M": [3, 3, 3, 3], "N": [5, 5, 5, 5], "block": ["LDB", "XYZ", "HDB", "MDB"]})
    assert list(sort_cases(df)["block"]) == ["HDB", "MDB", "LDB", "XYZ"]
    assert block_rank("HDB") < block_rank("LDB") < block_rank("ABC")


def test_study_layout_rows_columns_and_study_beside(profit, study):
    st = run_stats(profit)
    ours = st[st["method"] == "ma_dqn"]
    wide = study_layout(ours, "profit_mean", study_values(study, "profit", "ma_dqn"),
                        std="profit_std")
    assert list(wide.index) == [(3, "HDB"), (3, "MDB"), (4, "HDB")]
    assert list(wide.columns) == [(5, "ours"), (5, "ours_std"), (5, "study"),
                                  (10, "ours"), (10, "ours_std"), (10, "study")]
    assert wide.loc[(3, "HDB"), (5, "ours")] == pytest.approx(980.0)
    assert wide.loc[(3, "HDB"), (5, "study")] == 7349.58
    assert wide.loc[(4, "HDB"), (5, "study")] == 9237.95
    # a cell we did not run stays empty on both sides, even where the study has a value
    assert math.isnan(wide.loc[(3, "MDB"), (10, "ours")])
    assert math.isnan(wide.loc[(3, "MDB"), (10, "study")])


def test_study_layout_without_study_values(profit):
    st = run_stats(profit)
    wide = study_layout(st[st["method"] == "greedy"], "profit_mean")
    assert {q for _, q in wide.columns} == {"ours"}


def test_study_figures_are_complete_and_consistent(study):
    p, g = study.profits, study.gaps
    assert len(p[p.method == "opt"]) == 36 and len(p[p.method == "ma_dqn"]) == 36
    assert set(p[p.method == "sa_dqn"]["case"]) == {"M3_N5_HDB", "M3_N5_MDB", "M3_N5_LDB"}
    assert len(g[g.method == "ma_dqn"]) == 36 and len(g[g.method == "sa_dqn"]) == 3
    assert p["case"].str.fullmatch(r"M\d+_N\d+_[A-Z]+").all()
    # the published gaps agree with the published profits to their rounding
    wide = p.pivot_table(index="case", columns="method", values="profit_usd")
    pub = g.pivot_table(index="case", columns="method", values="gap_percent")
    for m in ("ma_dqn", "sa_dqn"):
        calc = ((wide["opt"] - wide[m]) / wide["opt"] * 100).dropna()
        assert (calc - pub[m].reindex(calc.index)).abs().max() < 0.01
    ma = g[g.method == "ma_dqn"]["gap_percent"]
    s = study.meta["gap_summary"]["ma_dqn"]
    assert (ma.min(), ma.max()) == (s["min_percent"], s["max_percent"])
    assert round(ma.mean(), 2) == s["mean_percent"]
    assert "2312.10809" in study.citation


# --- replay check -----------------------------------------------------------------
@pytest.fixture
def fake_runs(tmp_path):
    from tests.fixtures.report.fake_results import write_fake_results

    write_fake_results(tmp_path, ["M3_N5_HDB"], seeds=[0], methods=["opt", "greedy", "ma_dqn"],
                       input_figures=False)
    runs = []
    for m, sub in (("opt", "opt"), ("greedy", "greedy"), ("ma_dqn", "ma_dqn/seed0")):
        runs.append({"case": "M3_N5_HDB", "method": m, "seed": 0 if m == "ma_dqn" else None,
                     "plan": str(tmp_path / f"results/plans/{sub}/M3_N5_HDB.csv"),
                     "row": str(tmp_path / f"results/rows/{sub}/M3_N5_HDB.csv"),
                     "instance": str(tmp_path / "results/instances/M3_N5_HDB.json")})
    return runs


def test_replay_check_passes_on_consistent_plans(fake_runs):
    check = replay_check(fake_runs)
    assert list(check["method"]) == ["opt", "greedy", "ma_dqn"]
    assert check["ok"].all(), check.to_dict("records")
    assert (check["max_abs_diff"] < 0.01).all()
    assert failed_replays(check) == ""


def test_replay_check_fails_on_a_cent(fake_runs):
    row = Path(fake_runs[1]["row"])
    df = pd.read_csv(row)
    df["profit"] += 0.01  # the row reports one cent more than the plan earns
    df.to_csv(row, index=False)
    check = replay_check(fake_runs)
    assert list(check["ok"]) == [True, False, True]
    msg = failed_replays(check)
    assert "1 of 3 plans" in msg and "greedy" in msg


def test_replay_check_fails_on_a_tampered_plan(fake_runs):
    plan = Path(fake_runs[2]["plan"])
    df = pd.read_csv(plan)
    df.loc[0, "revenue"] += 5.0
    df.loc[0, "profit"] += 5.0
    df.to_csv(plan, index=False)
    check = replay_check(fake_runs)
    assert not check.loc[2, "ok"] and not check.loc[2, "replay_ok"]
