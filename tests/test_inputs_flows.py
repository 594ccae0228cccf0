"""Commute flows: LODES aggregation (synthetic fixture), embedded ACS table, auto fallback."""

from pathlib import Path

import pandas as pd
import pytest

from deepdispatch.inputs import InputError
from deepdispatch.inputs.flows import FLOW_COLUMNS, build_flows, read_acs, read_lodes

ROOT = Path(__file__).resolve().parents[1]
FIX = Path(__file__).parent / "fixtures" / "inputs"
LODES = FIX / "lodes_synthetic_ca_od_main_JT00.csv"
ACS = ROOT / "resources" / "acs_2009_2013_county_flows.csv"
COUNTIES = ["06085", "06001", "06081"]


def _pair(df, r, w):
    return int(df[(df.residence_fips == r) & (df.workplace_fips == w)]["commuters"].iloc[0])


def test_lodes_sums_block_pairs_to_county_pairs_residence_to_workplace():
    df = read_lodes(LODES, COUNTIES)
    assert list(df.columns) == FLOW_COLUMNS
    assert len(df) == 9  # every ordered pair of the 3 counties
    assert _pair(df, "06001", "06085") == 5  # two block pairs, 3 + 2
    assert _pair(df, "06085", "06001") == 5
    assert _pair(df, "06001", "06001") == 7
    assert _pair(df, "06085", "06081") == 4
    assert _pair(df, "06081", "06001") == 0  # absent pair -> 0
    assert df["commuters"].sum() == 21  # the Los Angeles workplace row is outside the counties
    assert set(df["source"]) == {"lodes2019"}


def test_lodes_gz_reads_the_same(tmp_path):
    import gzip

    gz = tmp_path / "ca_od_main_JT00_2019.csv.gz"
    gz.write_bytes(gzip.compress(LODES.read_bytes()))
    pd.testing.assert_frame_equal(read_lodes(gz, COUNTIES), read_lodes(LODES, COUNTIES))


def test_lodes_dropped_leading_zero_is_rejected(tmp_path):
    bad = tmp_path / "lodes.csv"
    # what a careless integer reader writes back: 60855001001000 (14 digits)
    text = LODES.read_text().replace("060855001001000,060014001001000",
                                     "60855001001000,60014001001000", 1)
    bad.write_text(text)
    with pytest.raises(InputError,
                       match=r"lodes.csv: field 'w_geocode' on data row 1 .*leading zero"):
        read_lodes(bad, COUNTIES)


def test_lodes_missing_column_names_file_and_column(tmp_path):
    bad = tmp_path / "lodes.csv"
    df = pd.read_csv(LODES, dtype=str).drop(columns=["S000"])
    df.to_csv(bad, index=False)
    with pytest.raises(InputError,
                       match=r"lodes.csv: LODES file is missing column\(s\) \['S000'\]"):
        read_lodes(bad, COUNTIES)


def test_lodes_negative_count_is_rejected(tmp_path):
    bad = tmp_path / "lodes.csv"
    bad.write_text(LODES.read_text().replace(",7,3,3,1", ",-7,3,3,1"))
    with pytest.raises(InputError, match=r"field 'S000' on data row 4"):
        read_lodes(bad, COUNTIES)


def test_acs_table_transcribed_values():
    df = read_acs(ACS, ["06085", "06081", "06001", "06077", "06013"])
    assert len(df) == 25
    assert _pair(df, "06001", "06085") == 68380  # Alameda -> Santa Clara
    assert _pair(df, "06013", "06001") == 94503  # Contra Costa -> Alameda
    assert _pair(df, "06081", "06077") == 80
    row = df[(df.residence_fips == "06001") & (df.workplace_fips == "06085")].iloc[0]
    assert row["moe90"] == 1994
    assert set(df["source"]) == {"acs2009_2013"}


def test_acs_negative_count_names_file_and_field(tmp_path):
    bad = tmp_path / "flows.csv"
    bad.write_text(ACS.read_text().replace("06085,Santa Clara,06081,San Mateo,43128",
                                           "06085,Santa Clara,06081,San Mateo,-43128"))
    with pytest.raises(InputError, match=r"flows.csv: field 'workers' on row 2 .*-43128"):
        read_acs(bad, COUNTIES)


def test_auto_falls_back_fast_and_says_why(tmp_path):
    # port 9 (discard) on localhost refuses at once: an offline machine in miniature
    df, msg = build_flows("auto", COUNTIES, ACS, lodes_url="http://127.0.0.1:9/ca_od.csv.gz",
                          download_dest=tmp_path / "d.csv.gz", timeout_s=2)  # fmt: skip
    assert set(df["source"]) == {"acs2009_2013"}
    assert msg.startswith("flows: auto -> offline embedded ACS 2009-2013") and "failed" in msg
    assert not (tmp_path / "d.csv.gz").exists()


def test_auto_uses_an_existing_lodes_file():
    df, msg = build_flows("auto", COUNTIES, ACS, lodes_path=LODES)
    assert set(df["source"]) == {"lodes2019"} and "lodes2019" in msg
