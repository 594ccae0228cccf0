"""Build one SPEC section 8 instance (dict) per case from the inputs tables.

- Vertiports: ids 1..M (the first M of the network), with airportsdata names and
  coordinates and their pads (:func:`deepdispatch.config.case_pads` in the workflow).
- Routes R_f: directed pairs among 1..M with length <= range and integer daily demand
  (:mod:`.demand`) >= ``min_daily_demand`` (SPEC section 1), sorted by (origin, destination).
- Steps t = 0..steps-1 start at the block's start time and follow each other every 30 min,
  wrapping past midnight; each carries the price in force (:mod:`.prices`) and the
  integer passengers of every route of R_f in that half-hour bin.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from ..instance import Instance
from .common import BIN_MINUTES, BINS_PER_DAY, InputError, hhmm_to_minutes, minutes_to_hhmm

__all__ = ["feasible_routes", "build_instance"]


def feasible_routes(routes: pd.DataFrame, daily: pd.DataFrame, M: int,
                    min_daily_demand: float) -> pd.DataFrame:
    """R_f of the M-subnetwork: origin, destination, miles, daily_passengers.

    Parameters
    ----------
    routes : pandas.DataFrame
        The route table (:func:`deepdispatch.inputs.network.route_table`).
    daily : pandas.DataFrame
        Daily demand per route (:func:`deepdispatch.inputs.demand.daily_route_demand`).
    M : int
        Vertiports of the subnetwork, ids 1..M.
    min_daily_demand : float
        Least integer daily demand of a route of R_f.

    Returns
    -------
    pandas.DataFrame
        The routes among 1..M within range with daily demand >= ``min_daily_demand``, the
        route table's columns and daily_passengers, sorted by (origin, destination).

    Raises
    ------
    InputError
        When the daily demand table lacks a route of the route table.
    """
    r = routes.merge(daily[["origin", "destination", "daily_passengers"]],
                     on=["origin", "destination"], how="left")
    if r["daily_passengers"].isna().any():
        raise InputError("daily demand table lacks a route of the network table")
    sel = ((r["origin"] <= M) & (r["destination"] <= M) & r["within_range"]
           & (r["daily_passengers"] >= min_daily_demand))
    return r[sel].sort_values(["origin", "destination"]).reset_index(drop=True)


def build_instance(
    case: str,
    M: int,
    N: int,
    *,
    block: str,
    block_start: str,
    steps: int,
    step_minutes: int,
    pads: int | Sequence[int],
    vertiports: pd.DataFrame,
    routes: pd.DataFrame,
    daily: pd.DataFrame,
    demand: pd.DataFrame,
    prices: pd.DataFrame,
    aircraft: dict,
    economics: dict,
    min_daily_demand: float,
) -> dict:
    """The instance dict; validated with :meth:`deepdispatch.instance.Instance.from_dict`.

    Parameters
    ----------
    case : str
        The case id.
    M : int
        Vertiports, ids 1..M (the first M of the network).
    N : int
        Aircraft.
    block : str
        The demand block's name.
    block_start : str
        Start time of the block, "HH:MM".
    steps : int
        Steps of the episode, from ``block_start`` on every 30 min, wrapping past midnight.
    step_minutes : int
        Minutes per step; must be the inputs' 30-min bins.
    pads : int or Sequence[int]
        Pads of every vertiport (an int) or of each, ids 1..M in order (M ints).
    vertiports : pandas.DataFrame
        The vertiport table (:func:`deepdispatch.inputs.network.vertiport_table`).
    routes : pandas.DataFrame
        The route table (:func:`deepdispatch.inputs.network.route_table`).
    daily : pandas.DataFrame
        Daily demand per route (:func:`deepdispatch.inputs.demand.daily_route_demand`).
    demand : pandas.DataFrame
        Passengers per route and bin (:func:`deepdispatch.inputs.demand.demand_by_step`).
    prices : pandas.DataFrame
        The price per bin (:func:`deepdispatch.inputs.prices.price_table`).
    aircraft : dict
        capacity, seats, battery_kwh, range_miles, cruise_mph.
    economics : dict
        fare_per_passenger_mile, cost_per_seat_mile.
    min_daily_demand : float
        Least integer daily demand of a route of R_f (:func:`feasible_routes`).

    Returns
    -------
    dict
        The instance dict (SPEC section 8).

    Raises
    ------
    InputError
        When ``pads`` does not name M vertiports or ``step_minutes`` is not 30.
    deepdispatch.instance.InstanceError
        When the dict breaks SPEC section 8.
    """
    per_id = _pads_per_id(case, M, pads)
    if step_minutes != BIN_MINUTES:
        raise InputError(f"episode.step_minutes: {step_minutes}, the inputs are built on "
                         f"{BIN_MINUTES}-min bins")
    rf = feasible_routes(routes, daily, M, min_daily_demand)
    start_bin = hhmm_to_minutes(block_start, f"episode.blocks.{block}") // BIN_MINUTES
    vps = vertiports[vertiports["id"] <= M].sort_values("id")
    dem = demand.set_index(["bin", "origin", "destination"])["passengers"]
    price = prices.set_index("bin")["price_per_kwh"]
    steps_out = _step_entries(rf, dem, price, start_bin, steps)
    data = {
        "case": case,
        "M": int(M),
        "N": int(N),
        "block": block,
        "step_minutes": int(step_minutes),
        "vertiports": [
            {"id": int(v.id), "icao": v.icao, "name": v.name, "lat": float(v.lat),
             "lon": float(v.lon), "pads": per_id[int(v.id) - 1]}
            for v in vps.itertuples()
        ],
        "routes": [
            {"origin": int(r.origin), "destination": int(r.destination),
             "miles": round(float(r.miles), 6)}
            for r in rf.itertuples()
        ],
        "aircraft": {
            "count": int(N),
            "capacity": int(aircraft["capacity"]),
            "seats": int(aircraft["seats"]),
            "battery_kwh": float(aircraft["battery_kwh"]),
            "range_miles": float(aircraft["range_miles"]),
            "cruise_mph": float(aircraft["cruise_mph"]),
        },
        "economics": {
            "fare_per_passenger_mile": float(economics["fare_per_passenger_mile"]),
            "cost_per_seat_mile": float(economics["cost_per_seat_mile"]),
        },
        "steps": steps_out,
    }
    Instance.from_dict(data, source=f"instance {case}")
    return data


def _pads_per_id(case: str, M: int, pads: int | Sequence[int]) -> list[int]:
    """The pads of ids 1..M in order, from one int for all or M ints."""
    per_id = [int(pads)] * M if np.ndim(pads) == 0 else [int(p) for p in pads]
    if len(per_id) != M:
        raise InputError(f"{case}: pads {list(pads)} name {len(per_id)} vertiports, the "
                         f"case has M = {M}")
    return per_id


def _step_entries(rf: pd.DataFrame, dem: pd.Series, price: pd.Series, start_bin: int,
                  steps: int) -> list[dict]:
    """The ``steps`` entries from bin ``start_bin`` on (wrapping past midnight): start, price
    in force and the passengers of every route of ``rf``; ``dem`` and ``price`` are indexed
    by (bin, origin, destination) and by bin."""
    steps_out = []
    for t in range(steps):
        b = (start_bin + t) % BINS_PER_DAY
        steps_out.append(
            {
                "t": t,
                "start": minutes_to_hhmm(b * BIN_MINUTES),
                "price_per_kwh": round(float(price[b]), 6),
                "demand": [
                    {"origin": int(r.origin), "destination": int(r.destination),
                     "passengers": int(dem[(b, r.origin, r.destination)])}
                    for r in rf.itertuples()
                ],
            }
        )  # fmt: skip
    return steps_out
