"""Mode choice: estimation on statsmodels' data, values of time, shares."""

import math

import pandas as pd
import pytest

from deepdispatch.inputs import InputError
from deepdispatch.inputs.modechoice import (
    config_coefficients,
    estimate_coefficients,
    income_classes,
    mode_shares,
    trip_attributes,
    values_of_time,
)

ATT = {
    "road_circuity": 1.2,
    "car": {"cost_per_mile_usd": 0.5, "speed_mph": 30, "ovt_min": 5},
    "transit": {"fare_usd": 6.0, "speed_mph": 20, "access_egress_min": 20, "wait_min": 10,
                "transfers": 1, "transfer_wait_min": 10},
    "evtol": {"access_egress_min": 30, "processing_min": 10},
}  # fmt: skip
CFG = {"source": "config", "citation": "test values",
       "values": {"ivt_per_min": -0.01, "ovt_per_min": -0.05, "cost_per_usd_low": -0.04,
                  "cost_per_usd_mid": -0.03, "cost_per_usd_high": -0.02}}  # fmt: skip


def test_estimation_is_deterministic_and_has_standard_errors():
    a, b = estimate_coefficients(), estimate_coefficients()
    pd.testing.assert_frame_equal(a, b)
    c = a.set_index("term")
    assert (c.loc[["ivt_per_min", "ovt_per_min", "cost_per_usd_low", "cost_per_usd_mid",
                   "cost_per_usd_high"], "coef"] < 0).all()
    assert (c["se"] > 0).all()
    assert a.attrs["n_obs"] == 210


def test_values_of_time_formula():
    v = values_of_time(config_coefficients(CFG)).set_index("income_class")
    assert v.loc["low", "vot_ivt_usd_per_h"] == pytest.approx(60 * 0.01 / 0.04)  # $15/h
    assert v.loc["high", "vot_ovt_usd_per_h"] == pytest.approx(60 * 0.05 / 0.02)  # $150/h


def test_config_coefficients_need_a_citation():
    with pytest.raises(InputError, match="citation"):
        config_coefficients({**CFG, "citation": ""})


def test_trip_attributes_of_a_20_mile_pair():
    a = trip_attributes(20.0, ATT, fare_per_mile=4.0, cruise_mph=150.0)
    assert a["car"]["cost_usd"] == pytest.approx(12.0) \
        and a["car"]["ivt_min"] == pytest.approx(48.0)
    assert a["transit"]["ovt_min"] == 40 and a["transit"]["ivt_min"] == pytest.approx(72.0)
    assert a["evtol"]["cost_usd"] == 80.0 and a["evtol"]["ivt_min"] == pytest.approx(8.0)


def _trips(fare_per_mile):
    """mode_shares' trip settings: ATT, no ASCs, no transfer penalty, 150 mph."""
    return {"att": ATT, "applied_asc": {}, "transfer_penalty_ovt_minutes": 0.0,
            "fare_per_mile": fare_per_mile, "cruise_mph": 150.0}


def test_shares_match_a_hand_computed_logit():
    pairs = pd.DataFrame({"residence_fips": ["06085"], "workplace_fips": ["06001"],
                          "miles": [20.0]})
    s = mode_shares(pairs, config_coefficients(CFG), {"06085": "high"}, **_trips(4.0)).iloc[0]
    v_car = -0.02 * 12 - 0.01 * 48 - 0.05 * 5
    v_tr = -0.02 * 6 - 0.01 * 72 - 0.05 * 40
    v_ev = -0.02 * 80 - 0.01 * 8 - 0.05 * 40
    den = math.exp(v_car) + math.exp(v_tr) + math.exp(v_ev)
    assert s["share_evtol"] == pytest.approx(math.exp(v_ev) / den)
    assert s["share_car"] + s["share_transit"] + s["share_evtol"] == pytest.approx(1.0)


def test_share_falls_with_fare_and_income_class_matters():
    pairs = pd.DataFrame({"residence_fips": ["a", "b"], "workplace_fips": ["b", "a"],
                          "miles": [30.0, 30.0]})
    coef = config_coefficients(CFG)
    cheap = mode_shares(pairs, coef, {"a": "low", "b": "high"}, **_trips(2.0))
    dear = mode_shares(pairs, coef, {"a": "low", "b": "high"}, **_trips(4.0))
    assert (dear["share_evtol"] < cheap["share_evtol"]).all()
    # high income less cost-sensitive
    assert dear["share_evtol"].iloc[1] > dear["share_evtol"].iloc[0]


def test_complete_incomes_rescales_the_other_vintage_to_saipe():
    """A county without a SAIPE row gets its ACS income x the mean SAIPE / ACS ratio of the
    counties in both (here 1.1 and 1.2 -> 1.15); counties with a row keep it."""
    from deepdispatch.inputs.modechoice import complete_incomes

    saipe = pd.DataFrame({"fips": ["06001", "06085"],
                          "median_household_income_usd": [110.0, 120.0]})
    acs = pd.DataFrame({"fips": ["06001", "06085", "06041"],
                        "median_household_income_usd": [100.0, 100.0, 1000.0]})
    same, none = complete_incomes(saipe, acs, ["06085", "06001"], "acs.csv")
    assert none is None and same is saipe
    out, rec = complete_incomes(saipe, acs, ["06085", "06041", "06001"], "acs.csv")
    assert rec["counties"] == ["06041"] and rec["ratio"] == pytest.approx(1.15) \
        and rec["matched_on"] == ["06001", "06085"]
    assert out.set_index("fips")["median_household_income_usd"].to_dict() \
        == {"06001": 110.0, "06085": 120.0, "06041": 1150.0}
    with pytest.raises(InputError, match=r"acs.csv: no row for county 06055"):
        complete_incomes(saipe, acs, ["06055"], "acs.csv")
    with pytest.raises(InputError, match="shares no county with the SAIPE table"):
        complete_incomes(saipe, acs[acs.fips == "06041"], ["06041"], "acs.csv")


def test_income_classes_and_bad_income():
    ctx = pd.DataFrame({"fips": ["06077", "06001", "06085"],
                        "median_household_income_usd": [63567, 101744, 125933]})
    th = {"low_below": 80000, "high_at_or_above": 115000}
    assert income_classes(ctx, th, "ctx.csv") == {"06077": "low", "06001": "mid", "06085": "high"}
    assert income_classes(ctx, th, "ctx.csv", counties=["06085", "06001"])["06085"] == "high"
    with pytest.raises(InputError, match=r"ctx.csv: no row for county 06041 \(field "
                                         r"'median_household_income_usd'\)"):
        income_classes(ctx, th, "ctx.csv", counties=["06085", "06041"])
    ctx.loc[1, "median_household_income_usd"] = -1
    with pytest.raises(InputError, match=r"ctx.csv: field 'median_household_income_usd' on row 2"):
        income_classes(ctx, th, "ctx.csv")
