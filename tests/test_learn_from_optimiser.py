"""The dispatchers that learn from the optimiser: mpc_tuned (a forecast scale learned from
realised profit) and ma_dagger (imitation of the hindsight optimum with DAgger). Exact
values on a tiny case: what each learns from, what it keeps, its files, its command."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from deepdispatch.cli import main
from deepdispatch.optimize import solve
from deepdispatch.plans import write_plan
from deepdispatch.policy import run_online
from deepdispatch.stochastic.imitation import (
    ImitationSettings,
    imitation_policy,
    load_imitation,
    train_imitation,
)
from deepdispatch.stochastic.methods import run_method
from deepdispatch.stochastic.mpc import MPCPolicy, SAAPolicy, TunedMPCPolicy
from deepdispatch.stochastic.scenario_files import Scenarios, scenario_instance, write_scenarios
from deepdispatch.stochastic.scenarios import DemandModel, sample_days
from deepdispatch.stochastic.trained import stochastic_days
from deepdispatch.stochastic.tuned import load_tuned, train_forecast, tune_forecast
from deepdispatch.synthetic import synthetic_instance

SETTINGS = ImitationSettings(days=3, rounds=1, eval_days=2, epochs=5)


@pytest.fixture(scope="module")
def tiny():
    return synthetic_instance(3, 3, 4, seed=3, range_miles=40.0, pads=2)


@pytest.fixture(scope="module")
def placement(tiny):
    return solve(tiny).placement


@pytest.fixture(scope="module")
def test_days(tiny):
    return sample_days(tiny, DemandModel(), seed=0, n=4)


@pytest.fixture(scope="module")
def dagger(tiny, placement, test_days, tmp_path_factory):
    out = tmp_path_factory.mktemp("ma_dagger")
    return train_imitation(tiny, 0, placement, out, settings=SETTINGS, exclude=test_days), out


def _days(inst, demand):
    return [scenario_instance(inst, d, s) for s, d in enumerate(demand)]


def test_tuned_mpc_at_scale_one_is_mpc(tiny, placement, test_days):
    for day in _days(tiny, test_days):
        a = run_online(day, MPCPolicy(tiny), placement).trajectory.actions
        b = run_online(day, TunedMPCPolicy(tiny, 1.0), placement).trajectory.actions
        assert np.array_equal(a, b)
    with pytest.raises(ValueError, match="scale must be > 0"):
        TunedMPCPolicy(tiny, 0.0)


def test_tuning_keeps_the_scale_that_earned_most_on_the_training_days(tiny, placement):
    days = _days(tiny, sample_days(tiny, DemandModel(), seed=5, n=3, stream="train"))
    tuning = tune_forecast(tiny, placement, days, (0.7, 1.0, 1.3))
    assert tuning.scales == (0.7, 1.0, 1.3) and tuning.days == 3
    again = [np.mean([run_online(d, TunedMPCPolicy(tiny, s), placement).profit for d in days])
             for s in tuning.scales]
    assert tuning.profits == pytest.approx(again, abs=1e-9)
    assert tuning.profits[tuning.scales.index(tuning.scale)] == max(tuning.profits)
    with pytest.raises(ValueError, match="at least one scale"):
        tune_forecast(tiny, placement, days, ())


def test_a_tuned_run_records_its_days_scale_and_loads(tiny, placement, test_days, tmp_path):
    run = train_forecast(tiny, 2, placement, tmp_path, days=2, scales=[1.0, 1.2], exclude=test_days)
    loaded = load_tuned(tmp_path, tiny)
    assert loaded.scale == run.scale and loaded.seed == 2 \
        and np.array_equal(loaded.placement, placement)
    record = json.loads((tmp_path / "hyperparameters.json").read_text())
    assert record["tuning"]["scales"] == [1.0, 1.2] and record["tuning"]["days"] == 2
    # the days it tuned on are the seed's training days, none a test day
    train, _ = stochastic_days(tiny, DemandModel(), 0, 2, 2, test_days)
    replayed = tune_forecast(tiny, placement, _days(tiny, train), (1.0, 1.2))
    assert list(replayed.profits) == pytest.approx(record["tuning"]["profits"], abs=1e-9)
    other = synthetic_instance(3, 3, 4, seed=4, range_miles=40.0, pads=2)
    with pytest.raises(ValueError, match="expected mpc_tuned on"):
        load_tuned(tmp_path, other)


def test_dagger_round_zero_follows_the_hindsight_optimum(tiny, placement, test_days, dagger):
    run, _ = dagger
    held_out, stream = stochastic_days(tiny, DemandModel(), 0, 0, SETTINGS.eval_days, test_days)
    first = np.stack([next(stream) for _ in range(SETTINGS.days)])
    bound = [r.profit for r in run_method("hindsight", tiny, Scenarios(first), placement)]
    zero = run.rounds[0]
    assert zero["played_by"] == "expert" and zero["states"] == SETTINGS.days * tiny.T * tiny.N
    assert zero["played_profit"] == pytest.approx(np.mean(bound), abs=1e-6)
    assert run.rounds[1]["played_by"] == "network"
    assert run.rounds[1]["states"] == 2 * zero["states"]  # DAgger aggregates the labelled states
    kept = max(range(len(run.rounds)), key=lambda r: run.rounds[r]["eval_profit"])
    assert run.best_round == kept
    # the kept network's held-out score is its mean online profit on the held-out days
    policy = imitation_policy(tiny, run.q, placement)
    score = np.mean([run_online(d, policy, placement).profit for d in _days(tiny, held_out)])
    assert score == pytest.approx(run.rounds[kept]["eval_profit"], abs=1e-9)


def test_dagger_is_deterministic_and_its_run_loads(tiny, placement, test_days, dagger, tmp_path):
    run, out = dagger
    again = train_imitation(tiny, 0, placement, settings=SETTINGS, exclude=test_days)
    assert all(np.array_equal(a, b) for a, b in zip(run.q.W, again.q.W, strict=True))
    loaded = load_imitation(out, tiny)
    assert loaded.seed == 0 and loaded.best_round == run.best_round and loaded.settings == SETTINGS
    assert all(np.array_equal(a, b) for a, b in zip(run.q.W, loaded.q.W, strict=True))
    other = synthetic_instance(3, 3, 4, seed=4, range_miles=40.0, pads=2)
    with pytest.raises(ValueError, match="expected ma_dagger on"):
        load_imitation(out, other)


@pytest.mark.parametrize("expert", ["mpc", "mpc_saa"])
def test_dagger_round_zero_follows_a_non_clairvoyant_expert(tiny, placement, test_days, expert):
    """Round 0 plays the expert: mpc's rolling horizon, or mpc_saa's over the futures drawn
    after the held-out days, exactly as those online policies play the same days."""
    settings = ImitationSettings(days=2, rounds=0, eval_days=2, epochs=2, expert=expert,
                                 futures=2)
    run = train_imitation(tiny, 1, placement, settings=settings, exclude=test_days)
    _, stream = stochastic_days(tiny, DemandModel(), 0, 1, settings.eval_days, test_days)
    futures = np.stack([next(stream) for _ in range(settings.futures)])
    if expert == "mpc_saa":
        policy = SAAPolicy(tiny, futures)
    else:
        policy, stream = MPCPolicy(tiny), itertools.chain(futures, stream)  # none drawn
    first = [np.asarray(next(stream), dtype=np.int64) for _ in range(settings.days)]
    played = [run_online(d, policy, placement).profit for d in _days(tiny, first)]
    zero = run.rounds[0]
    assert zero["played_by"] == "expert" and zero["states"] == settings.days * tiny.T * tiny.N
    assert zero["played_profit"] == pytest.approx(np.mean(played), abs=1e-6)
    # the clairvoyant expert earns the hindsight bound on the same days, these no more (and
    # mpc less: it is not the clairvoyant expert in disguise)
    bound = [r.profit for r in run_method("hindsight", tiny, Scenarios(np.stack(first)),
                                          placement)]
    assert zero["played_profit"] <= np.mean(bound) + 1e-6
    if expert == "mpc":
        assert zero["played_profit"] < np.mean(bound) - 1.0


def test_dagger_settings_are_checked():
    with pytest.raises(ValueError, match="days must be >= 1"):
        ImitationSettings(days=0)
    with pytest.raises(ValueError, match=r"expert must be one of \['hindsight', 'mpc', "
                                         r"'mpc_saa'\], got 'oracle'"):
        ImitationSettings(expert="oracle")
    with pytest.raises(ValueError, match="futures must be >= 1"):
        ImitationSettings(expert="mpc_saa", futures=0)
    with pytest.raises(ValueError, match=r"unknown setting\(s\) \['colour'\]"):
        ImitationSettings.from_dict({"colour": 1})


@pytest.mark.parametrize("method", ["mpc_tuned", "ma_dagger"])
def test_the_online_command_runs_a_trained_run(tiny, placement, test_days, dagger, method, tmp_path,
                                               capsys):
    inst_file, days_file = tmp_path / "tiny.json", tmp_path / "days.csv"
    tiny.to_json(inst_file)
    write_scenarios(days_file, tiny, test_days)
    run_dir = dagger[1] if method == "ma_dagger" else tmp_path / "run"
    if method == "mpc_tuned":
        train_forecast(tiny, 0, placement, run_dir, days=2, scales=[1.0, 1.2], exclude=test_days)
    opt = tmp_path / "opt.csv"
    write_plan(opt, tiny, solve(tiny).trajectory)
    rows = tmp_path / "rows.csv"
    assert main(["online", method, str(inst_file), str(days_file), "--run", str(run_dir),
                 "--placement", str(opt),
                 "--out", str(tmp_path / "plans.csv"), "--rows", str(rows)]) == 0
    assert f"{method}: {len(test_days)} days" in capsys.readouterr().out
    import pandas as pd

    df = pd.read_csv(rows)
    assert (df["method"] == method).all() and (df["seed"] == 0).all()
    bound = [r.profit for r in run_method("hindsight", tiny, Scenarios(test_days), placement)]
    assert (df["profit"].to_numpy() <= np.array(bound) + 1e-6).all()
