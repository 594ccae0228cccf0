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
        assert plan.score(cand, t0) == pytest.approx(simulate(inst, place, cand).total_profit,
                                                     abs=1e-9)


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


def test_batched_scoring_equals_scoring_one_plan_at_a_time(inst):
    """score_many is score on each plan, bit for bit, from every step."""
    place = default_placement(inst)
    rng = np.random.default_rng(3)
    plan = _Plan(inst, place, rng.integers(0, inst.M + 1, size=(inst.T, inst.N)))
    for t0 in range(inst.T):
        cands = np.repeat(plan.actions[None], 40, axis=0)
        cands[:, t0:] = rng.integers(0, inst.M + 1, size=(40, inst.T - t0, inst.N))
        many = plan.score_many(cands, t0)
        assert [float(x) for x in many] == [plan.score(c, t0) for c in cands]


def _reference_search(inst, placement, actions, max_evals, kick=0, seed=0, tol=1e-6):
    """The search scoring one plan at a time (first improvement, the module docstring's
    order): the oracle the batched search must reproduce move for move."""
    plan = _Plan(inst, placement, np.array(actions, dtype=np.int64))
    T, N, A = inst.T, inst.N, inst.M + 1
    st = {"evals": 0, "moves": 0, "exhausted": False}

    def budget_left():
        if st["evals"] >= max_evals:
            st["exhausted"] = True
        return not st["exhausted"]

    def tried(cand, t0):
        st["evals"] += 1
        if plan.score(cand, t0) > plan.total + tol:
            plan.set(cand)
            st["moves"] += 1
            return True
        return False

    def one_moves():
        improved = False
        for t in range(T):
            eff = plan.effects(t)
            for i in range(N):
                for a in range(A):
                    if eff[i, a] == eff[i, plan.actions[t, i]]:
                        continue
                    if not budget_left():
                        return improved
                    cand = plan.actions.copy()
                    cand[t, i] = a
                    if tried(cand, t):
                        improved = True
                        eff = plan.effects(t)
        return improved

    cells = [(t, i) for t in range(T) for i in range(N)]

    def two_move():
        effs = [plan.effects(t) for t in range(T)]
        for x, (t1, i1) in enumerate(cells):
            e1 = effs[t1][i1]
            for t2, i2 in cells[x + 1:]:
                if i1 != i2 and t2 - t1 > 1:
                    continue
                e2 = effs[t2][i2] if t2 == t1 else None
                for a1 in range(A):
                    if e1[a1] == e1[plan.actions[t1, i1]]:
                        continue
                    for a2 in range(A):
                        if (a2 == plan.actions[t2, i2]
                                or (e2 is not None and e2[a2] == e2[plan.actions[t2, i2]])):
                            continue
                        if not budget_left():
                            return False
                        cand = plan.actions.copy()
                        cand[t1, i1], cand[t2, i2] = a1, a2
                        if tried(cand, t1):
                            return True
        return False

    def shifts():
        improved = False
        for i in range(N):
            for t in range(T - 1):
                row = plan.actions[:, i]
                tails = [np.r_[row[t + 1:], row[-1]]] + [np.r_[a, row[t:-1]] for a in range(A)]
                for tail in tails:
                    if np.array_equal(tail, row[t:]):
                        continue
                    if not budget_left():
                        return improved
                    cand = plan.actions.copy()
                    cand[t:, i] = tail
                    if tried(cand, t):
                        improved = True
                        row = plan.actions[:, i]
        return improved

    def descend():
        while budget_left():
            while one_moves():
                pass
            if budget_left() and shifts():
                continue
            if not budget_left() or not two_move():
                break

    descend()
    best_actions, best, kicks = plan.actions.copy(), plan.total, 0
    if kick > 0:
        rng = np.random.default_rng(seed)
        while budget_left():
            cand = best_actions.copy()
            for c in rng.choice(T * N, size=min(kick, T * N), replace=False):
                t, i = divmod(int(c), N)
                cand[t, i] = (cand[t, i] + rng.integers(1, A)) % A
            plan.set(cand)
            st["evals"] += 1
            kicks += 1
            descend()
            if plan.total >= best - tol:
                best_actions, best = plan.actions.copy(), max(best, plan.total)
        plan.set(best_actions)
    return plan.actions, plan.total, st["evals"], st["moves"], st["exhausted"], kicks


@pytest.mark.parametrize("M,N,seed,budget,kick", [
    (3, 4, 2, 10**6, 0), (3, 4, 2, 3000, 2), (3, 4, 2, 6000, 2), (2, 3, 5, 5000, 1),
    (4, 6, 7, 4000, 3), (3, 5, 11, 137, 0), (4, 6, 7, 1234, 1), (5, 8, 1, 2500, 2),
])
def test_batched_search_is_the_one_at_a_time_search(M, N, seed, budget, kick):
    """The same plan, profit, plans scored, moves, kicks and budget flag as scoring the
    candidates one by one, on random starts, with budgets that end mid-neighbourhood."""
    inst = synthetic_instance(M, N, seed=seed)
    place = default_placement(inst)
    start = np.random.default_rng(seed).integers(0, M + 1, size=(inst.T, N))
    res = improve_plan(inst, place, start, max_evals=budget, kick=kick, seed=seed)
    acts, profit, evals, moves, exhausted, kicks = _reference_search(inst, place, start, budget,
                                                                     kick, seed)
    assert np.array_equal(res.actions, acts) and res.profit == profit
    assert (res.evals, res.moves, res.exhausted, res.kicks) == (evals, moves, exhausted, kicks)
