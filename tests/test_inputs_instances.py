"""Instance building: SPEC section 8 schema, R_f rule, steps wrapping past midnight."""

import jsonschema
import numpy as np
import pandas as pd
import pytest

from deepdispatch.inputs.common import InputError, bin_labels
from deepdispatch.inputs.instances import build_instance
from deepdispatch.instance import Instance, instance_schema

AIRCRAFT = {"capacity": 4, "seats": 5, "battery_kwh": 140.0, "range_miles": 60.0,
            "cruise_mph": 150.0}
ECON = {"fare_per_passenger_mile": 4.0, "cost_per_seat_mile": 1.0}


def _tables():
    vps = pd.DataFrame({"id": [1, 2, 3], "icao": ["KAAA", "KBBB", "KCCC"], "name": ["A", "B", "C"],
                        "lat": [37.0, 37.2, 37.4], "lon": [-122.0, -121.8, -121.6],
                        "county_fips": ["1", "2", "3"]})  # fmt: skip
    pairs = [(j, k) for j in (1, 2, 3) for k in (1, 2, 3) if j != k]
    miles = {(1, 2): 20.0, (2, 1): 20.0, (1, 3): 70.0, (3, 1): 70.0, (2, 3): 15.0, (3, 2): 15.0}
    routes = pd.DataFrame([{"origin": j, "destination": k, "miles": miles[(j, k)],
                            "within_range": miles[(j, k)] <= 60}
                           for j, k in pairs])  # fmt: skip
    daily_pax = {(1, 2): 48, (2, 1): 48, (1, 3): 48, (3, 1): 48, (2, 3): 0, (3, 2): 48}
    daily = pd.DataFrame([{"origin": j, "destination": k, "daily_passengers": daily_pax[(j, k)]}
                          for j, k in pairs])
    demand = pd.DataFrame([{"bin": b, "origin": j, "destination": k,
                            "passengers": daily_pax[(j, k)] // 48 + (b == 47)}
                           for j, k in pairs for b in range(48)])  # fmt: skip
    prices = pd.DataFrame({"bin": range(48), "start": bin_labels(),
                           "price_per_kwh": np.linspace(0.1, 0.57, 48)})
    return vps, routes, daily, demand, prices


def _build(M=3, start="23:00", min_daily=1, pads=3):
    vps, routes, daily, demand, prices = _tables()
    return build_instance("M3_N5_LDB", M, 5, block="LDB", block_start=start, steps=4,
                          step_minutes=30, pads=pads, vertiports=vps, routes=routes, daily=daily,
                          demand=demand, prices=prices, aircraft=AIRCRAFT, economics=ECON,
                          min_daily_demand=min_daily)


def test_instance_matches_schema_and_loads():
    data = _build()
    jsonschema.validate(data, instance_schema())
    inst = Instance.from_dict(data)
    assert inst.M == 3 and inst.N == 5 and inst.T == 4 and inst.pads.tolist() == [0, 3, 3, 3]


def test_feasible_set_drops_long_and_demandless_routes():
    data = _build()
    # (1,3)/(3,1) are 70 mi > range; (2,3) has no daily demand
    assert [(r["origin"], r["destination"]) for r in data["routes"]] == [(1, 2), (2, 1), (3, 2)]
    assert [(r["origin"], r["destination"]) for r in _build(min_daily=0)["routes"]] \
        == [(1, 2), (2, 1), (2, 3), (3, 2)]


def test_steps_wrap_past_midnight_with_prices_and_demand():
    data = _build(start="23:00")
    assert [s["start"] for s in data["steps"]] == ["23:00", "23:30", "00:00", "00:30"]
    assert data["steps"][0]["price_per_kwh"] == pytest.approx(0.1 + 46 * 0.01)
    assert data["steps"][2]["price_per_kwh"] == pytest.approx(0.1)
    pax = [[d["passengers"] for d in s["demand"]] for s in data["steps"]]
    assert pax == [[1, 1, 1], [2, 2, 2], [1, 1, 1], [1, 1, 1]]  # bin 47 carries one extra


def test_subnetwork_uses_first_M_vertiports():
    data = _build(M=2)
    assert [v["id"] for v in data["vertiports"]] == [1, 2]
    assert [(r["origin"], r["destination"]) for r in data["routes"]] == [(1, 2), (2, 1)]


def test_pads_of_each_vertiport():
    data = _build(pads=[2, 1, 4])
    assert [v["pads"] for v in data["vertiports"]] == [2, 1, 4]
    assert list(Instance.from_dict(data).pads[1:]) == [2, 1, 4]
    assert {v["pads"] for v in _build()["vertiports"]} == {3}  # one number: every vertiport's
    with pytest.raises(InputError, match=r"pads \[2, 1\] name 2 vertiports, the case has M = 3"):
        _build(pads=[2, 1])
