"""The study regime: parameters applied to the inputs tables, their checks, and
the fit recovering known parameters on a synthetic instance set."""

import json

import numpy as np
import pandas as pd
import pytest

from deepdispatch.config import ConfigError, load_config
from deepdispatch.inputs.calibrate import (
    FitSettings,
    RegimeBuilder,
    _structure,
    fit_regime,
    residual_table,
    score_regime,
    solve_value,
    solve_values,
)
from deepdispatch.inputs.common import InputError, bin_labels
from deepdispatch.inputs.demand import apportion
from deepdispatch.inputs.instances import build_instance
from deepdispatch.inputs.prices import price_table
from deepdispatch.inputs.regime import (
    RegimeParameters,
    demand_groups,
    load_fit,
    route_group,
)

AIRCRAFT = {"capacity": 4, "seats": 5, "battery_kwh": 140.0, "range_miles": 60.0,
            "cruise_mph": 150.0}
ECON = {"fare_per_passenger_mile": 4.0, "cost_per_seat_mile": 1.0}
SUPPLIERS = {
    "known": {"supplier": "K", "schedule": "tou", "source_url": "",
              "effective_date": None, "status": "",
              "periods": [{"name": "peak", "hours": [["16:00", "21:00"]], "price_per_kwh": 0.40},
                          {"name": "off", "hours": [["00:00", "16:00"], ["21:00", "24:00"]],
                           "price_per_kwh": 0.20}]},
    "hidden": {"supplier": "H", "schedule": "tou", "source_url": "",
               "effective_date": None, "status": "",
               "periods": [{"name": "day", "hours": [["06:00", "18:00"]], "price_per_kwh": None},
                           {"name": "night", "hours": [["00:00", "06:00"], ["18:00", "24:00"]],
                            "price_per_kwh": None}]},
}  # fmt: skip
MILES = {(1, 2): 20.0, (1, 3): 25.0, (2, 3): 15.0, (1, 4): 30.0, (2, 4): 58.0, (3, 4): 18.0}


def _tables():
    vps = pd.DataFrame({"id": [1, 2, 3, 4], "icao": ["KAAA", "KBBB", "KCCC", "KDDD"],
                        "name": list("ABCD"), "lat": [37.0, 37.2, 37.4, 37.6], "lon": [-122.0] * 4,
                        "county_fips": ["1", "2", "3", "4"]})  # fmt: skip
    pairs = [(j, k) for j in range(1, 5) for k in range(1, 5) if j != k]
    miles = {**MILES, **{(k, j): v for (j, k), v in MILES.items()}}
    routes = pd.DataFrame([{"origin": j, "destination": k, "miles": miles[(j, k)],
                            "within_range": miles[(j, k)] <= 60}
                           for j, k in pairs])  # fmt: skip
    rng = np.random.default_rng(3)
    rows = []
    for j, k in pairs:
        base = rng.uniform(0.2, 3.0)
        for b in range(48):
            rows.append({"bin": b, "start": bin_labels()[b], "origin": j, "destination": k,
                         "expected": base * (1.5 if 30 <= b < 38 else 0.6)})  # fmt: skip
    demand = pd.DataFrame(rows)
    parts = []
    for _, part in demand.groupby(["origin", "destination"], sort=False):
        parts.append(apportion(part["expected"].to_numpy()))
    demand["passengers"] = np.concatenate(parts)
    daily = demand.groupby(["origin", "destination"], as_index=False).agg(
        expected_daily=("expected", "sum"), daily_passengers=("passengers", "sum"))  # fmt: skip
    prices = price_table(SUPPLIERS)
    return {"vertiports": vps, "routes": routes, "daily": daily, "demand": demand, "prices": prices}


def _cases(Ms=(3, 4), Ns=(2, 4), blocks=(("EVE", "16:00"),)):
    return [{"case": f"M{m}_N{n}_{b}", "M": m, "N": n, "block": b, "block_start": s,
             "steps": 4, "step_minutes": 30, "pads": -(-n // 2)}
            for m in Ms for n in Ns for b, s in blocks]  # fmt: skip


def _builder(**kw):
    return RegimeBuilder(_cases(**kw), _tables(), aircraft=AIRCRAFT, economics=ECON,
                         min_daily_demand=1, suppliers=SUPPLIERS, base_size=3)  # fmt: skip


def _settings(**kw):
    base = dict(demand_bounds=(0.25, 4.0), route_length_bounds=(0.9, 1.1), range_bounds=None,
                price_supplier="hidden", price_bounds=(0.1, 0.5), passes=2, grid=5, refine=0,
                time_limit_s=60)  # fmt: skip
    return FitSettings(**{**base, **kw})


def test_groups_follow_the_highest_vertiport():
    assert route_group(1, 3, 3) == "base" and route_group(4, 2, 3) == "v4" \
        and route_group(5, 4, 3) == "v5"
    assert demand_groups(5, 3) == ["base", "v4", "v5"]


def test_neutral_parameters_give_the_default_tables_and_instances_byte_for_byte():
    b = _builder()
    t = b.tables
    neutral = RegimeParameters.neutral(b.blocks, b.groups)
    got = b.instances(neutral, list(b.cases))
    for cid, c in b.cases.items():
        plain = build_instance(**c, vertiports=t["vertiports"], routes=t["routes"],
                               daily=t["daily"], demand=t["demand"], prices=t["prices"],
                               aircraft=AIRCRAFT, economics=ECON, min_daily_demand=1)  # fmt: skip
        assert json.dumps(got[cid]) == json.dumps(plain)


def test_a_multiplier_scales_its_group_only_and_keeps_integers_within_one():
    b = _builder()
    p = RegimeParameters.neutral(b.blocks, b.groups).with_value(("demand", "EVE", "v4"), 3.0)
    out = b.block_inputs(p, "EVE")
    d0 = b.tables["demand"].set_index(["origin", "destination", "bin"]).sort_index()
    d1 = out["demand"].set_index(["origin", "destination", "bin"]).sort_index()
    touches4 = (d0.index.get_level_values(0) == 4) | (d0.index.get_level_values(1) == 4)
    assert (d1.loc[~touches4, "passengers"] == d0.loc[~touches4, "passengers"]).all()
    assert np.allclose(d1.loc[touches4, "expected"], 3.0 * d0.loc[touches4, "expected"])
    assert (abs(d1["passengers"] - d1["expected"]) < 1).all()
    totals = d1.groupby(level=[0, 1])["passengers"].sum()
    daily = out["daily"].set_index(["origin", "destination"])["daily_passengers"]
    assert (totals == daily.loc[totals.index]).all()


def test_length_factor_scales_routes_and_drops_those_beyond_range():
    b = _builder()
    p = RegimeParameters.neutral(b.blocks, b.groups).with_value(("route_length_factor",), 1.05)
    r = b.block_inputs(p, "EVE")["routes"].set_index(["origin", "destination"])
    assert r.loc[(1, 2), "miles"] == pytest.approx(21.0)
    assert not r.loc[(2, 4), "within_range"]  # 58 mi x 1.05 > 60 mi
    inst = b.instances(p, ["M4_N2_EVE"])["M4_N2_EVE"]
    assert (2, 4) not in {(x["origin"], x["destination"]) for x in inst["routes"]}


def test_range_factor_stretches_the_range_at_the_same_battery():
    b = _builder()
    p = RegimeParameters.neutral(b.blocks, b.groups).with_value(("range_factor",), 1.1)
    out = b.block_inputs(p, "EVE")
    assert out["aircraft"]["range_miles"] == pytest.approx(66.0) \
        and out["aircraft"]["battery_kwh"] == 140.0
    far = p.with_value(("route_length_factor",), 1.1)  # 58 mi x 1.1 = 63.8 mi <= 66 mi
    assert far.range_factor == 1.1 and b.block_inputs(far, "EVE")["routes"] \
        .set_index(["origin", "destination"]).loc[(2, 4), "within_range"]
    inst = b.instances(p, ["M4_N2_EVE"])["M4_N2_EVE"]
    assert inst["aircraft"]["range_miles"] == pytest.approx(66.0)


def test_implied_prices_join_the_mean():
    b = _builder()
    p = RegimeParameters(b.start(_settings()).demand, price_supplier="hidden",
                         prices={"day": 0.10, "night": 0.30})
    prices = b.block_inputs(p, "EVE")["prices"].set_index("start")["price_per_kwh"]
    assert prices["12:00"] == pytest.approx((0.20 + 0.10) / 2)  # known off-peak, hidden day
    assert prices["17:00"] == pytest.approx((0.40 + 0.10) / 2)  # known peak, hidden day
    assert prices["19:00"] == pytest.approx((0.40 + 0.30) / 2)  # known peak, hidden night


def test_start_point_is_the_default_regime():
    b = _builder()
    start = b.start(_settings())
    assert start.prices == {
        "day": pytest.approx(b.tables["prices"]["price_per_kwh"][12:36].mean(), abs=1e-6),
        "night": pytest.approx(
            b.tables["prices"]["price_per_kwh"][list(range(12)) + list(range(36, 48))].mean(),
            abs=1e-6)}  # fmt: skip


@pytest.mark.parametrize(
    ("data", "msg"),
    [
        ({"demand": {"EVE": {"base": 1.0}}, "route_length_factor": 1.0, "range_factor": 1.0,
          "price_supplier": None, "prices": {}},
         "missing group 'v4'"),
        ({"demand": {"EVE": {"base": 1.0, "v4": -2.0}}, "route_length_factor": 1.0,
          "range_factor": 1.0, "price_supplier": None, "prices": {}},
         "demand.EVE.v4: -2.0 must be a finite number > 0"),
        ({"demand": {"EVE": {"base": 1.0, "v4": 1.0, "v9": 1.0}}, "route_length_factor": 1.0,
          "range_factor": 1.0, "price_supplier": None, "prices": {}}, "unknown group 'v9'"),
        ({"demand": {"EVE": {"base": 1.0, "v4": 1.0}}, "route_length_factor": 0.0,
          "range_factor": 1.0, "price_supplier": None, "prices": {}},
         "route_length_factor: 0.0 must be"),
        ({"demand": {"EVE": {"base": 1.0, "v4": 1.0}}, "route_length_factor": 1.0,
          "range_factor": 1.0, "price_supplier": "hidden", "prices": {"day": 0.2}},
         "missing period 'night'"),
        ({"demand": {"EVE": {"base": 1.0, "v4": 1.0}}, "route_length_factor": 1.0,
          "range_factor": 1.0, "price_supplier": "known", "prices": {}},
         "has no period without a price"),
        ({"demand": {}, "route_length_factor": 1.0, "range_factor": 1.0, "price_supplier": None,
          "prices": {}}, "missing block 'EVE'"),
    ],
)  # fmt: skip
def test_bad_parameters_are_refused_by_name(data, msg):
    with pytest.raises(InputError, match=msg.replace(".", r"\.").replace("(", r"\(")):
        RegimeParameters.from_dict(data, ["EVE"], ["base", "v4"], SUPPLIERS)


def _config_with(tmp_path, section):
    path = tmp_path / "regime.yaml"
    path.write_text(json.dumps({"study_regime": section}))
    return path


def test_config_schema_refuses_negative_and_missing_groups(repo, tmp_path):
    good = {"demand": {b: {"base": 1.0, "v4": 1.0, "v5": 1.0} for b in ("HDB", "MDB", "LDB")},
            "route_length_factor": 1.0, "range_factor": 1.0, "price_supplier": None,
            "prices": {}}  # fmt: skip
    load_config(repo / "config/config.yaml", _config_with(tmp_path, {"parameters": good}))
    bad = json.loads(json.dumps(good))
    bad["demand"]["MDB"]["v4"] = -1.0
    with pytest.raises(ConfigError, match=r"study_regime\.parameters"):
        load_config(repo / "config/config.yaml", _config_with(tmp_path, {"parameters": bad}))
    missing = json.loads(json.dumps(good))
    del missing["demand"]["LDB"]["v5"]
    with pytest.raises(ConfigError,
                       match=r"study_regime\.parameters\.demand\.LDB: missing group 'v5'"):
        load_config(repo / "config/config.yaml", _config_with(tmp_path, {"parameters": missing}))
    with pytest.raises(ConfigError, match=r"study_regime\.fit\.price_supplier: 'nope'"):
        load_config(repo / "config/config.yaml",
                    _config_with(tmp_path, {"fit": {"price_supplier": "nope"}}))


def test_fit_recovers_known_parameters_on_a_synthetic_set():
    b = _builder()
    settings = _settings(passes=2)  # the second pass reaches the truth; a third repeats it
    truth = (b.start(settings).with_value(("prices", "day"), 0.3)
             .with_value(("demand", "EVE", "base"), 2.0).with_value(("demand", "EVE", "v4"), 2.0)
             .with_value(("route_length_factor",), 1.05))  # fmt: skip
    targets = score_regime(b, {c: 1.0 for c in b.cases}, truth, settings).implied
    assert len(set(targets.values())) == len(targets)  # the cases tell the parameters apart
    res = fit_regime(b, targets, settings)
    assert res.objective == pytest.approx(0.0, abs=1e-12)
    assert res.start_objective > 1e-4
    got = res.parameters
    assert got.demand["EVE"]["base"] == pytest.approx(2.0) \
        and got.demand["EVE"]["v4"] == pytest.approx(2.0)
    assert got.route_length_factor == pytest.approx(1.05) \
        and got.prices["day"] == pytest.approx(0.3)
    # the night price prices no step of the block: never scored
    assert res.trace["cases"].tolist()[-1] == 0
    table = residual_table(res, targets, b.cases, 0.05)
    assert table["within_tolerance"].all() and (table["implied_rel_error"].abs() < 1e-9).all()
    assert list(res.trace.columns) == ["pass", "coordinate", "value", "cases", "objective",
                                       "solves"]


def test_one_flow_model_per_case_gives_every_demand_trial_the_full_solve_optimum():
    """A demand or price coordinate's trials of one case share a flow model, re-solved with
    each trial's demand and prices: the profits are those of a full solve of each instance."""
    b = _builder()
    start = b.start(_settings())
    trials = [start.with_value(("demand", "EVE", "base"), v) for v in (0.5, 1.0, 2.0, 4.0)]
    for cid in b.cases:
        dicts = [b.instances(t, [cid])[cid] for t in trials]
        assert len({_structure(d) for d in dicts}) == 1  # the trials differ in demand only
        texts = [json.dumps(d, sort_keys=True) for d in dicts]
        want = [solve_value((t, 60.0)) for t in texts]
        assert len(set(want)) == len(want)  # every trial has an optimum of its own
        got = solve_values((_structure(dicts[0]), texts, 60.0))
        assert got == pytest.approx(want, abs=1e-6)
        # once more in reverse order, from the model the first call left in this process
        assert solve_values((_structure(dicts[0]), texts[::-1], 60.0)) \
            == pytest.approx(want[::-1], abs=1e-6)
    # a price coordinate's trials share it too, re-priced for each
    cid = b.affected(("prices", "day"), start, _settings())[-1]  # one that recharges
    dicts = [b.instances(start.with_value(("prices", "day"), v), [cid])[cid]
             for v in (0.1, 0.3, 0.5)]
    assert len({_structure(d) for d in dicts}) == 1
    texts = [json.dumps(d, sort_keys=True) for d in dicts]
    want = [solve_value((t, 60.0)) for t in texts]
    assert len(set(want)) == len(want)
    assert solve_values((_structure(dicts[0]), texts, 60.0)) == pytest.approx(want, abs=1e-6)
    # a route-length trial changes the flow model itself
    other = b.instances(start.with_value(("route_length_factor",), 1.1), [cid])[cid]
    assert _structure(other) != _structure(dicts[0])


def test_fit_file_round_trip(tmp_path):
    b = _builder()
    p = b.start(_settings())
    path = tmp_path / "parameters.json"
    path.write_text(json.dumps({"parameters": p.to_dict(), "blocks": b.blocks, "groups": b.groups,
                                "base_size": 3, "suppliers": SUPPLIERS}))  # fmt: skip
    got, base, sup = load_fit(path)
    assert got == p and base == 3 and sup == SUPPLIERS
    path.write_text(json.dumps({"parameters": p.to_dict()}))
    with pytest.raises(InputError, match="missing key 'blocks'"):
        load_fit(path)
