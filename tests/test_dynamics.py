"""SPEC section 4 dynamics: property tests over random instances, hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from deepdispatch.dynamics import (
    FLIGHT,
    RECHARGE_KIND,
    REFUSED_INVALID,
    REFUSED_NONE,
    REFUSED_PADS,
    WAIT,
    simulate,
    step,
    step_batch,
)
from deepdispatch.instance import Instance
from deepdispatch.plans import default_placement
from deepdispatch.synthetic import synthetic_instance

# --------------------------------------------------------------------------- helpers


def tiny_instance(
    pads: tuple[int, int] = (2, 2),
    miles: float = 12.0,
    demand: dict[tuple[int, int], int] | None = None,
    price: float = 0.25,
    N: int = 2,
) -> Instance:
    """Two vertiports, routes 1<->2 of ``miles`` mi, one step; paper aircraft and money.

    e = 140 kWh / 60 mi, so a 12-mile flight uses 28 kWh.
    """
    demand = demand or {}
    return Instance.from_dict({
        "case": "TINY", "M": 2, "N": N, "block": "SYN", "step_minutes": 30,
        "vertiports": [
            {"id": k, "icao": f"T{k}", "name": f"T{k}", "lat": 37.0, "lon": -122.0 + k / 10,
             "pads": pads[k - 1]}
            for k in (1, 2)
        ],
        "routes": [{"origin": 1, "destination": 2, "miles": miles},
                   {"origin": 2, "destination": 1, "miles": miles}],
        "aircraft": {"count": N, "capacity": 4, "seats": 5, "battery_kwh": 140.0,
                     "range_miles": 60.0, "cruise_mph": 150.0},
        "economics": {"fare_per_passenger_mile": 4.0, "cost_per_seat_mile": 1.0},
        "steps": [{"t": 0, "start": "09:00", "price_per_kwh": price,
                   "demand": [{"origin": j, "destination": k, "passengers": p}
                              for (j, k), p in demand.items()]}],
    })


def random_state(inst: Instance, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A placement that fits the pads and batteries in [0, B_max] (some empty, some full)."""
    slots = np.repeat(np.arange(inst.M + 1), inst.pads)
    loc = np.sort(rng.choice(slots, size=inst.N, replace=False))
    bat = rng.uniform(0, inst.battery_kwh, size=inst.N)
    bat[rng.random(inst.N) < 0.2] = inst.battery_kwh
    bat[rng.random(inst.N) < 0.1] = 0.0
    return loc, bat


def random_actions(inst: Instance, rng: np.random.Generator, loc: np.ndarray) -> np.ndarray:
    """Mix of uniform codes and flights to neighbours, so both refusals and flights occur."""
    a = rng.integers(0, inst.M + 1, size=inst.N)
    fly = rng.random(inst.N) < 0.5
    for i in np.nonzero(fly)[0]:
        dests = np.nonzero(inst.feasible[loc[i]])[0]
        if dests.size:
            a[i] = rng.choice(dests)
    return a


instances = st.builds(
    lambda M, N, seed, pads, density: synthetic_instance(
        M, N, T=3, seed=seed, pads=max(pads, -(-N // M)), route_density=density, max_demand=9),
    M=st.integers(2, 5),
    N=st.integers(1, 12),
    seed=st.integers(0, 10_000),
    pads=st.integers(1, 6),
    density=st.sampled_from([0.5, 1.0]),
)

PROPS = settings(max_examples=60, deadline=None)


# --------------------------------------------------------------------------- properties


@PROPS
@given(inst=instances, seed=st.integers(0, 2**32 - 1))
def test_step_invariants(inst: Instance, seed: int):
    rng = np.random.default_rng(seed)
    loc, bat = random_state(inst, rng)
    for t in range(inst.T):
        a = random_actions(inst, rng, loc)
        out = step(inst, t, loc, bat, a)
        # batteries stay in [0, B_max]
        assert np.all(out.next_battery_kwh >= 0.0)
        assert np.all(out.next_battery_kwh <= inst.battery_kwh)
        # end-of-step occupancy within pads
        occ = np.bincount(out.next_location, minlength=inst.M + 1)
        assert np.all(occ <= inst.pads)
        # only flights move; flights follow R_f with enough battery
        flying = out.kind == FLIGHT
        assert np.array_equal(out.next_location[~flying], loc[~flying])
        assert np.all(inst.feasible[loc[flying], out.next_location[flying]])
        assert np.all(bat[flying] >= inst.energy_kwh[loc[flying], out.next_location[flying]] - 1e-9)
        assert np.all((out.kind == RECHARGE_KIND) == (a == 0))
        assert np.all(out.next_battery_kwh[out.kind == RECHARGE_KIND] == inst.battery_kwh)
        # passengers: per flight <= min(C, demand); per route <= demand; none off flights
        d = inst.demand[t]
        w = out.passengers
        assert np.all(w[~flying] == 0)
        assert np.all(w[flying] <= np.minimum(inst.capacity,
                                              d[loc[flying], out.next_location[flying]]))
        carried = np.zeros_like(d)
        np.add.at(carried, (loc[flying], out.next_location[flying]), w[flying])
        assert np.all(carried <= d)
        assert np.array_equal(out.remaining_demand, d - carried)
        # money: profit = revenue - operating - charging, per aircraft and in total
        assert np.allclose(out.profit, out.revenue - out.operating_cost - out.charging_cost)
        assert out.total_profit == pytest.approx(
            float(out.revenue.sum() - out.operating_cost.sum() - out.charging_cost.sum()), abs=1e-9)
        assert np.all(out.charging_cost >= 0) and np.all(out.revenue >= 0)
        # a refused request is applied as a wait
        assert np.all(out.kind[out.refused != REFUSED_NONE] == WAIT)
        loc, bat = out.next_location, out.next_battery_kwh


@PROPS
@given(inst=instances, seed=st.integers(0, 2**32 - 1))
def test_fitting_joint_action_is_not_altered(inst: Instance, seed: int):
    rng = np.random.default_rng(seed)
    loc, _ = random_state(inst, rng)
    bat = np.full(inst.N, inst.battery_kwh)
    a = random_actions(inst, rng, loc)
    out = step(inst, 0, loc, bat, a)
    requested_valid = (a != 0) & (a != loc) & inst.feasible[loc, np.where(a == 0, loc, a)]
    end = np.where(requested_valid, a, loc)
    if np.all(np.bincount(end, minlength=inst.M + 1) <= inst.pads):
        assert np.array_equal(out.kind == FLIGHT, requested_valid)
        assert not np.any(out.refused == REFUSED_PADS)


@settings(max_examples=25, deadline=None)
@given(inst=instances, seed=st.integers(0, 2**32 - 1))
def test_simulate_is_deterministic(inst: Instance, seed: int):
    placement = default_placement(inst)
    acts = np.random.default_rng(seed).integers(0, inst.M + 1, size=(inst.T, inst.N))
    a, b = simulate(inst, placement, acts), simulate(inst, placement, acts.copy())
    assert a.total_profit == b.total_profit
    for name in ("next_location", "next_battery_kwh", "passengers", "profit", "kind", "refused"):
        assert np.array_equal(a.stacked(name), b.stacked(name))
    # the trajectory chains: each step starts where the previous one ended
    assert np.array_equal(a.location[1:], a.stacked("next_location")[:-1])
    assert np.array_equal(a.battery_kwh[1:], a.stacked("next_battery_kwh")[:-1])


# --------------------------------------------------------------------------- hand cases


def test_two_vertiports_two_aircraft_step():
    # aircraft 0 flies 1 -> 2 with 3 of 3 passengers; aircraft 1 recharges from 80 kWh
    inst = tiny_instance(demand={(1, 2): 3, (2, 1): 6}, price=0.25)
    out = step(inst, 0, np.array([1, 2]), np.array([140.0, 80.0]), np.array([2, 0]))
    assert out.kind.tolist() == [FLIGHT, RECHARGE_KIND]
    assert out.next_location.tolist() == [2, 2]
    assert out.next_battery_kwh == pytest.approx([112.0, 140.0], abs=1e-9)
    assert out.passengers.tolist() == [3, 0]
    assert out.revenue == pytest.approx([144.0, 0.0])  # 4 $/pax-mi * 3 pax * 12 mi
    assert out.operating_cost == pytest.approx([60.0, 0.0])  # 1 $/seat-mi * 5 seats * 12 mi
    assert out.charging_cost == pytest.approx([0.0, 15.0])  # 60 kWh * 0.25 $/kWh
    assert out.profit == pytest.approx([84.0, -15.0])
    assert out.total_profit == pytest.approx(69.0, abs=1e-9)
    assert out.remaining_demand[1, 2] == 0 and out.remaining_demand[2, 1] == 6


def test_priority_splits_demand_in_aircraft_order():
    inst = tiny_instance(pads=(2, 2), demand={(1, 2): 6})
    out = step(inst, 0, np.array([1, 1]), np.array([140.0, 140.0]), np.array([2, 2]))
    assert out.passengers.tolist() == [4, 2]
    assert out.profit == pytest.approx([4 * 4 * 12 - 60.0, 2 * 4 * 12 - 60.0])  # 132, 36
    assert out.total_profit == pytest.approx(168.0, abs=1e-9)


def test_flight_refused_for_battery():
    inst = tiny_instance(demand={(1, 2): 4})
    # 27.9 kWh < 28 kWh needed: refused; exactly 28 kWh (within 1e-9) is enough
    out = step(inst, 0, np.array([1, 1]), np.array([27.9, 28.0]), np.array([2, 2]))
    assert out.kind.tolist() == [WAIT, FLIGHT]
    assert out.refused.tolist() == [REFUSED_INVALID, REFUSED_NONE]
    assert out.next_location.tolist() == [1, 2]
    assert out.next_battery_kwh == pytest.approx([27.9, 0.0], abs=1e-9)
    # the refused aircraft takes no passengers, so aircraft 1 gets all 4
    assert out.passengers.tolist() == [0, 4]
    assert out.profit == pytest.approx([0.0, 16 * 12 - 60.0])
    assert out.total_profit == pytest.approx(132.0, abs=1e-9)


def test_battery_drained_exactly_stays_at_zero():
    # three 20-mile legs use 3 * 46.67 kWh = 140 kWh; float round-off must not go below 0
    inst = tiny_instance(miles=20.0, N=1)
    loc, bat = np.array([1]), np.array([140.0])
    for _ in range(3):
        out = step(inst, 0, loc, bat, np.array([3 - loc[0]]))
        assert out.kind.tolist() == [FLIGHT]
        loc, bat = out.next_location, out.next_battery_kwh
    assert bat.tolist() == [0.0]
    out = step(inst, 0, loc, bat, np.array([3 - loc[0]]))  # empty: refused
    assert out.refused.tolist() == [REFUSED_INVALID]
    out = step(inst, 0, loc, bat, np.array([0]))  # recharge buys the full 140 kWh
    assert out.charging_cost == pytest.approx([140.0 * 0.25])


def test_highest_numbered_flight_refused_at_full_pad():
    # vertiport 2 has 2 pads, aircraft 2 stays there; aircraft 0 and 1 both fly 1 -> 2
    inst = tiny_instance(pads=(2, 2), demand={(1, 2): 6}, N=3)
    out = step(inst, 0, np.array([1, 1, 2]), np.full(3, 140.0), np.array([2, 2, 2]))
    assert out.kind.tolist() == [FLIGHT, WAIT, WAIT]
    assert out.refused.tolist() == [REFUSED_NONE, REFUSED_PADS, REFUSED_NONE]
    assert out.next_location.tolist() == [2, 1, 2]
    assert out.passengers.tolist() == [4, 0, 0]
    assert out.total_profit == pytest.approx(4 * 4 * 12 - 60.0, abs=1e-9)  # 132
    assert out.remaining_demand[1, 2] == 2
    # if aircraft 2 leaves vertiport 2 in the same step, both flights fit
    out = step(inst, 0, np.array([1, 1, 2]), np.full(3, 140.0), np.array([2, 2, 1]))
    assert out.kind.tolist() == [FLIGHT, FLIGHT, FLIGHT]
    assert out.passengers.tolist() == [4, 2, 0]
    assert out.total_profit == pytest.approx(132.0 + 36.0 - 60.0, abs=1e-9)  # 108


def test_two_full_vertiports_swap_aircraft():
    # one pad each, both occupied: a swap fits the end-of-step occupancy and is allowed
    inst = tiny_instance(pads=(1, 1), demand={(1, 2): 3, (2, 1): 6})
    out = step(inst, 0, np.array([1, 2]), np.full(2, 140.0), np.array([2, 1]))
    assert out.kind.tolist() == [FLIGHT, FLIGHT]
    assert out.next_location.tolist() == [2, 1]
    assert out.passengers.tolist() == [3, 4]
    assert out.profit == pytest.approx([3 * 48 - 60.0, 4 * 48 - 60.0])  # 84, 132
    assert out.total_profit == pytest.approx(216.0, abs=1e-9)
    # one-way into the full vertiport is refused
    out = step(inst, 0, np.array([1, 2]), np.full(2, 140.0), np.array([2, 2]))
    assert out.refused.tolist() == [REFUSED_PADS, REFUSED_NONE]
    assert out.total_profit == 0.0


def test_wait_and_recharge_at_full_battery_cost_nothing():
    inst = tiny_instance(demand={(1, 2): 4})
    out = step(inst, 0, np.array([1, 2]), np.full(2, 140.0), np.array([1, 0]))
    assert out.kind.tolist() == [WAIT, RECHARGE_KIND]
    assert out.total_profit == 0.0
    assert np.array_equal(out.next_location, [1, 2])


def test_bad_actions_are_rejected():
    inst = tiny_instance()
    with pytest.raises(ValueError, match="0..2"):
        step(inst, 0, np.array([1, 2]), np.full(2, 140.0), np.array([3, 0]))
    with pytest.raises(ValueError, match="shape"):
        step(inst, 0, np.array([1, 2]), np.full(2, 140.0), np.array([1]))


# --------------------------------------------------------------------------- step_batch

_OUTCOME_FIELDS = ("kind", "refused", "next_location", "next_battery_kwh", "passengers", "miles",
                   "energy_bought_kwh", "revenue", "operating_cost", "charging_cost",
                   "remaining_demand")


def _bits(x: np.ndarray) -> bytes:
    """An array's dtype, shape and bytes: equal only when equal bit for bit."""
    x = np.ascontiguousarray(x)
    return str(x.dtype).encode() + str(x.shape).encode() + x.tobytes()


@PROPS
@given(inst=instances, seed=st.integers(0, 2**32 - 1), B=st.integers(1, 12),
       own_demand=st.booleans())
def test_step_batch_equals_step_row_by_row(inst: Instance, seed: int, B: int, own_demand: bool):
    """Every row of step_batch is step on that row's state, bit for bit (all fields, the
    step's total profit too), with the instance's demand or one demand per row."""
    rng = np.random.default_rng(seed)
    t = int(rng.integers(inst.T))
    states = [random_state(inst, rng) for _ in range(B)]
    loc = np.stack([s[0] for s in states])
    bat = np.stack([s[1] for s in states])
    acts = np.stack([random_actions(inst, rng, loc[b]) for b in range(B)])
    demand = rng.integers(0, 12, size=(B, inst.M + 1, inst.M + 1)) if own_demand else None
    batch = step_batch(inst, t, loc, bat, acts, demand)
    totals = batch.total_profit
    for b in range(B):
        one = step(inst, t, loc[b], bat[b], acts[b], None if demand is None else demand[b])
        row = batch.row(b)
        for f in _OUTCOME_FIELDS:
            assert _bits(getattr(row, f)) == _bits(getattr(one, f)), (b, f)
        assert totals[b] == one.total_profit  # the same summation, not only close


def test_step_batch_resolves_pads_per_row():
    """Two states of the tiny case: one fits, one is over the pads at vertiport 2 and
    drops its highest-numbered flight, as step does."""
    inst = tiny_instance(pads=(2, 1), demand={(1, 2): 3})
    loc = np.array([[1, 2], [1, 1]])
    bat = np.full((2, 2), 140.0)
    acts = np.array([[2, 1], [2, 2]])  # row 0: swap; row 1: both to vertiport 2 (1 pad)
    out = step_batch(inst, 0, loc, bat, acts)
    assert out.kind.tolist() == [[FLIGHT, FLIGHT], [FLIGHT, WAIT]]
    assert out.refused.tolist() == [[REFUSED_NONE, REFUSED_NONE], [REFUSED_NONE, REFUSED_PADS]]
    assert out.passengers.tolist() == [[3, 0], [3, 0]]


def test_step_batch_rejects_bad_shapes_and_codes():
    inst = tiny_instance()
    loc = np.array([[1, 2]])
    bat = np.full((1, 2), 140.0)
    with pytest.raises(ValueError, match="shape"):
        step_batch(inst, 0, loc, bat, np.array([1, 2]))
    with pytest.raises(ValueError, match="0..2"):
        step_batch(inst, 0, loc, bat, np.array([[3, 1]]))
    with pytest.raises(ValueError, match="demand must have shape"):
        step_batch(inst, 0, loc, bat, np.array([[1, 2]]), np.zeros((2, 3, 3), dtype=np.int64))
