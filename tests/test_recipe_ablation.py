"""The recipe ablation: variants over the paper profile, its config, its rows and summary."""

from __future__ import annotations

import copy
import json

import numpy as np
import pandas as pd
import pytest
import yaml

from deepdispatch.agents.ablation import EVALUATION, variant_hyper, variant_table
from deepdispatch.agents.common import FINAL_PLAN_FILE
from deepdispatch.agents.profiles import PROFILES, resolve_hyper
from deepdispatch.baselines import run_baseline
from deepdispatch.config import ConfigError, cases, load_config, parse_case, validate_config
from deepdispatch.evaluate import load_study, mean_ci
from deepdispatch.plans import write_plan
from deepdispatch.report.ablation import (
    PROGRESS_COLUMNS,
    ROW_COLUMNS,
    ablation_rows,
    ablation_summary,
    ablation_table,
    progress_summary,
    progress_table,
    readme_block,
    smallest_change,
    training_progress,
)
from deepdispatch.synthetic import synthetic_instance
from tests.conftest import REPO, run_snakemake
from tests.test_workflow import _planned_jobs

PAPER = PROFILES["paper"]["ma_dqn"]


@pytest.fixture(scope="module")
def config():
    return load_config(REPO / "config/config.yaml")


def test_a_variant_is_the_recipe_with_its_changes_and_every_episode_evaluated():
    recipe = variant_hyper(PAPER, {})
    assert recipe.keep_best and recipe.eval_every_episodes == 1
    # apart from the evaluation, the recipe itself
    assert {k: v for k, v in vars(recipe).items() if k not in EVALUATION} == \
        {k: v for k, v in vars(PAPER).items() if k not in EVALUATION}
    dollar = variant_hyper(PAPER, {"reward": "dollar", "learning_starts": 100})
    assert (dollar.reward, dollar.learning_starts) == ("dollar", 100)
    assert dollar.target_update_interval == PAPER.target_update_interval


@pytest.mark.parametrize("changes, words", [
    ({"keep_best": False}, "set by every ablation run"),
    ({"eval_every_episodes": 5}, "set by every ablation run"),
    ({"rewards": "dollar"}, "unknown ma_dqn hyperparameter"),
    ({"demo_searches": 1, "demo_search_evals": 0, "learning_starts": -1}, "learning_starts"),
])
def test_a_bad_variant_is_refused_by_name(changes, words):
    with pytest.raises(ValueError, match=words) as err:
        variant_hyper(PAPER, changes, "mine")
    assert "'mine'" in str(err.value)


def test_the_recipe_is_the_config_s_paper_profile():
    """A config that shortens the paper profile shortens the ablation's recipe too: the
    ablation's `recipe` runs are ma_dqn_paper's runs, evaluated after every episode."""
    train = {"profile": "improved", "profiles": {"paper": {"ma_dqn": {"episodes": 150}}}}
    table = variant_table(train, [{"name": "recipe", "changes": {}},
                                  {"name": "dollar", "changes": {"reward": "dollar"}}])
    assert list(table) == ["recipe", "dollar"]
    paper = resolve_hyper(train, "ma_dqn", "paper")
    assert table["recipe"].episodes == paper.episodes == 150
    with pytest.raises(ValueError, match="used twice"):
        variant_table(train, [{"name": "a", "changes": {}}, {"name": "a", "changes": {}}])


def test_the_default_ablation_spans_m_n_and_the_blocks(config):
    ab = config["recipe_ablation"]
    parsed = [parse_case(c) for c in ab["cases"]]
    grid = cases(config)
    assert len(parsed) >= 12 and len(ab["seeds"]) >= 3
    assert set(ab["regimes"]) == {"default", "study_regime"}
    for attr in ("M", "N", "block"):
        assert {getattr(c, attr) for c in parsed} == {getattr(c, attr) for c in grid}, attr
    assert [v["name"] for v in ab["variants"]][0] == "recipe"
    assert ab["variants"][0]["changes"] == {}


def test_config_errors_name_the_key(config):
    bad = copy.deepcopy(config)
    bad["recipe_ablation"]["cases"] = ["M3_N5_HDB", "M9_N5_HDB"]
    with pytest.raises(ConfigError, match=r"recipe_ablation.cases\[1\]"):
        validate_config(bad)
    bad = copy.deepcopy(config)
    bad["recipe_ablation"]["variants"].append({"name": "x", "changes": {"gama": 0.9}})
    with pytest.raises(ConfigError, match="recipe_ablation.variants 'x'.*gama"):
        validate_config(bad)
    bad = copy.deepcopy(config)
    bad["recipe_ablation"]["regimes"] = ["ours"]
    with pytest.raises(ConfigError, match="recipe_ablation.regimes"):
        validate_config(bad)


# --- rows and summary on hand-made runs -------------------------------------------------
def _run_dir(tmp_path, name, inst, best, final, hyper_over=None):
    """A run folder as an ablation run leaves it: the best and the final plan (replayed
    trajectories of two baselines) and the hyperparameters.json keys the rows read."""
    d = tmp_path / name
    d.mkdir()
    write_plan(d / "plan.csv", inst, best)
    write_plan(d / FINAL_PLAN_FILE, inst, final)
    hyper = {**vars(variant_hyper(PAPER, {})), "net_arch": list(PAPER.net_arch),
             "profit": best.total_profit, "final_profit": final.total_profit,
             "timesteps_trained": 4500, "best_episode": 120, "train_seconds": 17.0,
             **(hyper_over or {})}
    (d / "hyperparameters.json").write_text(json.dumps(hyper))
    return d


@pytest.fixture()
def runs(tmp_path):
    inst = synthetic_instance(3, 5, seed=4)
    inst_path = tmp_path / "M3_N5_HDB.json"
    inst.to_json(inst_path)
    placement = np.array([1, 1, 2, 2, 3])
    greedy = run_baseline(inst, "greedy", placement=placement)
    rand = run_baseline(inst, "random", seed=3, placement=placement)
    opt = max(greedy.total_profit, rand.total_profit) * 1.25
    opt_row = tmp_path / "opt.csv"
    pd.DataFrame([{"profit": opt}]).to_csv(opt_row, index=False)
    base = {"instance": inst_path, "opt_row": opt_row, "case": "M3_N5_HDB"}
    out = [
        {**base, "variant": "recipe", "regime": "default", "seed": 0,
         "run_dir": _run_dir(tmp_path, "a", inst, greedy, rand)},
        {**base, "variant": "recipe", "regime": "default", "seed": 1,
         "run_dir": _run_dir(tmp_path, "b", inst, greedy, greedy)},
    ]
    return out, inst, opt, greedy, rand


def test_rows_replay_both_plans_and_give_the_gap_as_a_fraction(runs):
    out, inst, opt, greedy, rand = runs
    rows = ablation_rows(out, {"recipe": {}})
    assert list(rows.columns) == ROW_COLUMNS
    assert list(zip(rows["seed"], rows["selection"], strict=True)) == \
        [(0, "final"), (0, "best"), (1, "final"), (1, "best")]
    expected = [rand.total_profit, greedy.total_profit, greedy.total_profit,
                greedy.total_profit]
    assert rows["profit"].to_numpy() == pytest.approx(expected, abs=1e-6)
    assert rows["gap"].to_numpy() == pytest.approx(
        [(opt - p) / opt for p in expected], abs=1e-12)
    assert (rows["reward"] == "paper").all() and (rows["changes"] == "none").all() \
        and (rows["n_changes"] == 0).all()
    assert rows["best_episode"].isna().tolist() == [True, False, True, False]


def _evaluations(run_dir, values):
    pd.DataFrame({"episode": np.arange(1, len(values) + 1), "value": values}).to_csv(
        run_dir / "evaluations.csv", index=False)


def test_progress_reads_the_greedy_gaps_along_the_training(tmp_path):
    opt_row = tmp_path / "opt.csv"
    pd.DataFrame([{"profit": 100.0}]).to_csv(opt_row, index=False)
    runs = []
    # 20 evaluations: tenths of 2; the middle one is evaluations 10-11, the last 19-20
    rising = [10.0 + 4.0 * i for i in range(20)]  # 10 ... 86: still improving at the end
    bumpy = [50.0, 90.0] + [60.0] * 18  # its best plan early, flat after it
    for seed, values in enumerate((rising, bumpy)):
        d = tmp_path / f"run{seed}"
        d.mkdir()
        _evaluations(d, values)
        runs.append({"variant": "recipe", "regime": "default", "case": "M3_N5_HDB",
                     "seed": seed, "run_dir": d, "opt_row": opt_row})
    prog = training_progress(runs)
    assert list(prog.columns) == PROGRESS_COLUMNS
    r = prog.iloc[0]
    assert r["evaluations"] == 20
    assert r["greedy_gap_middle"] == pytest.approx(100 - (46 + 50) / 2)
    assert r["greedy_gap_last"] == pytest.approx(100 - (82 + 86) / 2)
    assert (r["best_gap_half"], r["best_gap_three_quarters"], r["best_gap_end"]) \
        == pytest.approx((100 - 46, 100 - 66, 100 - 86))
    b = prog.iloc[1]
    assert b["greedy_gap_middle"] == b["greedy_gap_last"] == pytest.approx(40.0)
    assert b["best_gap_half"] == b["best_gap_end"] == pytest.approx(10.0)
    summary = progress_summary(prog)
    assert len(summary) == 1 and summary["runs_improving"].iloc[0] == 1
    change = [(82 + 86) / 2 - (46 + 50) / 2, 0.0]
    assert summary["change"].iloc[0] == pytest.approx(-np.mean(change))
    assert (summary["change_low"].iloc[0], summary["change_high"].iloc[0]) \
        == pytest.approx(mean_ci([-c for c in change]))
    table = progress_table(summary).to_markdown()
    assert "1 of 2" in table and "our inputs" in table
    # a run of one evaluation: both tenths are that evaluation
    _evaluations(runs[0]["run_dir"], [30.0])
    one = training_progress(runs[:1]).iloc[0]
    assert one["greedy_gap_middle"] == one["greedy_gap_last"] == one["best_gap_half"] == 70.0
    (runs[0]["run_dir"] / "evaluations.csv").write_text("episode,profit\n1,3\n")
    with pytest.raises(ValueError, match=r"evaluations\.csv: expected a column 'value'"):
        training_progress(runs[:1])


def test_a_plan_that_does_not_replay_to_its_record_fails(runs):
    out, inst, opt, greedy, rand = runs
    hyper_file = out[0]["run_dir"] / "hyperparameters.json"
    hyper = json.loads(hyper_file.read_text())
    hyper["final_profit"] += 1.0
    hyper_file.write_text(json.dumps(hyper))
    with pytest.raises(RuntimeError, match="final_plan.csv: replays to"):
        ablation_rows(out, {"recipe": {}})


def test_a_run_without_keep_best_is_not_an_ablation_run(runs):
    out, *_ = runs
    hyper_file = out[1]["run_dir"] / "hyperparameters.json"
    hyper_file.write_text(json.dumps({**json.loads(hyper_file.read_text()), "keep_best": False}))
    with pytest.raises(ValueError, match="hyperparameters.json.*keep_best"):
        ablation_rows(out, {"recipe": {}})


_CHANGES = {"recipe": ("none", 0), "dollar": ("reward=dollar", 1),
            "arch": ("net_arch=(64, 64)", 1), "two": ("reward=dollar, gamma=1.0", 2)}


def _rows(gaps: dict[tuple[str, str, str], list[float]], cases_=("M3_N5_HDB", "M4_N10_MDB")):
    rows = []
    for (variant, selection, regime), values in gaps.items():
        text, n = _CHANGES[variant]
        for i, g in enumerate(values):
            rows.append({"variant": variant, "selection": selection, "regime": regime,
                         "case": cases_[i % len(cases_)], "seed": i // len(cases_), "gap": g,
                         "changes": text, "n_changes": n})
    return pd.DataFrame(rows)


def test_summary_means_intervals_and_the_study_on_the_same_cases():
    study = load_study(REPO / "resources/study")
    gaps = {("recipe", "final", "default"): [0.10, 0.20, 0.15, 0.05],
            ("recipe", "best", "default"): [0.05, 0.01, 0.02, 0.04],
            ("dollar", "final", "default"): [0.012, 0.006, 0.004, 0.010]}
    s = ablation_summary(_rows(gaps), study)
    assert list(zip(s["variant"], s["selection"], strict=True)) == \
        [("recipe", "final"), ("recipe", "best"), ("dollar", "final")]
    first = s.iloc[0]
    assert first["gap_percent_mean"] == pytest.approx(12.5)
    low, high = mean_ci([10.0, 20.0, 15.0, 5.0])
    assert (first["gap_percent_low"], first["gap_percent_high"]) == pytest.approx((low, high))
    assert first["gap_percent_max"] == pytest.approx(20.0)
    assert s.iloc[1]["changes"] == "keep-best"
    assert list(s["n_changes"]) == [0, 1, 1]  # keep-best counts as one change
    published = pd.read_csv(REPO / "resources/study/gaps.csv", comment="#")
    sel = published[(published["method"] == "ma_dqn")
                    & published["case"].isin(["M3_N5_HDB", "M4_N10_MDB"])]
    assert first["study_cases"] == 2
    assert first["study_gap_percent_mean"] == pytest.approx(sel["gap_percent"].mean())
    # the dollar variant's 0.8% lies inside the study's interval over its two cases
    s_low, s_high = first["study_gap_percent_low"], first["study_gap_percent_high"]
    assert s.iloc[2]["within_study_interval"] == (s_low <= 0.8 <= s_high)
    assert not s.iloc[0]["within_study_interval"]


def test_smallest_change_and_the_readme_block():
    study = load_study(REPO / "resources/study")
    base = _rows({("recipe", "final", "default"): [0.10, 0.20, 0.15, 0.05]})
    s = ablation_summary(base, study)
    assert smallest_change(s) is None
    assert "No variant brings" in readme_block(s, ablation_table(s))
    s_mean = float(s.iloc[0]["study_gap_percent_mean"]) / 100
    both = _rows({("recipe", "final", "default"): [0.10, 0.20, 0.15, 0.05],
                  ("dollar", "best", "default"): [s_mean] * 4,
                  ("dollar", "final", "default"): [s_mean] * 4})
    s = ablation_summary(both, study)
    best = smallest_change(s)
    assert best.name == ("dollar", "final") and best["changes"] == "reward=dollar"
    block = readme_block(s, ablation_table(s))
    assert "Smallest change" in block and "`dollar`" in block
    table = ablation_table(s)
    assert "ours, our inputs" in table.to_markdown()
    # changes are counted, not read off the text: one change whose value holds a comma
    # ranks before two changes
    s = ablation_summary(_rows({("two", "final", "default"): [s_mean] * 4,
                                ("arch", "final", "default"): [s_mean] * 4}), study)
    assert smallest_change(s).name == ("arch", "final")


@pytest.mark.slow
def test_the_target_plans_every_run_of_the_test_config(tmp_path):
    res = run_snakemake(["recipe_ablation", "-n", "--quiet", "rules", "--configfile",
                         str(REPO / "config/test.yaml")], tmp_path, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    jobs = _planned_jobs(out)
    test_cfg = yaml.safe_load((REPO / "config/test.yaml").read_text())["recipe_ablation"]
    default = load_config(REPO / "config/config.yaml")["recipe_ablation"]
    n = (len(default["variants"]) * len(default["regimes"]) * len(test_cfg["cases"])
         * len(test_cfg["seeds"]))
    assert jobs["ablation_train"] == n
    assert jobs["ablation_table"] == jobs["recipe_ablation"] == 1
    assert jobs["calibrate_study_regime"] == 1  # the study regime's instances need its fit
