"""The scale stage: the rolling horizon, the optimiser's MIP start and bound, the
scale table, and the `scale` target end to end on a small full-day case."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import yaml

from deepdispatch.baselines import run_baseline
from deepdispatch.config import (
    ConfigError,
    load_config,
    optimizer_options,
    optimizer_seconds,
    parse_case,
)
from deepdispatch.dynamics import simulate
from deepdispatch.optimize import solve
from deepdispatch.optimize.flow import solve_flow
from deepdispatch.optimize.graph import WAIT_ARC
from deepdispatch.optimize.resolve import FlowResolver
from deepdispatch.optimize.result import OptimizeError
from deepdispatch.optimize.rolling import rolling_horizon
from deepdispatch.report.scale import (
    SCALE_COLUMNS,
    largest_within,
    scale_markdown,
    scale_readme_block,
    scale_summary,
    scale_table,
)
from deepdispatch.synthetic import synthetic_instance
from tests.conftest import REPO, run_snakemake


@pytest.fixture(scope="module")
def day():
    """A small full-day-like case: M = 4, N = 6, T = 10 (more steps than a block)."""
    return synthetic_instance(4, 6, 10, seed=2, range_miles=40.0, pads=3)


@pytest.fixture(scope="module")
def opt(day):
    res = solve(day)
    assert res.optimal
    return res


# --------------------------------------------------------------------------- rolling horizon
def test_rolling_horizon_with_a_window_of_the_whole_day_is_the_exact_optimum(day, opt):
    rh = rolling_horizon(day, window=day.T, commit=day.T)
    assert rh.status == "optimal" and len(rh.window_seconds) == 1
    assert rh.profit == pytest.approx(opt.objective, abs=0.01)
    assert rh.objective == pytest.approx(rh.profit, abs=0.01)


@pytest.mark.parametrize("window, commit", [(4, 2), (3, 1), (5, 5), (2, 1)])
def test_short_windows_give_plans_that_replay_and_never_beat_the_optimum(day, opt, window, commit):
    rh = rolling_horizon(day, window=window, commit=commit)
    assert len(rh.window_seconds) == -(-day.T // commit)
    again = simulate(day, rh.placement, rh.actions)
    assert again.total_profit == pytest.approx(rh.profit, abs=1e-9)
    assert rh.profit <= opt.objective + 0.01
    assert rh.profit == pytest.approx(rh.objective, abs=0.01)  # the exact graph: the model's value


def test_rolling_horizon_on_a_tiny_case_is_deterministic_and_refuses_bad_options(day):
    a = rolling_horizon(day, window=3, commit=2)
    b = rolling_horizon(day, window=3, commit=2)
    assert np.array_equal(a.actions, b.actions) and np.array_equal(a.placement, b.placement)
    with pytest.raises(OptimizeError, match="1 <= commit <= window"):
        rolling_horizon(day, window=2, commit=3)
    with pytest.raises(OptimizeError, match="rounding 'up'"):
        rolling_horizon(day, window=2, commit=1, energy_step_kwh=5.0, rounding="down")


def test_a_window_leaves_the_aircraft_waiting_after_it(day):
    r = FlowResolver(day)
    g = r.graph
    sol = r.solve(0, np.zeros(g.n_arcs, dtype=np.int64), day.demand[0], horizon=3,
                  choose_placement=True)
    after = g.arc_t >= 3
    assert sol.flow[after & (g.arc_kind != WAIT_ARC)].sum() == 0
    assert sol.flow[(g.arc_t == 0)].sum() == day.N  # the placement was chosen: N aircraft move
    with pytest.raises(ValueError, match="choose_placement needs t = 0"):
        r.solve(1, np.zeros(g.n_arcs, dtype=np.int64), day.demand[1], choose_placement=True)


# --------------------------------------------------------------------------- optimiser and bound
def test_a_rolling_start_is_never_lost_and_a_bad_start_is_refused(day, opt):
    rh = rolling_horizon(day, window=3, commit=2)
    res = solve(day, start=rh.flow, time_limit_s=30)
    assert res.stats["start"] == "flow" \
        and res.stats["start_objective"] == pytest.approx(rh.objective)
    assert res.replay_profit >= rh.profit - 0.01
    assert res.objective == pytest.approx(opt.objective, abs=0.01)
    with pytest.raises(OptimizeError, match="one per arc of this graph"):
        solve(day, start=rh.flow[:-1])


def test_the_bound_of_an_early_stop_is_above_every_plan(day):
    """A solve stopped at a 30% gap still certifies a bound >= every method's replayed profit."""
    early = solve_flow(day, mip_rel_gap=0.3, start="wait")
    plans = [early.replay_profit, rolling_horizon(day, window=3, commit=1).profit,
             run_baseline(day, "greedy", early.placement).total_profit]
    plans += [run_baseline(day, "random", early.placement, seed=s).total_profit for s in range(3)]
    plans.append(solve(day).objective)
    assert np.isfinite(early.bound)
    assert all(p <= early.bound + 0.01 for p in plans)


# --------------------------------------------------------------------------- config
def test_scale_options_for_day_cases_only():
    cfg = load_config(REPO / "config/config.yaml")
    study = optimizer_options(cfg, "M4_N5_HDB")
    assert study["rolling_start"] is None \
        and study["time_limit_s"] == cfg["optimize"]["time_limit_s"]
    scale = optimizer_options(cfg, "M8_N50_DAY")
    assert scale["time_limit_s"] == cfg["scale"]["optimize"]["time_limit_s"]
    assert scale["rolling_start"] == cfg["scale"]["rolling"]
    r = cfg["scale"]["rolling"]
    assert optimizer_seconds(scale, T=36) \
        == scale["time_limit_s"] + -(-36 // r["commit"]) * r["time_limit_s"]


def test_a_commit_longer_than_the_window_is_refused(tmp_path):
    over = tmp_path / "over.yaml"
    over.write_text(yaml.safe_dump({"scale": {"rolling": {"window": 4, "commit": 6,
                                                          "time_limit_s": 5}}}))
    with pytest.raises(ConfigError,
                       match=r"key 'scale.rolling.commit': 6 steps exceed the window of 4"):
        load_config(REPO / "config/config.yaml", over)


# --------------------------------------------------------------------------- table
def _rows():
    def row(case, method, profit, seed=None, bound=np.nan, **t):
        c = parse_case(case)
        return {"case": case, "M": c.M, "N": c.N, "block": c.block, "method": method, "seed": seed,
                "profit": profit, "train_seconds": t.get("train"), "solve_seconds": t.get("solve"),
                "status": "ok", "bound": bound, "build_seconds": t.get("build")}
    return pd.DataFrame([
        row("M5_N20_DAY", "opt", 100.0, bound=100.0, solve=3.0, build=1.0),
        row("M5_N20_DAY", "greedy", 60.0, solve=0.5),
        row("M5_N20_DAY", "ma_dqn", 90.0, seed=0, train=200.0),
        row("M8_N50_DAY", "opt", 180.0, bound=200.0, solve=120.0, build=2.0),
        row("M8_N50_DAY", "rolling", 190.0, solve=30.0),
        row("M8_N50_DAY", "ma_dqn", 150.0, seed=0, train=700.0),
    ])


def test_scale_table_scores_every_run_against_its_case_bound():
    t = scale_table(_rows(), {"M5_N20_DAY": 36, "M8_N50_DAY": 36},
                    ["opt", "rolling", "greedy", "ma_dqn"])
    assert list(t.columns) == SCALE_COLUMNS
    assert t["method"].tolist() == ["opt", "greedy", "ma_dqn", "opt", "rolling", "ma_dqn"]
    assert t["compute_seconds"].tolist() == [4.0, 0.5, 200.0, 122.0, 30.0, 700.0]
    assert t["bound"].notna().tolist() == [True, False, False, True, False, False]
    s = scale_summary(t).set_index("case")
    assert s.loc["M5_N20_DAY", "bracket_pct"] == 0.0 and s.loc["M5_N20_DAY", "best_method"] == "opt"
    assert s.loc["M8_N50_DAY", "bracket_pct"] == pytest.approx(5.0)  # (200 - 190) / 200
    assert s.loc["M8_N50_DAY", "best_method"] == "rolling"
    assert largest_within(t) == {"opt": "M8_N50_DAY", "greedy": "M5_N20_DAY",
                                 "ma_dqn": "M5_N20_DAY", "rolling": "M8_N50_DAY"}
    extra = [{"input": "commute flows", "counties": ["06041", "06055"], "method": "gravity model"}]
    md = scale_markdown(t, extra)
    assert "| M8_N50_DAY | 8 | 50 | 36 | 200.0 | 190.0 | rolling | 5.0 |" in md
    assert "- EXTRAPOLATION commute flows of 06041, 06055: gravity model" in md
    block = scale_readme_block(t)
    # columns in the registry's order: opt, rolling, ma_dqn, greedy
    assert "| M8_N50_DAY | 200.00 | 5.0000 | 90.00 (122.0) | 95.00 (30.0) | 75.00 (700.0) | – |" \
        in block
    with pytest.raises(ValueError, match="no optimiser row with a finite bound"):
        scale_table(_rows().iloc[1:], {"M5_N20_DAY": 36, "M8_N50_DAY": 36})


# --------------------------------------------------------------------------- workflow
SMALL_SCALE = {
    "scale": {"cases": ["M6_N8_DAY"], "day": {"start": "06:00", "steps": 8},
              "optimize": {"time_limit_s": 20},
              "rolling": {"window": 4, "commit": 2, "time_limit_s": 5}},
    # the dispatcher of docs/extending.md, on the scale cases only
    "custom_methods": {"busiest_route": {"policy": "busiest_route:make", "stages": ["scale"]}},
}


@pytest.mark.slow
def test_the_scale_target_on_a_small_day_case(tmp_path, monkeypatch):
    """M6_N8_DAY, 8 steps: the study's five vertiports and Gnoss Field (modelled flows), with
    the pipeline's scale methods and a user's (docs/examples/busiest_route.py)."""
    monkeypatch.setenv("PYTHONPATH", str(REPO / "docs" / "examples"))
    over = tmp_path / "small_scale.yaml"
    over.write_text(yaml.safe_dump(SMALL_SCALE))
    res = run_snakemake(["--cores", "2", "--configfile", str(REPO / "config/test.yaml"), str(over),
                         "--", "scale"], tmp_path, timeout=900)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    t = pd.read_csv(tmp_path / "results/tables/scale.csv")
    assert list(t.columns) == SCALE_COLUMNS
    assert set(t["case"]) == {"M6_N8_DAY"} and set(t["T"]) == {8} and len(t) == 6
    assert set(t["method"]) == {"opt", "rolling", "greedy", "random", "ma_dqn", "busiest_route"}
    assert not (tmp_path / "results/plans/busiest_route/M3_N5_HDB.csv").exists()  # not on the grid
    bounds = t[t["method"] == "opt"].set_index("case")["bound"]
    assert (t["profit"] <= t["case"].map(bounds) + 0.01).all()
    s = pd.read_csv(tmp_path / "results/tables/scale_summary.csv")
    assert (s["bracket_pct"] >= -1e-9).all()
    for stem in ("scale_pct_of_bound", "scale_compute"):
        for ext in ("png", "pdf"):
            assert (tmp_path / f"results/figures/{stem}.{ext}").stat().st_size > 0
    log = (tmp_path / "results/logs/solve_opt/M6_N8_DAY.log").read_text()
    assert "MIP start from a rolling horizon (window 4, commit 2)" in log
    meta = json.loads((tmp_path / "results/inputs/scale/metadata.json").read_text())
    assert meta["network"] == "scale"
    (flows,) = [e for e in meta["extrapolations"] if e["input"] == "commute flows"]
    # the 7 beyond the study's
    assert len(flows["counties"]) == 7 and "gravity model" in flows["method"]
    (incomes,) = [e for e in meta["extrapolations"]
                  if e["input"].startswith("median household income")]
    assert incomes["counties"] == flows["counties"]  # none of the seven has a SAIPE 2018 row
    assert "county_income_acs_2014_2018.csv (ACS 2014-2018) x 1.07716" in incomes["method"]
    assert any(d.startswith("EXTRAPOLATION commute flows of 06041") for d in meta["deviations"])
    assert "EXTRAPOLATION commute flows of 06041" \
        in (tmp_path / "results/tables/scale.md").read_text()
