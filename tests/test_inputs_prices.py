"""Electricity prices: tariff periods, per-step mean over suppliers, missing suppliers."""

import logging
from pathlib import Path

import numpy as np
import pytest
import yaml

from deepdispatch.inputs import InputError
from deepdispatch.inputs.prices import price_table

CONFIG = Path(__file__).resolve().parents[1] / "config" / "config.yaml"


def _suppliers():
    return yaml.safe_load(CONFIG.read_text())["prices"]["suppliers"]


def test_default_tariffs_give_amp_price_and_warn_about_the_others(caplog):
    with caplog.at_level(logging.WARNING):
        t = price_table(_suppliers())
    p = t["price_per_kwh"].to_numpy()
    assert len(p) == 48
    assert np.allclose(p[34:42], 0.50)  # 17:00-20:59 AMP peak
    assert np.allclose(p[:34], 0.1517) and np.allclose(p[42:], 0.1517)
    assert (t["n_suppliers"] == 1).all()
    text = caplog.text
    assert "pge_bev" in text and "svce" in text


def _two():
    a = {"supplier": "A", "schedule": "a", "source_url": "u", "effective_date": None, "status": "s",
         "periods": [{"name": "peak", "hours": [["16:00", "21:00"]], "price_per_kwh": 0.4},
                     {"name": "off", "hours": [["00:00", "16:00"], ["21:00", "24:00"]],
                      "price_per_kwh": 0.2}]}
    b = {"supplier": "B", "schedule": "b", "source_url": "u", "effective_date": None, "status": "s",
         "periods": [{"name": "peak", "hours": [["16:30", "20:00"]], "price_per_kwh": None},
                     {"name": "off", "hours": [["00:00", "16:30"], ["20:00", "24:00"]],
                      "price_per_kwh": 0.1}]}
    return {"a": a, "b": b}  # fmt: skip


def test_mean_over_suppliers_with_a_price_in_force():
    t = price_table(_two())
    p = t.set_index("start")["price_per_kwh"]
    assert p["10:00"] == pytest.approx(0.15)  # (0.2 + 0.1) / 2
    assert p["16:00"] == pytest.approx(0.25)  # (0.4 + 0.1) / 2
    assert p["17:00"] == pytest.approx(0.4)  # B's peak price unknown -> A only
    assert p["21:00"] == pytest.approx(0.15)


def test_overlapping_periods_are_rejected():
    s = _two()
    s["a"]["periods"][0]["hours"] = [["15:00", "21:00"]]
    with pytest.raises(InputError, match=r"prices.suppliers.a.periods\[1\].hours\[0\]: "
                                         r"overlaps period 'peak' at 15:00"):
        price_table(s)


def test_gapped_periods_are_rejected():
    s = _two()
    s["b"]["periods"][1]["hours"] = [["00:00", "16:00"], ["20:00", "24:00"]]
    with pytest.raises(InputError, match=r"prices.suppliers.b.periods: gap at 16:00"):
        price_table(s)


def test_no_price_anywhere_is_an_error():
    s = _two()
    for sup in s.values():
        for p in sup["periods"]:
            p["price_per_kwh"] = None
    with pytest.raises(InputError, match="no supplier has a price in force at 00:00"):
        price_table(s)
