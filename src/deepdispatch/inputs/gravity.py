"""A gravity model of county-to-county commute flows, for counties the published table lacks.

The embedded flows (:mod:`.flows`, ACS 2009-2013) cover the five study counties only. A
network with vertiports in other counties (the scale grid) needs flows for
every pair it touches; they are modelled, and recorded as an extrapolation:

    F_ij ~ Poisson,  log E[F_ij] = b0 + b_res log P_i + b_work log P_j + b_dist log d_ij

for residence county i != workplace county j, with P the county population and d the
geodesic distance (statute miles) between the counties' centroids. The coefficients are
fitted by Poisson pseudo-maximum likelihood (PPML; Santos Silva and Tenreyro 2006, the
standard estimator of gravity equations: consistent under heteroskedasticity, zero flows
allowed) with statsmodels' GLM (Poisson family, log link) on the published inter-county
flows, with heteroskedasticity-robust (HC1) standard errors. Intra-county flows are a
different process (and no route of a network with one vertiport per county uses them);
they are neither fitted nor modelled.

:func:`extend_flows` keeps every published flow as it is and gives each ordered pair of
distinct counties without one the fitted expected flow, rounded half up to an integer,
with ``source`` ``gravity``.

Centroids: :func:`county_centroids`, from the Census cartographic boundary polygons that
plotly-geo ships (:func:`.figures.county_shapefile`; NAD83), computed in California
Albers (EPSG:3310, an equal-area projection) and returned as WGS84 degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .common import InputError, read_table
from .flows import FLOW_COLUMNS
from .network import geodesic_miles

__all__ = ["GRAVITY_TERMS", "MODELLED_SOURCE", "GravityFit", "read_population", "county_centroids",
           "pair_distances", "fit_gravity", "extend_flows", "complete_flows", "check_population"]

GRAVITY_TERMS = ("const", "log_pop_residence", "log_pop_workplace", "log_miles")
MODELLED_SOURCE = "gravity"
ALBERS_CA = "EPSG:3310"


@dataclass(frozen=True)
class GravityFit:
    """A fitted gravity model: coefficients and HC1 standard errors by term
    (:data:`GRAVITY_TERMS`), the pairs it was fitted on (``fitted``: residence_fips,
    workplace_fips, commuters, expected, miles), deviance, null deviance and
    pseudo-R^2 = 1 - deviance / null deviance."""

    coef: dict[str, float]
    se: dict[str, float]
    fitted: pd.DataFrame
    deviance: float
    null_deviance: float

    @property
    def n(self) -> int:
        """Pairs the model was fitted on."""
        return len(self.fitted)

    @property
    def pseudo_r2(self) -> float:
        """1 - deviance / null deviance; NaN when the null deviance is not positive."""
        return 1.0 - self.deviance / self.null_deviance if self.null_deviance > 0 else float("nan")

    def expected(self, pop_residence, pop_workplace, miles) -> np.ndarray:
        """E[F] for arrays of residence and workplace populations and distances (miles).

        Parameters
        ----------
        pop_residence : array_like
            Populations of the residence counties.
        pop_workplace : array_like
            Populations of the workplace counties.
        miles : array_like
            Distances between their centroids, statute miles.

        Returns
        -------
        numpy.ndarray
            The expected flows, shaped as the inputs broadcast.
        """
        c = self.coef
        return np.exp(c["const"]
                      + c["log_pop_residence"] * np.log(np.asarray(pop_residence, dtype=float))
                      + c["log_pop_workplace"] * np.log(np.asarray(pop_workplace, dtype=float))
                      + c["log_miles"] * np.log(np.asarray(miles, dtype=float)))

    def summary(self) -> dict:
        """JSON-ready record (for results/inputs/metadata.json and the report).

        Returns
        -------
        dict
            model (the equation), coef, se, pairs, deviance, null_deviance, pseudo_r2
            (rounded).
        """
        return {"model": "log E[F_ij] = const + b log P_i + b' log P_j + b'' log d_ij (PPML, HC1)",
                "coef": {k: round(v, 6) for k, v in self.coef.items()},
                "se": {k: round(v, 6) for k, v in self.se.items()},
                "pairs": self.n, "deviance": round(self.deviance, 3),
                "null_deviance": round(self.null_deviance, 3),
                "pseudo_r2": round(self.pseudo_r2, 6)}


def read_population(path) -> pd.DataFrame:
    """fips, county, population of the embedded county population file.

    Parameters
    ----------
    path : str or Path
        ``resources/county_population_2020.csv``.

    Returns
    -------
    pandas.DataFrame
        fips, county, population.

    Raises
    ------
    InputError
        Naming the file and column (:func:`check_population`).
    """
    df = read_table(path, ["fips", "county", "population_2020"], dtype={"fips": str})
    df = df.rename(columns={"population_2020": "population"})
    check_population(df, list(df["fips"]), str(path))
    return df


def check_population(population: pd.DataFrame, counties: list[str], where: str) -> pd.Series:
    """fips -> population for ``counties``.

    Parameters
    ----------
    population : pandas.DataFrame
        fips, population.
    counties : list of str
        The counties needed, 5-digit FIPS.
    where : str
        What the errors name (the file or the model).

    Returns
    -------
    pandas.Series
        Population (float) by fips, in the order of ``counties``.

    Raises
    ------
    InputError
        Naming ``where``, the column and the county when a column is missing, a county
        appears twice, one is missing or its population is not a positive number.
    """
    for col in ("fips", "population"):
        if col not in population.columns:
            raise InputError(f"{where}: column '{col}' missing (expected fips, population)")
    pop = population.assign(fips=population["fips"].astype(str)).set_index("fips")["population"]
    if pop.index.duplicated().any():
        raise InputError(f"{where}: county {pop.index[pop.index.duplicated()][0]} appears twice")
    missing = [c for c in counties if c not in pop.index]
    if missing:
        raise InputError(f"{where}: no population for county {missing[0]} (column 'population'); "
                         f"the gravity model needs every county of the network")
    out = pd.to_numeric(pop.loc[counties], errors="coerce")
    bad = out.isna() | ~(out > 0)
    if bad.any():
        c = out.index[bad.to_numpy()][0]
        raise InputError(f"{where}: county {c}: population '{pop.loc[c]}', expected a "
                         "positive number")
    return out.astype(float)


def county_centroids(fips: list[str]) -> pd.DataFrame:
    """fips, lat, lon (WGS84 degrees) of each county's polygon centroid (EPSG:3310).

    Parameters
    ----------
    fips : list of str
        The counties, 5-digit FIPS.

    Returns
    -------
    pandas.DataFrame
        fips, lat, lon, in the order of ``fips``.

    Raises
    ------
    InputError
        Naming a FIPS code the boundary file does not have.
    """
    from .figures import county_polygons  # local: matplotlib and geopandas, about 2 s

    gdf = county_polygons(list(fips))
    absent = [f for f in fips if f not in set(gdf["GEOID"])]
    if absent:
        raise InputError(f"county boundary file has no county {absent[0]} (5-digit FIPS)")
    pts = gdf.to_crs(ALBERS_CA).centroid.to_crs("EPSG:4326")
    out = pd.DataFrame({"fips": gdf["GEOID"].astype(str), "lat": pts.y.to_numpy(),
                        "lon": pts.x.to_numpy()})
    return out.set_index("fips").loc[list(fips)].reset_index()


def pair_distances(centroids: pd.DataFrame) -> pd.DataFrame:
    """residence_fips, workplace_fips, miles: geodesic distance between the centroids of
    every ordered pair of distinct counties.

    Parameters
    ----------
    centroids : pandas.DataFrame
        fips, lat, lon (:func:`county_centroids`).

    Returns
    -------
    pandas.DataFrame
        One row per ordered pair: residence_fips, workplace_fips, miles.
    """
    rows = [(a.fips, b.fips, geodesic_miles(a.lat, a.lon, b.lat, b.lon))
            for a in centroids.itertuples() for b in centroids.itertuples() if a.fips != b.fips]
    return pd.DataFrame(rows, columns=["residence_fips", "workplace_fips", "miles"])


def _design(pairs: pd.DataFrame, pop: pd.Series) -> np.ndarray:
    return np.column_stack([np.ones(len(pairs)),
                            np.log(pop.loc[pairs["residence_fips"]].to_numpy()),
                            np.log(pop.loc[pairs["workplace_fips"]].to_numpy()),
                            np.log(pairs["miles"].to_numpy())])


def _with_miles(pairs: pd.DataFrame, distances: pd.DataFrame, where: str) -> pd.DataFrame:
    out = pairs.merge(distances, on=["residence_fips", "workplace_fips"], how="left")
    if out["miles"].isna().any():
        r = out[out["miles"].isna()].iloc[0]
        raise InputError(f"{where}: no distance for county pair {r.residence_fips} -> "
                         f"{r.workplace_fips}")
    if not (out["miles"] > 0).all():
        r = out[~(out["miles"] > 0)].iloc[0]
        raise InputError(f"{where}: distance of {r.residence_fips} -> {r.workplace_fips} is "
                         f"{r.miles}, expected > 0 miles")
    return out


def fit_gravity(flows: pd.DataFrame, population: pd.DataFrame, distances: pd.DataFrame,
                where: str = "gravity model") -> GravityFit:
    """Fit the model (module docstring) to the inter-county pairs of ``flows``.

    Parameters
    ----------
    flows : pandas.DataFrame
        Columns residence_fips, workplace_fips, commuters.
    population : pandas.DataFrame
        fips, population.
    distances : pandas.DataFrame
        :func:`pair_distances`.
    where : str, default "gravity model"
        What the errors name.

    Returns
    -------
    GravityFit
        The fit.

    Raises
    ------
    InputError
        When fewer pairs than coefficients have flows, an input lacks a county, or the fit
        does not converge.
    """
    import statsmodels.api as sm  # local: about 4 s to import, only the gravity fit

    inter = flows[flows["residence_fips"] != flows["workplace_fips"]][
        ["residence_fips", "workplace_fips", "commuters"]].reset_index(drop=True)
    if len(inter) <= len(GRAVITY_TERMS):
        raise InputError(f"{where}: {len(inter)} inter-county flows; the gravity model needs more "
                         f"than {len(GRAVITY_TERMS)}")
    counties = sorted(set(inter["residence_fips"]) | set(inter["workplace_fips"]))
    pop = check_population(population, counties, where)
    inter = _with_miles(inter, distances, where)
    X = _design(inter, pop)
    y = inter["commuters"].to_numpy(dtype=float)
    res = sm.GLM(y, X, family=sm.families.Poisson()).fit(cov_type="HC1")
    if not res.converged:
        raise InputError(f"{where}: the PPML fit did not converge")
    coef = dict(zip(GRAVITY_TERMS, map(float, res.params), strict=True))
    se = dict(zip(GRAVITY_TERMS, map(float, res.bse), strict=True))
    fitted = inter.assign(expected=np.asarray(res.fittedvalues, dtype=float))
    return GravityFit(coef=coef, se=se, fitted=fitted, deviance=float(res.deviance),
                      null_deviance=float(res.null_deviance))


def extend_flows(flows: pd.DataFrame, counties: list[str], population: pd.DataFrame,
                 distances: pd.DataFrame,
                 fit: GravityFit, where: str = "gravity model") -> pd.DataFrame:
    """Flows among ``counties``, the published ones kept and the others modelled.

    Parameters
    ----------
    flows : pandas.DataFrame
        The published flows (:data:`~.flows.FLOW_COLUMNS`).
    counties : list of str
        The network's counties, 5-digit FIPS; the output's order.
    population : pandas.DataFrame
        fips, population.
    distances : pandas.DataFrame
        :func:`pair_distances`.
    fit : GravityFit
        The fitted model.
    where : str, default "gravity model"
        What the errors name.

    Returns
    -------
    pandas.DataFrame
        :data:`~.flows.FLOW_COLUMNS`: every pair ``flows`` has (published) as it is; every
        other ordered pair of distinct counties the fitted expectation rounded half up,
        moe90 missing, source ``gravity``; ordered by residence then workplace as in
        ``counties``.
    """
    have = flows[flows["residence_fips"].isin(counties) & flows["workplace_fips"].isin(counties)]
    known = set(zip(have["residence_fips"], have["workplace_fips"], strict=True))
    todo = pd.DataFrame([(a, b) for a in counties for b in counties
                         if a != b and (a, b) not in known],
                        columns=["residence_fips", "workplace_fips"])
    if todo.empty:
        return have[FLOW_COLUMNS].reset_index(drop=True)
    pop = check_population(population, list(counties), where)
    todo = _with_miles(todo, distances, where)
    exp = fit.expected(pop.loc[todo["residence_fips"]].to_numpy(),
                       pop.loc[todo["workplace_fips"]].to_numpy(), todo["miles"].to_numpy())
    modelled = todo.assign(commuters=np.floor(exp + 0.5).astype(np.int64), moe90=pd.NA,
                           source=MODELLED_SOURCE)
    out = pd.concat([have[FLOW_COLUMNS], modelled[FLOW_COLUMNS]], ignore_index=True)
    order = {c: i for i, c in enumerate(counties)}
    key = out["residence_fips"].map(order) * len(counties) + out["workplace_fips"].map(order)
    return out.iloc[np.argsort(key.to_numpy(), kind="stable")].reset_index(drop=True)


def complete_flows(flows: pd.DataFrame, counties: list[str], covered: list[str],
                   population: pd.DataFrame,
                   where: str = "gravity model", centroids: pd.DataFrame | None = None,
                   ) -> tuple[pd.DataFrame, GravityFit | None]:
    """The flows among ``counties`` with the pairs of counties the source does not cover
    modelled.

    The model is fitted on the pairs among ``covered`` and predicts every ordered pair of
    distinct counties that touches another county (their intra-county flows are not
    modelled: no route uses them).

    Parameters
    ----------
    flows : pandas.DataFrame
        The source's table among ``counties`` (its pairs touching a county outside
        ``covered`` are the source's zeros, not data, and are dropped).
    counties : list of str
        The network's counties, 5-digit FIPS.
    covered : list of str
        The counties the source covers.
    population : pandas.DataFrame
        fips, population.
    where : str, default "gravity model"
        What the errors name.
    centroids : pandas.DataFrame, optional
        fips, lat, lon of ``counties``; None computes them (:func:`county_centroids`).

    Returns
    -------
    pandas.DataFrame
        The flows (:func:`extend_flows`); ``flows`` itself when every county is covered.
    GravityFit or None
        The fit; None when every county is covered.
    """
    missing = [c for c in counties if c not in set(covered)]
    if not missing:
        return flows, None
    inside = [c for c in counties if c in set(covered)]
    published = flows[flows["residence_fips"].isin(inside) & flows["workplace_fips"].isin(inside)]
    if centroids is None:
        centroids = county_centroids(list(counties))
    distances = pair_distances(centroids)
    fit = fit_gravity(published, population, distances, where=where)
    return extend_flows(published, list(counties), population, distances, fit, where=where), fit
