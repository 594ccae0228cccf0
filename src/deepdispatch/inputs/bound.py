"""The most one aircraft can earn in an episode, whatever the demand, under a parameter set
of :mod:`.regime`.

:func:`aircraft_bound` solves, exactly, one aircraft on three vertiports with every route
at the range and a full load on every route and step, at a block's prices;
:func:`aircraft_bounds` sets it, per block, beside the study's highest OPT profit per
aircraft. A study profit per aircraft above the bound cannot come from demand or route
lengths. The cases, default tables and the exact solve are those of the fit
(:mod:`.calibrate`).
"""

from __future__ import annotations

import json

import pandas as pd

from .calibrate import RegimeBuilder, solve_value
from .common import BINS_PER_DAY
from .instances import build_instance
from .regime import RegimeParameters

__all__ = ["aircraft_bound", "aircraft_bounds"]


def aircraft_bound(builder: RegimeBuilder, params: RegimeParameters, block: str) -> float:
    """The most one aircraft can earn in an episode of ``block`` on *any* network under
    ``params`` (its range, energy per mile and prices), whatever the demand.

    A flight is at most the range long and a charge flies at most the range, so an
    episode of T steps flies at most ceil(T / 2) charges' worth: with unlimited demand the
    best network has every route at the range. This is the exact optimum of one aircraft
    (one pad each) on three vertiports with every route at the range and a full load on
    every route and step, at the block's prices. A study profit per aircraft above it
    cannot come from demand or route lengths.

    Parameters
    ----------
    builder : RegimeBuilder
        The cases and default tables (the block's start, steps and economics).
    params : RegimeParameters
        The parameter set.
    block : str
        The demand block.

    Returns
    -------
    float
        The bound, dollars per aircraft per episode.
    """
    c = next(c for c in builder.cases.values() if c["block"] == block)
    inputs = builder.block_inputs(params, block)
    aircraft = inputs["aircraft"]
    reach = float(aircraft["range_miles"])
    ids = [1, 2, 3]
    vps = pd.DataFrame({"id": ids, "icao": ["X1", "X2", "X3"],
                        "name": ["bound 1", "bound 2", "bound 3"], "lat": [0.0, 0.0, 0.0],
                        "lon": [0.0, 1.0, 2.0], "county_fips": ["0", "0", "0"]})  # fmt: skip
    pairs = [(j, k) for j in ids for k in ids if j != k]
    routes = pd.DataFrame({"origin": [j for j, _ in pairs], "destination": [k for _, k in pairs],
                           "miles": reach, "within_range": True})  # fmt: skip
    load = int(aircraft["capacity"])
    demand = pd.DataFrame([{"bin": b, "origin": j, "destination": k, "passengers": load}
                           for j, k in pairs for b in range(BINS_PER_DAY)])  # fmt: skip
    daily = pd.DataFrame({"origin": [j for j, _ in pairs], "destination": [k for _, k in pairs],
                          "daily_passengers": load * BINS_PER_DAY})  # fmt: skip
    data = build_instance(
        case=f"M3_N1_{block}", M=3, N=1, block=block, block_start=c["block_start"],
        steps=c["steps"], step_minutes=c["step_minutes"], pads=1, vertiports=vps, routes=routes,
        daily=daily, demand=demand, prices=inputs["prices"], aircraft=aircraft,
        economics=builder.economics, min_daily_demand=1,
    )  # fmt: skip
    return solve_value((json.dumps(data), 60.0))


def aircraft_bounds(builder: RegimeBuilder, params: RegimeParameters,
                    targets: dict[str, float]) -> pd.DataFrame:
    """Per block: the study's highest OPT profit per aircraft (and its case) beside
    :func:`aircraft_bound` under the default parameters and under ``params``.

    Parameters
    ----------
    builder : RegimeBuilder
        The cases and default tables.
    params : RegimeParameters
        The parameter set.
    targets : dict[str, float]
        Case -> study OPT profit.

    Returns
    -------
    pandas.DataFrame
        block, study_case, study_per_aircraft, bound_default, bound_implied.
    """
    neutral = RegimeParameters.neutral(builder.blocks, builder.groups)
    rows = []
    for block in builder.blocks:
        per = {cid: targets[cid] / c["N"] for cid, c in builder.cases.items()
               if c["block"] == block and cid in targets}
        best = max(per, key=per.get)
        rows.append({
            "block": block, "study_case": best, "study_per_aircraft": round(per[best], 6),
            "bound_default": round(aircraft_bound(builder, neutral, block), 6),
            "bound_implied": round(aircraft_bound(builder, params, block), 6)})  # fmt: skip
    return pd.DataFrame(rows)
