"""eVTOL passenger demand per route: daily totals and integer passengers per 30-min step.

For a directed route j -> k between vertiports in counties c_j and c_k (passengers/day):

- home->work trips: residents of c_j working in c_k, F[c_j, c_k] * s[c_j, c_k]
- work->home trips: residents of c_k working in c_j going home, F[c_k, c_j] * s[c_k, c_j]

F = commuters per weekday (each makes one trip each way, SPEC section 5), s = eVTOL share of
that county pair (:mod:`.modechoice`). Expected demand in half-hour bin b is
``h2w * curve_h2w[b] + w2h * curve_w2h[b]``.

Rounding (deterministic, preserves daily totals): per route the daily total is
``floor(expected_daily + 0.5)``; each bin gets ``floor(expected)`` and the remaining units
go to the bins with the largest fractional parts, ties to the earlier bin (largest-remainder
/ Hamilton apportionment).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .common import BINS_PER_DAY, InputError, bin_labels

__all__ = ["apportion", "daily_route_demand", "demand_by_step"]


def apportion(expected: np.ndarray) -> np.ndarray:
    """Integers summing to floor(sum + 0.5), each within 1 of ``expected`` (largest remainder).

    Parameters
    ----------
    expected : numpy.ndarray
        Expected demand per bin, finite and >= 0.

    Returns
    -------
    numpy.ndarray
        Integer demand per bin (int64), ``floor(expected)`` plus one for the largest
        fractional parts, ties to the earlier bin.

    Raises
    ------
    InputError
        When ``expected`` has a negative or non-finite value.
    """
    x = np.asarray(expected, dtype=float)
    if (x < 0).any() or not np.isfinite(x).all():
        raise InputError("demand per bin must be finite and >= 0")
    total = int(np.floor(x.sum() + 0.5))
    base = np.floor(x).astype(np.int64)
    left = total - int(base.sum())
    if left > 0:
        frac = x - base
        # largest fraction first, earlier bin on ties
        order = np.lexsort((np.arange(x.size), -frac))
        base[order[:left]] += 1
    return base


def daily_route_demand(vertiports: pd.DataFrame, flows: pd.DataFrame,
                       shares: pd.DataFrame) -> pd.DataFrame:
    """One row per directed vertiport pair: trips by direction, shares, expected and integer daily
    demand.

    Parameters
    ----------
    vertiports : pandas.DataFrame
        The vertiports: id, icao, county_fips.
    flows : pandas.DataFrame
        Commuters per weekday: residence_fips, workplace_fips, commuters; a missing county
        pair has none.
    shares : pandas.DataFrame
        The eVTOL share of each county pair (:mod:`.modechoice`): residence_fips,
        workplace_fips, share_evtol.

    Returns
    -------
    pandas.DataFrame
        origin, destination (ids), their ICAO codes and county FIPS, commuters and shares
        home->work and work->home, expected trips each way, expected_daily and
        daily_passengers = floor(expected_daily + 0.5).

    Raises
    ------
    InputError
        When ``shares`` lacks a county pair of two vertiports.
    """
    f = {(r.residence_fips, r.workplace_fips): int(r.commuters) for r in flows.itertuples()}
    s = {(r.residence_fips, r.workplace_fips): float(r.share_evtol) for r in shares.itertuples()}
    rows = []
    for a in vertiports.itertuples():
        for b in vertiports.itertuples():
            if a.id == b.id:
                continue
            cj, ck = str(a.county_fips), str(b.county_fips)
            for pair in ((cj, ck), (ck, cj)):
                if pair not in s:
                    raise InputError(f"mode-choice shares table has no county pair {pair}")
            h2w = f.get((cj, ck), 0) * s[(cj, ck)]
            w2h = f.get((ck, cj), 0) * s[(ck, cj)]
            rows.append(
                {
                    "origin": int(a.id),
                    "destination": int(b.id),
                    "origin_icao": a.icao,
                    "destination_icao": b.icao,
                    "origin_fips": cj,
                    "destination_fips": ck,
                    "commuters_home_to_work": f.get((cj, ck), 0),
                    "share_home_to_work": s[(cj, ck)],
                    "commuters_work_to_home": f.get((ck, cj), 0),
                    "share_work_to_home": s[(ck, cj)],
                    "expected_home_to_work": h2w,
                    "expected_work_to_home": w2h,
                    "expected_daily": h2w + w2h,
                    "daily_passengers": int(np.floor(h2w + w2h + 0.5)),
                }
            )
    return pd.DataFrame(rows)


def demand_by_step(daily: pd.DataFrame, curves: pd.DataFrame) -> pd.DataFrame:
    """Long table: bin, start, origin, destination, expected, passengers (integers per bin).

    Parameters
    ----------
    daily : pandas.DataFrame
        The daily demand (:func:`daily_route_demand`).
    curves : pandas.DataFrame
        The 48 bins' departure curves: home_to_work, work_to_home (fractions of the day's
        trips).

    Returns
    -------
    pandas.DataFrame
        One row per (route, bin): the expected passengers and their integers
        (:func:`apportion`), which sum to the route's daily_passengers.
    """
    h, w = curves["home_to_work"].to_numpy(float), curves["work_to_home"].to_numpy(float)
    labels = bin_labels()
    parts = []
    for r in daily.itertuples():
        x = r.expected_home_to_work * h + r.expected_work_to_home * w
        n = apportion(x)
        if int(n.sum()) != int(r.daily_passengers):
            raise AssertionError("apportionment lost passengers")  # pragma: no cover
        parts.append(pd.DataFrame({"bin": np.arange(BINS_PER_DAY), "start": labels,
                                   "origin": r.origin, "destination": r.destination, "expected": x,
                                   "passengers": n}))  # fmt: skip
    return pd.concat(parts, ignore_index=True)
