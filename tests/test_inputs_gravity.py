"""The gravity model of county commute flows (deepdispatch.inputs.gravity):
exact recovery on synthetic flows, published flows kept and missing ones modelled, named
errors, and the fit on the embedded ACS table with the embedded 2020 populations."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from deepdispatch.inputs.common import InputError
from deepdispatch.inputs.flows import FLOW_COLUMNS, read_acs
from deepdispatch.inputs.gravity import (
    GRAVITY_TERMS,
    county_centroids,
    extend_flows,
    fit_gravity,
    pair_distances,
)
from tests.conftest import REPO

FIVE = ["06085", "06081", "06001", "06077", "06013"]
TRUE = {"const": -9.0, "log_pop_residence": 0.8, "log_pop_workplace": 1.1, "log_miles": -1.6}


def _synthetic(n: int = 6, seed: int = 3):
    rng = np.random.default_rng(seed)
    fips = [f"06{k:03d}" for k in range(1, 2 * n, 2)]
    pop = pd.DataFrame({"fips": fips, "population": rng.uniform(1e5, 2e6, n).round()})
    dist = pd.DataFrame([(a, b, float(m)) for (a, b), m in zip(
        itertools.permutations(fips, 2), rng.uniform(10, 80, n * (n - 1)), strict=True)],
        columns=["residence_fips", "workplace_fips", "miles"])
    p = pop.set_index("fips")["population"]
    flows = dist.assign(commuters=np.exp(
        TRUE["const"] + TRUE["log_pop_residence"] * np.log(p.loc[dist.residence_fips].to_numpy())
        + TRUE["log_pop_workplace"] * np.log(p.loc[dist.workplace_fips].to_numpy())
        + TRUE["log_miles"] * np.log(dist.miles.to_numpy())))
    return fips, pop, dist, flows.drop(columns="miles")


def test_ppml_recovers_the_coefficients_of_exact_gravity_flows():
    fips, pop, dist, flows = _synthetic()
    intra = pd.DataFrame({"residence_fips": fips, "workplace_fips": fips,
                          "commuters": 1e9})  # ignored
    fit = fit_gravity(pd.concat([flows, intra], ignore_index=True), pop, dist)
    assert fit.n == len(flows) == 30
    for k in GRAVITY_TERMS:
        assert fit.coef[k] == pytest.approx(TRUE[k], abs=1e-6), k
    assert fit.deviance == pytest.approx(0.0, abs=1e-6) and fit.pseudo_r2 == pytest.approx(1.0)
    assert fit.fitted["expected"].to_numpy() \
        == pytest.approx(flows["commuters"].to_numpy(), rel=1e-6)


def test_a_county_with_flows_keeps_them_and_a_county_without_gets_modelled_ones():
    fips, pop, dist, flows = _synthetic()
    known, new = fips[:4], fips[4:]
    published = flows[flows.residence_fips.isin(known) & flows.workplace_fips.isin(known)].assign(
        commuters=lambda d: np.floor(d.commuters).astype(np.int64) + 7, moe90=12,
        source="acs2009_2013")
    fit = fit_gravity(published, pop, dist)
    out = extend_flows(published, fips, pop, dist, fit)
    assert list(out.columns) == FLOW_COLUMNS and len(out) == 6 * 5
    kept = out[out.source == "acs2009_2013"].merge(published,
                                                   on=["residence_fips", "workplace_fips"])
    assert len(kept) == 12 and (kept.commuters_x == kept.commuters_y).all() \
        and (kept.moe90_x == 12).all()
    modelled = out[out.source == "gravity"]
    assert len(modelled) == 30 - 12
    assert (modelled.residence_fips.isin(new) | modelled.workplace_fips.isin(new)).all()
    assert modelled.moe90.isna().all() and modelled.commuters.dtype == np.int64
    p = pop.set_index("fips")["population"]
    r = modelled.merge(dist, on=["residence_fips", "workplace_fips"]).iloc[0]
    want = fit.expected(p[r.residence_fips], p[r.workplace_fips], r.miles)
    assert r.commuters == int(np.floor(want + 0.5))
    # every pair known: nothing to model, nothing changed
    same = extend_flows(published, known, pop, dist, fit)
    assert len(same) == 12 and (same.source == "acs2009_2013").all()


def test_bad_inputs_are_named():
    fips, pop, dist, flows = _synthetic()
    with pytest.raises(InputError,
                       match=r"pop.csv: no population for county 06011 \(column 'population'\)"):
        fit_gravity(flows, pop[pop.fips != "06011"], dist, where="pop.csv")
    with pytest.raises(InputError,
                       match="county 06001: population '0.0', expected a positive number"):
        fit_gravity(flows,
                    pop.assign(population=np.where(pop.fips == "06001", 0.0, pop.population)), dist)
    with pytest.raises(InputError, match="column 'population' missing"):
        fit_gravity(flows, pop.rename(columns={"population": "pop"}), dist)
    with pytest.raises(InputError, match="no distance for county pair 06001 -> 06003"):
        fit_gravity(flows, pop, dist.iloc[1:])
    with pytest.raises(InputError, match="distance of 06001 -> 06003 is 0.0, expected > 0 miles"):
        fit_gravity(flows, pop,
                    dist.assign(miles=np.where(np.arange(len(dist)) == 0, 0.0, dist.miles)))
    with pytest.raises(InputError,
                       match="4 inter-county flows; the gravity model needs more than 4"):
        fit_gravity(flows.iloc[:4], pop, dist)


@pytest.fixture(scope="module")
def embedded():
    pop = pd.read_csv(REPO / "resources/county_population_2020.csv", comment="#",
                      dtype={"fips": str})
    pop = pop.rename(columns={"population_2020": "population"})
    flows = read_acs(REPO / "resources/acs_2009_2013_county_flows.csv", FIVE)
    return pop, flows


def test_fit_on_the_embedded_flows_and_populations(embedded):
    pop, flows = embedded
    assert len(pop) == pop.fips.nunique() and set(FIVE) <= set(pop.fips)
    cent = county_centroids(FIVE + ["06041"])
    assert list(cent.fips) == FIVE + ["06041"]
    assert cent.lat.between(36.5, 38.5).all() and cent.lon.between(-123.0, -121.0).all()
    dist = pair_distances(cent).set_index(["residence_fips", "workplace_fips"])["miles"]
    assert dist[("06001", "06013")] == pytest.approx(dist[("06013", "06001")])
    assert 10 < dist[("06001", "06013")] < 30  # Alameda and Contra Costa are neighbours
    fit = fit_gravity(flows, pop, pair_distances(cent))
    assert fit.n == 20  # the ordered pairs of distinct study counties
    assert fit.coef["log_miles"] < 0 < fit.coef["log_pop_workplace"] \
        and fit.coef["log_pop_residence"] > 0
    assert 0 < fit.pseudo_r2 < 1
    with pytest.raises(InputError, match="no county 06999"):
        county_centroids(["06001", "06999"])
