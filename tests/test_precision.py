"""Test days for a target precision (Stein's two-stage rule) and the runs extended to them."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest
import yaml

from deepdispatch.config import ConfigError, deep_merge, validate_config
from deepdispatch.optimize import solve
from deepdispatch.stochastic.day_plans import replay_day_plans
from deepdispatch.stochastic.defaults import DEFAULTS
from deepdispatch.stochastic.methods import score_method, score_settings
from deepdispatch.stochastic.paths import run_params
from deepdispatch.stochastic.precision import extend_run, sd_inflation, stein_days
from deepdispatch.stochastic.scenario_files import Scenarios, scenario_instance
from deepdispatch.stochastic.scenarios import DemandModel, possible_test_days, sample_days
from deepdispatch.synthetic import synthetic_instance
from tests.conftest import REPO


@pytest.fixture(scope="module")
def tiny():
    return synthetic_instance(3, 3, 4, seed=3, range_miles=40.0, pads=2)


@pytest.fixture(scope="module")
def opt(tiny):
    res = solve(tiny)
    assert res.optimal
    return res


def _rows(profits: dict[str, list[float]], case: str = "M3_N3_HDB") -> pd.DataFrame:
    """Per-day rows of one case: method -> profits by scenario."""
    out = []
    for m, p in profits.items():
        for s, v in enumerate(p):
            out.append({"case": case, "M": 3, "N": 3, "block": "HDB", "method": m,
                        "seed": 0 if m == "mpc_saa" else None, "scenario": s, "profit": v,
                        "online_seconds": 0.0, "status": "optimal" if m == "hindsight" else "ok"})
    df = pd.DataFrame(out)
    df["seed"] = df["seed"].astype("Int64")
    return df


def test_stein_days_exact_values():
    # ratios 90, 92, 94, 96 %: s = 2.582, t(0.975, 3) = 3.1824; (t s / 1)^2 = 67.52 -> 68 days
    rows = _rows({"hindsight": [100.0] * 4, "greedy": [90.0, 92.0, 94.0, 96.0], "mpc": [99.0] * 4})
    d = stein_days(rows, 1.0, 1000, None)
    assert d["pilot_days"] == 4 and d["days"] == 68 and not d["capped"]
    assert d["methods"]["greedy"]["days_needed"] == 68
    assert d["methods"]["greedy"]["pilot_halfwidth"] == pytest.approx(4.1085205, abs=1e-6)
    assert d["methods"]["mpc"] == {"pilot_halfwidth": 0.0, "days_needed": 0}  # no spread
    assert "hindsight" not in d["methods"]
    assert stein_days(rows, 2.0, 1000, None)["days"] == 17  # (4.1085 / 2)^2 x 4 = 16.9
    capped = stein_days(rows, 1.0, 50, None)
    assert capped["days"] == 50 and capped["capped"]
    assert stein_days(rows, None, 1000, None)["days"] == 4  # no target: the pilot's days
    assert stein_days(rows, 10.0, 1000, None)["days"] == 4  # the pilot is enough: never fewer days
    assert d["assurance"] is None


def test_stein_days_with_the_upper_confidence_limit_of_s():
    rows = _rows({"hindsight": [100.0] * 4, "greedy": [90.0, 92.0, 94.0, 96.0], "mpc": [99.0] * 4})
    # chi2(0.1, 3) = 0.584374: 67.52 x 3 / 0.584374 = 346.6 -> 347 days
    assert sd_inflation(4, 0.9) == pytest.approx(3 / 0.5843744, rel=1e-6)
    d = stein_days(rows, 1.0, 1000, assurance=0.9)
    assert d["days"] == 347 and d["assurance"] == 0.9
    assert d["methods"]["mpc"]["days_needed"] == 0
    # the default's factor at 100 days
    assert sd_inflation(100, 0.9) == pytest.approx(1.2155, abs=1e-4)
    assert sd_inflation(4, None) == 1.0
    # the higher the assurance, the more days; never fewer than Stein's rule with s as is
    n = [stein_days(rows, 1.0, 10_000, assurance=a)["days"] for a in (None, 0.5, 0.8, 0.9, 0.99)]
    assert n == sorted(n) and n[0] == 68
    for bad in (0.0, 1.0, 1.5):
        with pytest.raises(ValueError, match="assurance must be in"):
            stein_days(rows, 1.0, 1000, assurance=bad)


def test_stein_days_scales_for_days_with_no_hindsight_profit():
    # 3 of 4 days have a positive hindsight: ratios 95, 99, 97 -> 75 such days, 100 in all
    rows = _rows({"hindsight": [100.0, 100.0, 0.0, 100.0], "greedy": [95.0, 99.0, 0.0, 97.0]})
    d = stein_days(rows, 1.0, 1000, None)
    assert d["methods"]["greedy"]["days_needed"] == 100 and d["days"] == 100
    one = _rows({"hindsight": [100.0, 0.0], "greedy": [90.0, 0.0]})  # one ratio: no interval
    assert stein_days(one, 1.0, 40, None)["days"] == 40


def test_stein_days_refuses_bad_input():
    rows = _rows({"hindsight": [100.0] * 4, "greedy": [90.0, 92.0, 94.0, 96.0]})
    with pytest.raises(ValueError, match="max_days 3 is below the pilot's 4 days"):
        stein_days(rows, 1.0, 3, None)
    with pytest.raises(ValueError, match="halfwidth must be > 0"):
        stein_days(rows, 0.0, 100, None)
    with pytest.raises(ValueError, match="rows of one case"):
        stein_days(pd.concat([rows, rows.assign(case="M4_N5_HDB")]), 1.0, 100, None)
    with pytest.raises(ValueError, match="no hindsight rows"):
        stein_days(rows[rows["method"] != "hindsight"], 1.0, 100, None)


def test_score_method_numbers_days_from_first(tiny, opt, tmp_path):
    days = sample_days(tiny, DemandModel(), seed=7, n=3)
    out = tmp_path / "g.csv"
    rows = score_method("greedy", tiny, Scenarios(days), opt.placement, out, first=5)
    assert rows["scenario"].tolist() == [5, 6, 7]
    assert sorted(set(pd.read_csv(out)["scenario"])) == [5, 6, 7]
    reps = replay_day_plans(out, [scenario_instance(tiny, d, s) for s, d in enumerate(days)],
                            first=5)
    assert sorted(reps) == [5, 6, 7] and all(r.ok for r in reps.values())


@pytest.mark.parametrize("method", ["hindsight", "opt_plan", "greedy"])
def test_extend_run_equals_a_run_on_every_day(tiny, opt, tmp_path, method):
    """The pilot's 2 days, then days 2..4: the same plans and profits as one run on all 5."""
    test = Scenarios(sample_days(tiny, DemandModel(), seed=7, n=5))
    pilot = Scenarios(test.demand[:2])
    kw = {"opt_actions": opt.actions}
    pilot_rows = score_method(method, tiny, pilot, opt.placement, tmp_path / "pilot.csv", **kw)
    rows = extend_run(method, tiny, test, pilot, pilot_plan=tmp_path / "pilot.csv",
                      pilot_rows=pilot_rows, placement=opt.placement, out_plan=tmp_path / "all.csv",
                      **kw)
    whole = score_method(method, tiny, test, opt.placement, tmp_path / "whole.csv", **kw)
    assert rows["scenario"].tolist() == list(range(5))
    assert rows["profit"].to_numpy() == pytest.approx(whole["profit"].to_numpy(), abs=1e-6)
    a, b = pd.read_csv(tmp_path / "all.csv"), pd.read_csv(tmp_path / "whole.csv")
    assert a.drop(columns=["scenario"]).shape == b.drop(columns=["scenario"]).shape
    assert (a["scenario"] == b["scenario"]).all()
    if method != "hindsight":  # an optimum may be tied; the others are deterministic per day
        assert (a["action"] == b["action"]).all()
    assert not (tmp_path / "all.more.csv").exists()
    # no days to add: the pilot's plan and rows as they are
    same = extend_run(method, tiny, pilot, pilot, pilot_plan=tmp_path / "pilot.csv",
                      pilot_rows=pilot_rows, placement=opt.placement,
                      out_plan=tmp_path / "same.csv", **kw)
    assert (tmp_path / "same.csv").read_text() == (tmp_path / "pilot.csv").read_text()
    assert same["profit"].tolist() == pilot_rows["profit"].tolist()


def test_extend_run_checks_the_pilot_is_the_start_of_the_test_days(tiny, opt, tmp_path):
    test = Scenarios(sample_days(tiny, DemandModel(), seed=7, n=4))
    other = Scenarios(sample_days(tiny, DemandModel(), seed=8, n=2))
    rows = score_method("greedy", tiny, other, opt.placement, tmp_path / "p.csv")
    with pytest.raises(ValueError, match="first 2 days are not the pilot's"):
        extend_run("greedy", tiny, test, other, pilot_plan=tmp_path / "p.csv", pilot_rows=rows,
                   placement=opt.placement, out_plan=tmp_path / "o.csv")
    pilot = Scenarios(test.demand[:2])
    rows = score_method("greedy", tiny, pilot, opt.placement, tmp_path / "p.csv")
    with pytest.raises(ValueError, match=r"pilot rows cover scenarios \[0\]"):
        extend_run("greedy", tiny, test, pilot, pilot_plan=tmp_path / "p.csv",
                   pilot_rows=rows.iloc[:1], placement=opt.placement, out_plan=tmp_path / "o.csv")


def test_mpc_saa_futures_avoid_every_possible_test_day(tiny):
    stoch = copy.deepcopy(DEFAULTS)
    stoch["precision"]["max_days"] = 40
    r = run_params(stoch, "mpc_saa/seed0", "M4_N10_MDB")
    assert r["exclude_test_days"] == 40
    settings = score_settings(r, tiny)
    assert np.array_equal(settings["exclude"], possible_test_days(tiny, DemandModel(), 0, 40))
    assert np.array_equal(settings["exclude"][:3], sample_days(tiny, DemandModel(), 0, 3))
    # sweep
    assert "exclude_test_days" not in run_params(stoch, "mpc_saa/seed0", "M4_N10_MDB", "nb_k2")
    assert "exclude" not in score_settings(run_params(stoch, "mpc", "M4_N10_MDB"), tiny)


def test_config_precision_defaults_and_validation():
    cfg = yaml.safe_load((REPO / "config/config.yaml").read_text())
    assert cfg["stochastic"]["precision"] == DEFAULTS["precision"] \
        == {"halfwidth": 1.0, "assurance": 0.9, "max_days": 1000}
    bad = deep_merge(copy.deepcopy(cfg),
                     {"stochastic": {"test_days": 50, "precision": {"max_days": 20}}})
    with pytest.raises(ConfigError,
                       match=r"stochastic.precision.max_days': 20 days are fewer than .* 50"):
        validate_config(bad)
    with pytest.raises(ConfigError, match="halfwidth"):
        validate_config(deep_merge(copy.deepcopy(cfg),
                                   {"stochastic": {"precision": {"halfwidth": -1}}}))
    for bad in (0, 1, 1.2):
        with pytest.raises(ConfigError, match="assurance"):
            validate_config(deep_merge(copy.deepcopy(cfg),
                                       {"stochastic": {"precision": {"assurance": bad}}}))
    validate_config(deep_merge(copy.deepcopy(cfg),
                               {"stochastic": {"precision": {"assurance": None}}}))
