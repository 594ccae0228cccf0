"""Vertiport network (SPEC section 1): coordinates by ICAO, geodesic route lengths.

- Coordinates and names come from the ``airportsdata`` package (keyed by ICAO).
- Route length l_jk = WGS84 geodesic distance (pyproj ``Geod(ellps="WGS84")``) in statute
  miles (1 mi = 1609.344 m exactly). Lengths are symmetric, l_jk = l_kj.
- ``within_range`` marks l_jk <= aircraft range; the demand half of the feasibility rule
  is applied where the instance is built (:mod:`.instances`), once demand is known.
"""

from __future__ import annotations

import airportsdata
import pandas as pd

from .common import InputError

__all__ = ["METERS_PER_MILE", "vertiport_table", "check_counties", "route_table", "geodesic_miles"]

METERS_PER_MILE = 1609.344


def vertiport_table(vertiports: list[dict], where: str = "network.vertiports") -> pd.DataFrame:
    """One row per vertiport, ids 1..M in config order.

    Parameters
    ----------
    vertiports : list of dict
        Config list of ``{icao, county_fips}``.
    where : str, default "network.vertiports"
        The config key the errors name.

    Returns
    -------
    pandas.DataFrame
        Columns: id, icao, name, lat, lon (degrees WGS84), county_fips.

    Raises
    ------
    InputError
        Naming the entry of an unknown ICAO.
    """
    airports = airportsdata.load("ICAO")
    rows = []
    for i, v in enumerate(vertiports):
        icao = str(v["icao"])
        if icao not in airports:
            raise InputError(f"{where}[{i}].icao: unknown ICAO code '{icao}' (not in airportsdata)")
        a = airports[icao]
        rows.append(
            {
                "id": i + 1,
                "icao": icao,
                "name": a["name"],
                "lat": float(a["lat"]),
                "lon": float(a["lon"]),
                "county_fips": str(v["county_fips"]),
            }
        )
    return pd.DataFrame(rows)


def check_counties(vertiports: pd.DataFrame, where: str = "network.vertiports") -> None:
    """Check that each vertiport's coordinates lie in its configured ``county_fips``.

    The county polygons are the Census ones shipped by plotly-geo; the county decides the
    vertiport's flows, incomes and the gravity model's inputs.

    Parameters
    ----------
    vertiports : pandas.DataFrame
        The vertiport table (:func:`vertiport_table`).
    where : str, default "network.vertiports"
        The config key the errors name.

    Raises
    ------
    InputError
        Naming the entry when a vertiport's coordinates do not lie in its configured
        ``county_fips``, or when that is not a county of the Census boundary file.
    """
    # local: geopandas (about 0.9 s) and .figures (matplotlib, about 1 s), only this check
    import geopandas as gpd

    from .figures import state_county_polygons

    fips = sorted(set(vertiports["county_fips"].astype(str)))
    polys = state_county_polygons(sorted({f[:2] for f in fips}))
    absent = [f for f in fips if f not in set(polys["GEOID"])]
    if absent:
        i = int((vertiports["county_fips"].astype(str) == absent[0]).to_numpy().nonzero()[0][0])
        raise InputError(f"{where}[{i}].county_fips: '{absent[0]}' is not a county of the Census "
                         "boundary file")
    pts = gpd.GeoSeries(gpd.points_from_xy(vertiports["lon"], vertiports["lat"]),
                        crs="EPSG:4326").to_crs(polys.crs)
    shape = polys.set_index("GEOID").geometry
    for i, (pt, f) in enumerate(zip(pts, vertiports["county_fips"].astype(str), strict=True)):
        if not shape[f].contains(pt):
            inside = polys.loc[polys.contains(pt), "GEOID"].tolist()
            raise InputError(f"{where}[{i}]: {vertiports['icao'].iloc[i]} lies in county "
                             f"{inside[0] if inside else 'none of the file'}, not in "
                             f"county_fips '{f}'")


def geodesic_miles(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """WGS84 geodesic distance between two points (degrees), statute miles.

    Parameters
    ----------
    lat1 : float
        Latitude of the first point.
    lon1 : float
        Longitude of the first point.
    lat2 : float
        Latitude of the second point.
    lon2 : float
        Longitude of the second point.

    Returns
    -------
    float
        The distance, statute miles (1 mi = 1609.344 m).
    """
    from pyproj import Geod  # local: about 0.1 s to import, only distances need it

    _, _, meters = Geod(ellps="WGS84").inv(lon1, lat1, lon2, lat2)
    return float(meters) / METERS_PER_MILE


def route_table(vertiports: pd.DataFrame, range_miles: float) -> pd.DataFrame:
    """All directed pairs j != k: origin, destination (ids), miles, within_range.

    Parameters
    ----------
    vertiports : pandas.DataFrame
        The vertiport table (:func:`vertiport_table`).
    range_miles : float
        The aircraft's range; ``within_range`` is miles <= range.

    Returns
    -------
    pandas.DataFrame
        One row per pair: origin, destination, origin_icao, destination_icao, miles
        (geodesic, rounded to 6 decimals), within_range.
    """
    rows = []
    for _, a in vertiports.iterrows():
        for _, b in vertiports.iterrows():
            if a["id"] == b["id"]:
                continue
            miles = geodesic_miles(a["lat"], a["lon"], b["lat"], b["lon"])
            rows.append(
                {
                    "origin": int(a["id"]),
                    "destination": int(b["id"]),
                    "origin_icao": a["icao"],
                    "destination_icao": b["icao"],
                    "miles": round(miles, 6),
                    "within_range": bool(miles <= range_miles),
                }
            )
    return pd.DataFrame(rows)
