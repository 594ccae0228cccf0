"""Baselines: seeded random determinism, greedy beats random, plans replay exactly."""

from __future__ import annotations

import numpy as np
import pytest

from deepdispatch.baselines import greedy_actions, run_baseline
from deepdispatch.dynamics import FLIGHT, REFUSED_PADS, step
from deepdispatch.plans import default_placement, read_plan, replay_plan, write_plan
from deepdispatch.synthetic import synthetic_instance

CASES = [(3, 5, 0), (4, 10, 1), (5, 20, 2), (3, 15, 3), (5, 8, 4)]


@pytest.mark.parametrize("M, N, seed", CASES[:2])
def test_random_is_seeded(M, N, seed):
    inst = synthetic_instance(M, N, seed=seed)
    p = default_placement(inst)
    a = run_baseline(inst, "random", p, seed=7)
    b = run_baseline(inst, "random", p, seed=7)
    c = run_baseline(inst, "random", p, seed=8)
    assert np.array_equal(a.actions, b.actions) and a.total_profit == b.total_profit
    assert not np.array_equal(a.actions, c.actions)


def test_random_draws_only_individually_valid_actions():
    inst = synthetic_instance(4, 10, seed=1, route_density=0.5)
    traj = run_baseline(inst, "random", default_placement(inst), seed=0)
    refused = traj.stacked("refused")
    assert not np.any(refused == 1)  # never an invalid (route or battery) request


def test_greedy_is_deterministic_and_ignores_seed():
    inst = synthetic_instance(4, 10, seed=1)
    p = default_placement(inst)
    a, b = run_baseline(inst, "greedy", p, seed=0), run_baseline(inst, "greedy", p, seed=5)
    assert np.array_equal(a.actions, b.actions)


@pytest.mark.parametrize("M, N, seed", CASES)
def test_greedy_beats_random_on_average(M, N, seed):
    inst = synthetic_instance(M, N, seed=seed)
    p = default_placement(inst)
    greedy = run_baseline(inst, "greedy", p).total_profit
    random = [run_baseline(inst, "random", p, seed=s).total_profit for s in range(5)]
    assert greedy > np.mean(random)
    assert greedy > 0


@pytest.mark.parametrize("M, N, seed", CASES[:3])
def test_greedy_never_has_a_flight_refused_at_pads(M, N, seed):
    inst = synthetic_instance(M, N, seed=seed, pads=-(-N // M))  # tight pads
    traj = run_baseline(inst, "greedy", default_placement(inst))
    assert not np.any(traj.stacked("refused") == REFUSED_PADS)


def test_greedy_takes_the_best_flight_in_the_last_step():
    inst = synthetic_instance(3, 3, T=2, seed=5, max_demand=12)
    loc = default_placement(inst)
    full = np.full(inst.N, inst.battery_kwh)
    t = inst.T - 1  # no lookahead, no energy value: best immediate profit
    L = int(loc[0])
    d = np.minimum(inst.capacity, inst.demand[t, L])
    gain = np.where(inst.feasible[L],
                    (inst.fare_per_passenger_mile * d - inst.seats) * inst.miles[L], -1)
    assert gain.max() > 0  # the instance offers aircraft 0 a profitable flight
    a = greedy_actions(inst, t, loc, full)
    assert a[0] == int(np.argmax(gain))


def test_greedy_skips_a_loss():
    inst = synthetic_instance(3, 3, T=2, seed=0, max_demand=0)  # no demand at all
    loc = default_placement(inst)
    full = np.full(inst.N, inst.battery_kwh)
    a = greedy_actions(inst, inst.T - 1, loc, full)
    assert np.array_equal(a, loc)  # empty flights lose money: everyone waits
    out = step(inst, inst.T - 1, loc, full, a)
    assert out.total_profit == 0.0


def test_greedy_does_not_recharge_in_the_last_step():
    inst = synthetic_instance(3, 4, T=3, seed=2, max_demand=0)
    loc = default_placement(inst)
    low = np.full(inst.N, 1.0)
    assert not np.any(greedy_actions(inst, inst.T - 1, loc, low) == 0)
    assert np.all(greedy_actions(inst, 0, loc, low) == 0)  # cannot fly anywhere: recharge


def test_greedy_serves_demand_when_it_pays():
    inst = synthetic_instance(3, 3, seed=5, max_demand=12)
    traj = run_baseline(inst, "greedy", default_placement(inst))
    assert np.any(traj.stacked("kind") == FLIGHT)
    assert traj.stacked("passengers").sum() > 0 and traj.total_profit > 0


@pytest.mark.parametrize("name", ["greedy", "random"])
def test_baseline_plans_replay_exactly(tmp_path, name):
    inst = synthetic_instance(5, 12, seed=11)
    traj = run_baseline(inst, name, default_placement(inst), seed=2)
    path = tmp_path / f"{name}.csv"
    write_plan(path, inst, traj)
    report = replay_plan(inst, read_plan(path, inst))
    assert report.ok, report.summary()
    assert round(report.profit, 2) == round(traj.total_profit, 2)


def test_unknown_baseline():
    inst = synthetic_instance(3, 5, seed=0)
    with pytest.raises(ValueError, match="unknown baseline"):
        run_baseline(inst, "smart", default_placement(inst))
