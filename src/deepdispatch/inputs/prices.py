"""Electricity price per 30-min step from time-of-use tariffs (SPEC section 5).

Tariffs live in config (``prices.suppliers``), one entry per supplier schedule, each value
with its source URL, effective date and status. A supplier's ``periods`` must tile the day
exactly (no overlap, no gap) or the run stops naming the key. A period's
``price_per_kwh`` may be null (not verified): that supplier then has no price in force
during that period. The price of a half-hour step is the time-weighted rate of each
supplier over the step, and E(t) = the mean over the suppliers with a price in force
(dollars per kWh). Each supplier without a price is reported with a WARNING.
"""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from .common import BIN_MINUTES, BINS_PER_DAY, InputError, bin_labels, hhmm_to_minutes

__all__ = ["supplier_minutes", "price_table"]

log = logging.getLogger("deepdispatch.inputs.prices")


def supplier_minutes(name: str, spec: dict) -> np.ndarray | None:
    """Rate in force each minute of the day.

    Parameters
    ----------
    name : str
        The supplier's key in ``prices.suppliers``, named by the errors.
    spec : dict
        Its config entry; ``periods`` each with ``price_per_kwh`` (or null) and ``hours``,
        a list of (start, end) "HH:MM" pairs.

    Returns
    -------
    numpy.ndarray or None
        $/kWh for each of the 1440 minutes, shape (1440,), NaN where the price is null;
        None without periods.

    Raises
    ------
    InputError
        Naming the key when a price is negative or non-finite, an interval ends before it
        starts, or the periods overlap or leave a gap.
    """
    periods = spec.get("periods") or []
    if not periods:
        return None
    rate = np.full(1440, np.nan)
    owner = np.full(1440, -1)
    for p_i, p in enumerate(periods):
        key = f"prices.suppliers.{name}.periods[{p_i}]"
        price = p.get("price_per_kwh")
        if price is not None and (not np.isfinite(price) or price < 0):
            raise InputError(f"{key}.price_per_kwh: {price} must be a rate >= 0 or null")
        for h_i, (s_txt, e_txt) in enumerate(p["hours"]):
            s = hhmm_to_minutes(s_txt, f"{key}.hours[{h_i}]")
            e = hhmm_to_minutes(e_txt, f"{key}.hours[{h_i}]", allow_24=True)
            if e <= s:
                raise InputError(f"{key}.hours[{h_i}]: {s_txt}-{e_txt} ends before it starts "
                                 "(split at 24:00)")
            clash = owner[s:e] >= 0
            if clash.any():
                m = s + int(np.nonzero(clash)[0][0])
                other = periods[int(owner[m])]["name"]
                raise InputError(f"{key}.hours[{h_i}]: overlaps period '{other}' at "
                                 f"{m // 60:02d}:{m % 60:02d}")
            owner[s:e] = p_i
            rate[s:e] = np.nan if price is None else float(price)
    gap = owner < 0
    if gap.any():
        m = int(np.nonzero(gap)[0][0])
        raise InputError(f"prices.suppliers.{name}.periods: gap at {m // 60:02d}:{m % 60:02d} "
                         "(periods must cover the day)")
    return rate


def price_table(suppliers: dict[str, dict]) -> pd.DataFrame:
    """Per half-hour bin: each supplier's rate, the number with a price, and the mean ($/kWh).

    A supplier without periods, or without a price in some bins, is left out of the mean
    there, with a WARNING.

    Parameters
    ----------
    suppliers : dict[str, dict]
        The ``prices.suppliers`` config section.

    Returns
    -------
    pandas.DataFrame
        bin, start, one column per supplier key, n_suppliers and price_per_kwh (the mean
        over the suppliers with a price in force).

    Raises
    ------
    InputError
        When no supplier has a price in force in some bin, or a supplier's periods are
        unusable (:func:`supplier_minutes`).
    """
    out = pd.DataFrame({"bin": np.arange(BINS_PER_DAY), "start": bin_labels()})
    cols = []
    for name, spec in suppliers.items():
        minutes = supplier_minutes(name, spec)
        label = f"{spec.get('supplier', name)} / {spec.get('schedule', '')}".strip(" /")
        if minutes is None:
            log.warning("prices: supplier %s (%s) has no periods (status: %s); "
                        "left out of the mean",
                        name, label, spec.get("status"))  # fmt: skip
            out[name] = np.nan
            cols.append(name)
            continue
        per_bin = minutes.reshape(BINS_PER_DAY, BIN_MINUTES)
        with np.errstate(invalid="ignore"):
            vals = np.where(np.isnan(per_bin).any(axis=1), np.nan, per_bin.mean(axis=1))
        missing = int(np.isnan(vals).sum())
        if missing:
            log.warning("prices: supplier %s (%s) has no verified price in %d of %d half-hour "
                        "steps (status: %s); left out of the mean there", name, label, missing,
                        BINS_PER_DAY, spec.get("status"))  # fmt: skip
        out[name] = vals
        cols.append(name)
    n = out[cols].notna().sum(axis=1)
    if (n == 0).any():
        b = int(np.nonzero((n == 0).to_numpy())[0][0])
        raise InputError(f"prices.suppliers: no supplier has a price in force at {bin_labels()[b]}")
    out["n_suppliers"] = n
    out["price_per_kwh"] = out[cols].mean(axis=1, skipna=True)
    return out
