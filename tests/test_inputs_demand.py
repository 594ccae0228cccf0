"""Demand: largest-remainder rounding and daily demand per route from flows and shares."""

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from deepdispatch.inputs.demand import apportion, daily_route_demand, demand_by_step


def test_apportion_exact_small_case():
    # total 0.4+1.6+2.5+0.5 = 5.0; floors 0,1,2,0 = 3; largest fractions 0.6 (bin 1), then
    # 0.5 tie between bins 2 and 3 -> the earlier bin 2
    assert apportion(np.array([0.4, 1.6, 2.5, 0.5])).tolist() == [0, 2, 3, 0]


def test_apportion_half_rounds_up():
    assert apportion(np.array([0.25, 0.25])).tolist() == [1, 0]  # 0.5 -> 1, earlier bin


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 50, allow_nan=False), min_size=1, max_size=48))
def test_apportion_preserves_rounded_total_and_stays_within_one(xs):
    x = np.array(xs)
    n = apportion(x)
    assert n.sum() == int(np.floor(x.sum() + 0.5))
    assert (np.abs(n - x) < 1 + 1e-9).all() and (n >= 0).all()


def _tiny():
    vps = pd.DataFrame({"id": [1, 2], "icao": ["KAAA", "KBBB"], "county_fips": ["06001", "06085"]})
    flows = pd.DataFrame({"residence_fips": ["06001", "06085", "06001", "06085"],
                          "workplace_fips": ["06085", "06001", "06001", "06085"],
                          "commuters": [1000, 200, 5000, 5000]})  # fmt: skip
    shares = pd.DataFrame({"residence_fips": ["06001", "06085"],
                           "workplace_fips": ["06085", "06001"],
                           "share_evtol": [0.01, 0.02]})  # fmt: skip
    return vps, flows, shares


def test_daily_route_demand_counts_both_trip_directions():
    d = daily_route_demand(*_tiny()).set_index(["origin", "destination"])
    # 1 -> 2: Alameda residents to work (1000 x 0.01) + Santa Clara residents home (200 x 0.02)
    assert d.loc[(1, 2), "expected_home_to_work"] == pytest.approx(10.0)
    assert d.loc[(1, 2), "expected_work_to_home"] == pytest.approx(4.0)
    assert d.loc[(1, 2), "daily_passengers"] == 14
    assert d.loc[(2, 1), "expected_home_to_work"] == pytest.approx(4.0)
    assert d.loc[(2, 1), "expected_work_to_home"] == pytest.approx(10.0)


def test_demand_by_step_spreads_by_curves_and_keeps_totals():
    daily = daily_route_demand(*_tiny())
    h = np.zeros(48)
    h[14], h[15] = 0.5, 0.5
    w = np.zeros(48)
    w[34] = 1.0
    curves = pd.DataFrame({"home_to_work": h, "work_to_home": w})
    s = demand_by_step(daily, curves)
    r12 = s[(s.origin == 1) & (s.destination == 2)].set_index("bin")["passengers"]
    assert r12[14] == 5 and r12[15] == 5 and r12[34] == 4 and r12.sum() == 14
    assert s.groupby(["origin", "destination"])["passengers"].sum().tolist() \
        == daily["daily_passengers"].tolist()
