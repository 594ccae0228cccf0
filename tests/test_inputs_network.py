"""Network: airportsdata coordinates by ICAO, WGS84 geodesic miles, unknown ICAO."""

import math
from pathlib import Path

import pytest

from deepdispatch.inputs import InputError
from deepdispatch.inputs.network import geodesic_miles, route_table, vertiport_table

STUDY = [("KRHV", "06085"), ("KHAF", "06081"), ("KOAK", "06001"), ("KTCY", "06077"),
         ("KC83", "06013")]


def _vps():
    return vertiport_table([{"icao": i, "county_fips": f} for i, f in STUDY])


def test_vertiports_from_airportsdata():
    v = _vps()
    assert v["id"].tolist() == [1, 2, 3, 4, 5]
    r = v.iloc[0]
    # shared/data README section 5
    assert (r.icao, r.lat, r.lon) == ("KRHV", 37.332861, -121.819806)


def test_unknown_icao_names_the_entry():
    with pytest.raises(InputError, match=r"network.vertiports\[1\].icao: unknown ICAO code 'KZZZ'"):
        vertiport_table([{"icao": "KRHV", "county_fips": "06085"},
                         {"icao": "KZZZ", "county_fips": "06081"}])


def _haversine_miles(a, b):
    r = 3958.7613  # mean Earth radius, statute miles
    p1, p2 = math.radians(a.lat), math.radians(b.lat)
    dl = math.radians(b.lon - a.lon)
    h = math.sin((p2 - p1) / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * r * math.asin(math.sqrt(h))


def test_route_table_symmetric_geodesic_and_range():
    v = _vps()
    t = route_table(v, 60.0).set_index(["origin", "destination"])
    assert len(t) == 20
    for (j, k), row in t.iterrows():
        assert row.miles == pytest.approx(t.loc[(k, j), "miles"])
        # ellipsoid vs sphere differ by well under 1% at this latitude and distance
        assert row.miles == pytest.approx(_haversine_miles(v.iloc[j - 1], v.iloc[k - 1]), rel=5e-3)
    assert t["within_range"].all()  # every study pair is shorter than 60 mi
    assert not route_table(v, 30.0).set_index(["origin", "destination"]).loc[(1, 3), "within_range"]


def test_geodesic_one_degree_of_latitude():
    # WGS84 meridian arc from 37 to 38 deg N is about 111.0 km = 68.98 mi
    assert geodesic_miles(37.0, -122.0, 38.0, -122.0) == pytest.approx(68.98, abs=0.05)


def test_each_vertiport_lies_in_its_configured_county():
    """check_counties: the study's five pass; a vertiport configured in the wrong county,
    or in a county the boundary file lacks, is refused naming the entry and the county."""
    import yaml

    from deepdispatch.inputs.network import check_counties

    cfg = yaml.safe_load((Path(__file__).resolve().parents[1] / "config/config.yaml").read_text())
    study = cfg["network"]["vertiports"]
    check_counties(vertiport_table(study))
    # Novato, Marin
    check_counties(vertiport_table(study + [{"icao": "KDVO", "county_fips": "06041"}]))
    with pytest.raises(InputError,
                       match=r"network.vertiports\[5\]: KDVO lies in county 06041, not in "
                             r"county_fips '06097'"):
        check_counties(vertiport_table(study + [{"icao": "KDVO", "county_fips": "06097"}]))
    with pytest.raises(InputError, match=r"vertiports\[1\].county_fips: '06999' is not a county"):
        check_counties(vertiport_table([study[0], {"icao": "KHAF", "county_fips": "06999"}]))
