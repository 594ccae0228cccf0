"""The run-benchmark scripts: the per-family summary of benchmark files, the README's main
command, the early-stopping rule read off a run's evaluations, the paired comparison
of the learning methods with mpc, and the copies run at once."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


summarise_run = _load("summarise_run")
bench_default_run = _load("bench_default_run")
bench_early_stop = _load("bench_early_stop")
bench_tuning_grid = _load("bench_tuning_grid")
bench_learn = _load("bench_learn_from_optimiser")
bench_parallel = _load("bench_parallel")
bench_saa = _load("bench_saa_settings")

HEADER = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"


def _bench(root: Path, rel: str, wall: float, cpu: float, rss: str = "100.0") -> None:
    f = root / rel
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_text(HEADER + f"{wall}\t0:00:01\t{rss}\t1\t1\t1\t0\t0\t50\t{cpu}\n")


def test_families_sum_their_jobs(tmp_path):
    _bench(tmp_path, "train_ma_dqn/seed0/M3_N5_HDB.tsv", 10.0, 8.0, "300.5")
    _bench(tmp_path, "train_ma_dqn/seed1/M3_N5_HDB.tsv", 12.0, 9.0)
    _bench(tmp_path, "stochastic_method/mpc/M3_N5_HDB.tsv", 3.0, 2.0)
    _bench(tmp_path, "stochastic_method/ma_dqn/seed0/M3_N5_HDB.tsv", 1.0, 1.0, "-")
    _bench(tmp_path, "stochastic_sweep_method/nb_k2/mpc/M3_N5_HDB.tsv", 2.0, 1.0)
    _bench(tmp_path, "solve_opt/M3_N5_HDB.tsv", 4.0, 4.0)
    table = summarise_run.summarise(summarise_run.read_benchmarks(tmp_path)).set_index("family")
    assert table.loc["train_ma_dqn", "jobs"] == 2
    assert table.loc["train_ma_dqn", "wall_s"] == 22.0 \
        and table.loc["train_ma_dqn", "cpu_s"] == 17.0
    assert table.loc["train_ma_dqn", "max_rss_mb"] == 300.5
    assert table.loc["stochastic_method mpc", "cpu_s"] == 2.0
    assert table.loc["stochastic_method ma_dqn", "jobs"] == 1
    assert table.loc["stochastic_sweep_method mpc", "jobs"] == 1
    assert table.loc["all", "jobs"] == 6 and table.loc["all", "cpu_s"] == 25.0
    assert table.loc["all", "cpu_share_pct"] == 100.0
    assert table.loc["train_ma_dqn", "wall_share_pct"] == pytest.approx(100 * 22 / 32)
    assert list(table.index[:2]) == ["train_ma_dqn", "solve_opt"]  # largest wall time first
    assert "| train_ma_dqn | 2 | 22.0 | 17.0 |" in summarise_run.markdown(table.reset_index())


def test_a_file_that_is_not_a_benchmark_is_named(tmp_path):
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "bad.tsv").write_text("a\tb\n1\t2\n")
    with pytest.raises(ValueError, match=r"bad\.tsv: not a Snakemake benchmark file"):
        summarise_run.read_benchmarks(tmp_path)
    with pytest.raises(ValueError, match="no benchmark files"):
        summarise_run.read_benchmarks(tmp_path / "x" / "empty")


def test_the_benchmark_runs_the_readme_s_main_command():
    command = bench_default_run.main_command(ROOT / "README.md")
    assert command.startswith("python3 -m venv .venv") and command.endswith("snakemake --cores 2")


def test_stop_outcome_is_the_best_before_the_rule_stops():
    evals = pd.DataFrame({"episode": range(1, 9), "timesteps": [10, 20, 30, 40, 50, 60, 70, 80],
                          "value": [1.0, 3.0, 2.0, 2.0, 2.0, 5.0, 1.0, 1.0],
                          "cpu_seconds": [1, 2, 3, 4, 5, 6, 7, 8]})
    # patience 3 from the start: stops at timesteps 50 (three evaluations after the 3.0)
    assert bench_early_stop.stop_outcome(evals, 80, 0.0, 3) == (3.0, 5.0)
    # not before half of the 80 timesteps: the first chance past 40 with 3 in a row is 50
    assert bench_early_stop.stop_outcome(evals, 80, 0.5, 3) == (3.0, 5.0)
    # not before 60: the 5.0 at 60 resets the count, and two evaluations follow: no stop
    assert bench_early_stop.stop_outcome(evals, 80, 0.75, 3) == (5.0, 8.0)


def test_every_outcome_keeps_the_best_evaluated_episode_and_the_last():
    evals = pd.DataFrame({"episode": [1, 2, 3, 4, 5, 5], "value": [1.0, 2.0, 9.0, 3.0, 1.0, 4.0],
                          "eval_seconds": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]})
    # every episode: the best of all rows
    assert bench_early_stop.every_outcome(evals, 1) == (9.0, 0.0)
    # every 2nd: episodes 2 and 4, and the evaluation after training (last row); 1, 3, 5 skipped
    value, saved = bench_early_stop.every_outcome(evals, 2)
    assert value == 4.0 and saved == pytest.approx(0.9)
    # every 4th: episode 4 and the last row
    value, saved = bench_early_stop.every_outcome(evals, 4)
    assert value == 4.0 and saved == pytest.approx(1.1)


def test_two_runs_are_compared_family_by_family_and_on_their_common_jobs(tmp_path):
    old, new = tmp_path / "old", tmp_path / "new"
    _bench(old, "train_ma_dqn/seed0/M3_N5_HDB.tsv", 10.0, 8.0)
    _bench(old, "train_ma_dqn/seed1/M3_N5_HDB.tsv", 30.0, 8.0)
    _bench(old, "solve_opt/M3_N5_HDB.tsv", 4.0, 4.0)
    _bench(new, "train_ma_dqn/seed0/M3_N5_HDB.tsv", 8.0, 8.0)  # only seed 0 done yet
    _bench(new, "solve_opt/M3_N5_HDB.tsv", 5.0, 4.0)
    _bench(new, "stochastic_method/mpc/M3_N5_HDB.tsv", 2.0, 1.0)  # a family the old run lacks
    table = summarise_run.compare(summarise_run.read_benchmarks(new),
                                  summarise_run.read_benchmarks(old)).set_index("family")
    ma = table.loc["train_ma_dqn"]
    assert (ma.jobs_base, ma.wall_s_base, ma.jobs, ma.wall_s) == (2, 40.0, 1, 8.0)
    assert ma.change_pct == pytest.approx(-80.0)
    assert (ma.common_jobs, ma.common_base_s, ma.common_s) == (1, 10.0, 8.0)
    assert ma.common_change_pct == pytest.approx(-20.0)
    assert table.loc["solve_opt", "common_change_pct"] == pytest.approx(25.0)
    mpc = table.loc["stochastic_method mpc"]
    assert (mpc.jobs_base, mpc.jobs, mpc.common_jobs) == (0, 1, 0) and pd.isna(mpc.change_pct)
    assert list(table.index) == ["train_ma_dqn", "solve_opt", "stochastic_method mpc", "all"]
    assert table.loc["all", "wall_s_base"] == 44.0 and table.loc["all", "wall_s"] == 15.0
    assert table.loc["all", "common_change_pct"] == pytest.approx(100 * (13 - 14) / 14)
    md = summarise_run.compare_markdown(table.reset_index())
    assert "| train_ma_dqn | 2 | 40.0 | 1 | 8.0 | -80.0 | 1 | 10.0 | 8.0 | -20.0 |" in md
    assert "| stochastic_method mpc | 0 | 0.0 | 1 | 2.0 | – | 0 | 0.0 | 0.0 | – |" in md


def test_learning_methods_are_compared_with_mpc_day_by_day():
    rows = []
    for s, (mpc, tuned, h) in enumerate([(90.0, 95.0, 100.0), (80.0, 86.0, 100.0),
                                         (70.0, 73.0, 80.0)]):
        rows += [{"case": "C", "N": 5, "method": "mpc", "scenario": s, "profit": mpc,
                  "hindsight": h, "step_ms": 10.0, "train_cpu_s": 0.0, "scale": None},
                 {"case": "C", "N": 5, "method": "mpc_tuned", "scenario": s, "profit": tuned,
                  "hindsight": h, "step_ms": 12.0, "train_cpu_s": 3.0, "scale": 1.1}]
    out = bench_learn.summarise(pd.DataFrame(rows)).set_index("method")
    d = pd.Series([5.0, 6.0, 3.0])
    assert out.loc["mpc_tuned", "vs_mpc"] == pytest.approx(d.mean())
    assert out.loc["mpc_tuned", "vs_mpc_ci95"] == pytest.approx(1.96 * d.std(ddof=1) / 3 ** 0.5)
    assert bool(out.loc["mpc_tuned", "ahead_of_mpc"]) and not bool(out.loc["mpc", "ahead_of_mpc"])
    assert out.loc["mpc_tuned", "pct_hindsight"] == pytest.approx(100 * (0.95 + 0.86 + 73 / 80) / 3)
    assert "vs_mpc_saa" not in out.columns  # no mpc_saa rows: one reference
    # with mpc_saa's rows, every method is also compared with it, day by day
    saa = [{**r, "method": "mpc_saa", "profit": r["profit"] + 4.0 + r["scenario"]}
           for r in rows if r["method"] == "mpc"]
    both = bench_learn.summarise(pd.DataFrame(rows + saa)).set_index("method")
    e = pd.Series([1.0, 1.0, -3.0])  # mpc_tuned - mpc_saa: (5, 6, 3) - (4, 5, 6)
    assert both.loc["mpc_tuned", "vs_mpc_saa"] == pytest.approx(e.mean())
    half = 1.96 * e.std(ddof=1) / 3 ** 0.5
    assert both.loc["mpc_tuned", "vs_mpc_saa_ci95"] == pytest.approx(half)
    assert not bool(both.loc["mpc_tuned", "ahead_of_mpc_saa"])
    assert bool(both.loc["mpc", "behind_mpc_saa"])  # 4, 5, 6 dollars a day behind
    assert both.loc["mpc_tuned", "vs_mpc"] == out.loc["mpc_tuned", "vs_mpc"]
    assert bench_learn.dagger_name("hindsight") == "ma_dagger"
    assert bench_learn.dagger_name("mpc_saa") == "ma_dagger_mpc_saa"


def test_a_cheaper_tuning_is_read_from_the_day_profits():
    # three scales on four days: 1.2 is best over all of them, 1.1 over the first two
    tuning = {"scales": [1.0, 1.1, 1.2],
              "day_profits": [[10, 10, 10, 10], [12, 14, 9, 9], [11, 12, 13, 14]]}
    assert bench_tuning_grid.rule_outcome(tuning) == (1.2, 12)
    assert bench_tuning_grid.rule_outcome(tuning, days=2) == (1.1, 6)
    assert bench_tuning_grid.rule_outcome(tuning, grid=[1.0, 1.1]) == (1.1, 8)
    # racing: all three on the first 2 days (1.1 13, 1.2 11.5, 1.0 10), the best 2 on the other 2
    assert bench_tuning_grid.rule_outcome(tuning, race=(2, 2)) == (1.2, 3 * 2 + 2 * 2)
    assert bench_tuning_grid.rule_outcome(tuning, race=(2, 1)) == (1.1, 3 * 2 + 1 * 2)
    # ties go to the scale nearest 1, as the tuning's own rule
    assert bench_tuning_grid.kept_scale([0.9, 1.0, 1.1], [5.0, 5.0, 5.0]) == 1.0
    assert bench_tuning_grid.kept_scale([0.9, 1.2], [5.0, 5.0]) == 0.9


def test_copies_run_at_once_each_with_its_own_wall_and_cpu_seconds():
    """Two children started together: each one's CPU seconds come from the kernel's account
    of that child (a busy child has more than a sleeping one), the wall seconds from its own
    end; a child that fails stops the benchmark."""
    busy = [sys.executable, "-c", "import time\nt = time.process_time()\n"
            "while time.process_time() - t < 0.3: pass"]
    idle = [sys.executable, "-c", "import time; time.sleep(0.6)"]
    (w_busy, c_busy), (w_idle, c_idle) = bench_parallel.run_together([busy, idle])
    assert c_busy >= 0.3 and c_idle < 0.25
    assert w_idle >= 0.6 and w_busy >= c_busy * 0.5
    with pytest.raises(SystemExit, match="exited 3"):
        bench_parallel.run_together([[sys.executable, "-c", "raise SystemExit(3)"]])


def test_the_feasibility_jump_benchmark_plays_the_pilot_days_both_ways(tmp_path):
    """On a small case: both settings play every pilot day, the rows say how many re-solves
    a day took and the profits they earned, and a case without its files is named."""
    from deepdispatch.instance import InstanceError
    from deepdispatch.optimize import solve
    from deepdispatch.plans import write_plan
    from deepdispatch.stochastic.scenario_files import write_scenarios
    from deepdispatch.stochastic.scenarios import DemandModel, sample_days
    from deepdispatch.synthetic import synthetic_instance

    bench_fj = _load("bench_feasibility_jump")
    inst = synthetic_instance(3, 3, 4, seed=3, range_miles=40.0, pads=2)
    for sub in ("instances", "plans/opt", "scenarios/pilot"):
        (tmp_path / sub).mkdir(parents=True)
    inst.to_json(tmp_path / "instances" / f"{inst.case}.json")
    write_plan(tmp_path / "plans" / "opt" / f"{inst.case}.csv", inst, solve(inst).trajectory)
    write_scenarios(tmp_path / "scenarios" / "pilot" / f"{inst.case}.csv", inst,
                    sample_days(inst, DemandModel(), seed=7, n=3))
    out = tmp_path / "fj.csv"
    bench_fj.main([str(tmp_path), "--out", str(out)])
    row = pd.read_csv(out).iloc[0]
    assert (row["case"], row["days"], row["solves"]) == (inst.case, 3, 3 * inst.T)
    assert row["ms_per_solve_on"] > 0 and row["ms_per_solve_off"] > 0
    assert 0 <= row["days_differing"] <= 3 and row["mean_profit_on"] > 0
    with pytest.raises(InstanceError, match="M9_N9_XDB.json: instance file not found"):
        bench_fj.main([str(tmp_path), "--cases", "M9_N9_XDB"])


def test_the_forecast_benchmark_tunes_both_shapes_on_training_days_and_scores_test_days(
        tmp_path):
    """On a small case: the kept scale and z are of their grids, z = 0 and scale 1 are the
    same plan (mpc), no method earns more than hindsight on the test days."""
    from deepdispatch.optimize import solve
    from deepdispatch.plans import write_plan
    from deepdispatch.stochastic.methods import run_method
    from deepdispatch.stochastic.scenario_files import read_scenarios, write_scenarios
    from deepdispatch.stochastic.scenarios import DemandModel, sample_days
    from deepdispatch.synthetic import synthetic_instance

    bench_fq = _load("bench_forecast_quantile")
    inst = synthetic_instance(3, 3, 4, seed=3, range_miles=40.0, pads=2)
    for sub in ("instances", "plans/opt", "scenarios/pilot", "stochastic/pilot/rows/hindsight"):
        (tmp_path / sub).mkdir(parents=True)
    inst.to_json(tmp_path / "instances" / f"{inst.case}.json")
    opt = solve(inst)
    write_plan(tmp_path / "plans" / "opt" / f"{inst.case}.csv", inst, opt.trajectory)
    pilot = tmp_path / "scenarios" / "pilot" / f"{inst.case}.csv"
    write_scenarios(pilot, inst, sample_days(inst, DemandModel(), seed=7, n=4))
    hind = run_method("hindsight", inst, read_scenarios(pilot, inst), opt.placement)
    pd.DataFrame({"scenario": range(4), "profit": [r.profit for r in hind]}).to_csv(
        tmp_path / "stochastic" / "pilot" / "rows" / "hindsight" / f"{inst.case}.csv",
        index=False)
    row = bench_fq.measure(tmp_path, inst.case, train_days=3)
    assert row["scale"] in bench_fq.SCALES and row["z"] in bench_fq.ZS
    assert row["test_days"] == 4
    for key in ("mpc_pct", "mpc_tuned_pct", "quantile_pct", "either_pct"):
        assert 0 < row[key] <= 100 + 1e-6, key
    # the better shape on training days is one of the two, scored as that one
    shape = "quantile_pct" if row["either_shape"] == "z" else "mpc_tuned_pct"
    assert row["either_pct"] == row[shape]
    assert (row["either_shape"] == "z") == (round(row["train_z_profit"], 6)
                                            > round(row["train_scale_profit"], 6))
    mean = inst.demand
    assert np.array_equal(bench_fq.forecast(mean, "z", 0.0), bench_fq.forecast(mean, "scale", 1.0))
    assert np.allclose(bench_fq.forecast(np.full(3, 4.0), "z", 0.5), 5.0)


def test_the_saa_settings_benchmark_plays_every_setting_on_the_same_days(tmp_path):
    """On a small case: every setting and mpc play the same pilot days, none above the
    hindsight bound, the reference's difference to itself is 0, and a malformed setting is
    named."""
    import argparse

    from deepdispatch.synthetic import synthetic_instance

    inst = synthetic_instance(3, 3, 4, seed=3, range_miles=40.0, pads=2)
    path = tmp_path / f"{inst.case}.json"
    inst.to_json(path)
    out = tmp_path / "saa"
    bench_saa.main([str(path), "--settings", "2:0:cold", "2:0:warm", "1:0.01:cold",
                    "--days", "3", "--out", str(out)])
    days = pd.read_csv(out / "days.csv")
    assert days.groupby("setting").size().to_dict() == {
        "mpc": 3, "K=2 gap=0 cold seed=0": 3, "K=2 gap=0 warm seed=0": 3,
        "K=1 gap=0.01 cold seed=0": 3}
    assert (days["profit"] <= days["hindsight"] + 1e-6).all()
    summary = pd.read_csv(out / "summary.csv").set_index("setting")
    assert summary.loc["K=2 gap=0 cold seed=0", "to_reference"] == 0.0
    assert summary.loc["mpc", "to_mpc"] == 0.0 and (summary["step_ms"] > 0).all()
    # a run's trained methods join from its pilot rows, once its mpc rows are this one's
    rows = tmp_path / "results" / "stochastic" / "pilot" / "rows"
    (rows / "mpc").mkdir(parents=True)
    (rows / "mpc_tuned" / "seed0").mkdir(parents=True)
    mpc = days[days["setting"] == "mpc"][["case", "scenario", "profit"]]
    mpc.to_csv(rows / "mpc" / f"{inst.case}.csv", index=False)
    mpc.assign(profit=mpc["profit"] + [1.0, 2.0, 3.0]).to_csv(
        rows / "mpc_tuned" / "seed0" / f"{inst.case}.csv", index=False)
    bench_saa.main(["--reuse", str(out / "days.csv"), "--stage", str(tmp_path / "results"),
                    "--out", str(tmp_path / "again")])
    again = pd.read_csv(tmp_path / "again" / "summary.csv").set_index("setting")
    assert again.loc["mpc_tuned", "to_mpc"] == pytest.approx(2.0)
    assert bool(again.loc["mpc_tuned", "to_mpc_above"])
    assert again.drop("mpc_tuned")["pct_of_hindsight"].tolist() == pytest.approx(
        summary["pct_of_hindsight"].tolist())
    mpc.assign(profit=mpc["profit"] + 0.5).to_csv(rows / "mpc" / f"{inst.case}.csv", index=False)
    with pytest.raises(SystemExit, match="the run's mpc differs from this benchmark's"):
        bench_saa.main(["--reuse", str(out / "days.csv"), "--stage", str(tmp_path / "results")])
    assert bench_saa.parse_setting("5:0.001:warm", 2) == bench_saa.Setting(5, 0.001, True, 2)
    for bad in ("5:0", "0:0:cold", "5:x:cold", "5:0:hot"):
        with pytest.raises(argparse.ArgumentTypeError, match=f"setting '{bad}'"):
            bench_saa.parse_setting(bad)


def test_saa_settings_are_compared_day_by_day_with_the_reference_and_mpc():
    rows = []
    for s, (mpc, ref, cheap) in enumerate([(90.0, 95.0, 93.0), (80.0, 86.0, 86.0),
                                           (70.0, 73.0, 70.0)]):
        rows += [{"case": "C", "setting": name, "scenario": s, "profit": p, "hindsight": 100.0,
                  "step_ms": ms}
                 for name, p, ms in (("mpc", mpc, 1.0), ("ref", ref, 10.0), ("cheap", cheap, 4.0))]
    out = bench_saa.summarise(pd.DataFrame(rows), "ref").set_index("setting")
    d = pd.Series([-2.0, 0.0, -3.0])
    assert out.loc["cheap", "to_reference"] == pytest.approx(d.mean())
    assert out.loc["cheap", "to_reference_ci"] == pytest.approx(1.96 * d.std(ddof=1) / 3 ** 0.5)
    assert out.loc["cheap", "to_mpc"] == pytest.approx((3 + 6 + 0) / 3)
    assert out.loc["ref", "pct_of_hindsight"] == pytest.approx(100 * (95 + 86 + 73) / 300)
    assert out.loc["cheap", "step_ms"] == 4.0
    assert bool(out.loc["ref", "to_mpc_above"])  # 5, 6, 3: the interval is above 0
    assert not bool(out.loc["cheap", "to_mpc_above"]) and not bool(out.loc["cheap", "to_mpc_below"])
