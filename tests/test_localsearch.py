"""Plan-space local search (deepdispatch.localsearch): never worse, exact, a local optimum."""

from __future__ import annotations

import numpy as np
import pytest

from deepdispatch.dynamics import simulate
from deepdispatch.localsearch import _Plan, improve_plan
from deepdispatch.plans import default_placement
from deepdispatch.synthetic import synthetic_instance


@pytest.fixture(scope="module")
def inst():
    return synthetic_instance(3, 4, seed=2)


def _waits(inst, placement):
    return np.tile(placement, (inst.T, 1))


def test_improves_a_do_nothing_plan_and_replays_exactly(inst):
    place = default_placement(inst)
    start = _waits(inst, place)
    assert simulate(inst, place, start).total_profit == 0.0
    res = improve_plan(inst, place, start)
    assert res.start_profit == 0.0 and res.profit > 0.0 and res.moves > 0
    assert not res.exhausted
    assert simulate(inst, place, res.actions).total_profit == pytest.approx(res.profit, abs=1e-9)
    again = improve_plan(inst, place, start)
    assert np.array_equal(again.actions, res.actions) and again.evals == res.evals  # deterministic


def test_result_is_a_local_optimum_of_single_changes(inst):
    """No single (step, aircraft) code change of the returned plan earns more."""
    place = default_placement(inst)
    rng = np.random.default_rng(0)
    start = rng.integers(0, inst.M + 1, size=(inst.T, inst.N))
    res = improve_plan(inst, place, start)
    assert res.profit >= simulate(inst, place, start).total_profit - 1e-9
    for t in range(inst.T):
        for i in range(inst.N):
            for a in range(inst.M + 1):
                cand = res.actions.copy()
                cand[t, i] = a
                assert simulate(inst, place, cand).total_profit <= res.profit + 1e-6, (t, i, a)


def test_partial_rescoring_equals_full_simulation(inst):
    place = default_placement(inst)
    rng = np.random.default_rng(1)
    plan = _Plan(inst, place, rng.integers(0, inst.M + 1, size=(inst.T, inst.N)))
    assert plan.total == pytest.approx(simulate(inst, place, plan.actions).total_profit, abs=1e-9)
    for t0 in range(inst.T):
        cand = plan.actions.copy()
        cand[t0:] = rng.integers(0, inst.M + 1, size=(inst.T - t0, inst.N))
        assert plan.score(cand, t0) == pytest.approx(simulate(inst, place, cand).total_profit, abs=1e-9)


def test_iterated_local_search_escapes_the_first_local_optimum(inst):
    """Kicks spend the whole budget, never lose the descent's plan, beat it here, replay
    exactly and are deterministic under their seed."""
    place = default_placement(inst)
    start = np.random.default_rng(0).integers(0, inst.M + 1, size=(inst.T, inst.N))
    descent = improve_plan(inst, place, start)
    assert not descent.exhausted and descent.kicks == 0
    ils = improve_plan(inst, place, start, max_evals=descent.evals + 2000, kick=2, seed=1)
    assert ils.evals == descent.evals + 2000 and ils.exhausted and ils.kicks > 0
    assert ils.profit > descent.profit + 1.0  # on this instance the kicks find a better optimum
    assert simulate(inst, place, ils.actions).total_profit == pytest.approx(ils.profit, abs=1e-9)
    again = improve_plan(inst, place, start, max_evals=descent.evals + 2000, kick=2, seed=1)
    assert np.array_equal(again.actions, ils.actions) and again.kicks == ils.kicks
    # a budget the descent uses up leaves no room for a kick: the plain descent's result
    tight = improve_plan(inst, place, start, max_evals=descent.evals, kick=2, seed=0)
    assert tight.kicks == 0 and np.array_equal(tight.actions, descent.actions)
    with pytest.raises(ValueError, match="kick"):
        improve_plan(inst, place, start, kick=-1)


def test_budget_and_bad_input(inst):
    place = default_placement(inst)
    start = _waits(inst, place)
    none = improve_plan(inst, place, start, max_evals=0)
    assert none.evals == 0 and none.exhausted and np.array_equal(none.actions, start)
    some = improve_plan(inst, place, start, max_evals=25)
    assert some.evals == 25 and some.exhausted and some.profit >= 0.0
    with pytest.raises(ValueError, match="max_evals"):
        improve_plan(inst, place, start, max_evals=-1)
    with pytest.raises(ValueError, match="shape"):
        improve_plan(inst, place, start[:2])
