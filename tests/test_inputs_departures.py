"""Departure curves: NHTS trip records (synthetic fixture) and the embedded Census 2000 table."""

from pathlib import Path

import numpy as np
import pytest

from deepdispatch.inputs import InputError
from deepdispatch.inputs.departures import (
    build_departures,
    curves_from_census2000,
    curves_from_nhts,
    validate_curves,
)

ROOT = Path(__file__).resolve().parents[1]
NHTS = Path(__file__).parent / "fixtures" / "inputs" / "nhts_synthetic_trippub.csv"
CENSUS = ROOT / "resources" / "census2000_time_leaving_home.csv"


def test_nhts_weighted_weekday_commute_bins():
    c = curves_from_nhts(NHTS, ["CA"])
    h, w = c["home_to_work"].to_numpy(), c["work_to_home"].to_numpy()
    # weekday CA home->work: 07:15 w100 and 07:00 w50 (bin 14), 07:45 w300 (bin 15);
    # the weekend trip, the NY trip and the trip with STRTTIME -9 are dropped
    assert h[14] == pytest.approx(150 / 450) and h[15] == pytest.approx(300 / 450)
    assert w[34] == pytest.approx(0.25) and w[37] == pytest.approx(0.75)  # 17:05 w100, 18:30 w300
    assert h.sum() == pytest.approx(1) and w.sum() == pytest.approx(1)


def test_nhts_cbsa_filter():
    c = curves_from_nhts(NHTS, ["CA"], ["41860"])
    assert c["home_to_work"][14] == pytest.approx(1.0)
    assert c["work_to_home"][34] == pytest.approx(1.0)


def test_nhts_missing_column(tmp_path):
    import pandas as pd

    bad = tmp_path / "trippub.csv"
    pd.read_csv(NHTS, dtype=str).drop(columns=["WTTRDFIN"]).to_csv(bad, index=False)
    with pytest.raises(InputError,
                       match=r"trippub.csv: NHTS trip file is missing column\(s\) \['WTTRDFIN'\]"):
        curves_from_nhts(bad, ["CA"])


def test_census2000_curve_values_and_shift():
    c = curves_from_census2000(CENSUS, 9)
    h, w = c["home_to_work"].to_numpy(), c["work_to_home"].to_numpy()
    total = 96.6  # published percents without "worked at home" (99.9 with it: rounding)
    assert h[14] == pytest.approx(14.5 / total)  # 07:00-07:29
    assert h[0] == pytest.approx(3.3 / 10 / total)  # 00:00-04:59 split over 10 bins
    assert h[24] == pytest.approx(6.6 / 8 / total)  # 12:00-15:59 split over 8 bins
    assert np.allclose(w, np.roll(h, 18))  # 9 h later, wrapping past midnight
    assert w[14 + 18] == pytest.approx(h[14])


def test_census_gap_is_rejected(tmp_path):
    bad = tmp_path / "census.csv"
    bad.write_text(CENSUS.read_text().replace("05:00,05:30,2.9\n", ""))
    with pytest.raises(InputError, match=r"census.csv: gap at bin 05:00"):
        curves_from_census2000(bad, 9)


def test_curve_not_summing_to_one_is_rejected():
    c = curves_from_census2000(CENSUS, 9)
    c.loc[3, "work_to_home"] += 0.01
    with pytest.raises(InputError,
                       match=r"curves.csv: field 'work_to_home' sums to 1.010000, expected 1"):
        validate_curves(c, "curves.csv")


def test_auto_falls_back_to_census(tmp_path):
    c, msg = build_departures("auto", CENSUS, return_shift_hours=9, states=["CA"], cbsas=None,
                              nhts_url="http://127.0.0.1:9/csv.zip",
                              download_dest=tmp_path / "n.zip", timeout_s=2)
    assert "auto -> offline embedded Census 2000" in msg
    assert c["home_to_work"].sum() == pytest.approx(1)
