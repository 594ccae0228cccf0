"""Random synthetic instances in the SPEC section 8 format, for tests and benchmarks.

They are labelled synthetic (``block = "SYN"``) and never enter the study's tables.
"""

from __future__ import annotations

import math

import numpy as np

from deepdispatch.instance import Instance

__all__ = ["synthetic_instance_dict", "synthetic_instance"]


def synthetic_instance_dict(
    M: int,
    N: int,
    T: int = 6,
    seed: int = 0,
    *,
    pads: int | None = None,
    capacity: int = 4,
    battery_kwh: float = 140.0,
    range_miles: float = 60.0,
    max_demand: int = 12,
    route_density: float = 1.0,
) -> dict:
    """A random instance dict: vertiports on a 50-mile square, prices in [0.1, 0.5].

    Parameters
    ----------
    M : int
        Vertiports, ids 1..M.
    N : int
        Aircraft.
    T : int, default 6
        Steps of 30 minutes from 08:00.
    seed : int, default 0
        Seed of the random positions, routes, demand and prices; part of the case name.
    pads : int, optional
        Pads of each vertiport; None gives ceil(N / 2).
    capacity : int, default 4
        Passengers per aircraft; the seats are one more.
    battery_kwh : float, default 140.0
        Battery capacity.
    range_miles : float, default 60.0
        Range; longer vertiport pairs get no route.
    max_demand : int, default 12
        Passengers of a route in a step are uniform in 0..max_demand.
    route_density : float, default 1.0
        Probability that a pair within range is a route.

    Returns
    -------
    dict
        The instance dict (SPEC section 8), block ``SYN``.
    """
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0.0, 50.0, size=(M, 2))
    p = math.ceil(N / 2) if pads is None else pads
    vertiports = [
        {"id": i + 1, "icao": f"SYN{i + 1}", "name": f"Synthetic {i + 1}",
         "lat": 37.0 + xy[i, 1] / 69.0, "lon": -122.0 + xy[i, 0] / 55.0, "pads": p}
        for i in range(M)
    ]
    routes = []
    for j in range(M):
        for k in range(M):
            if j == k:
                continue
            miles = float(np.hypot(*(xy[j] - xy[k])))
            if 0 < miles <= range_miles and rng.random() <= route_density:
                routes.append({"origin": j + 1, "destination": k + 1, "miles": round(miles, 4)})
    steps = []
    for t in range(T):
        demand = [
            {"origin": r["origin"], "destination": r["destination"],
             "passengers": int(rng.integers(0, max_demand + 1))}
            for r in routes
        ]
        steps.append({"t": t, "start": f"{(8 * 60 + 30 * t) // 60:02d}:{(30 * t) % 60:02d}",
                      "price_per_kwh": round(float(rng.uniform(0.1, 0.5)), 4), "demand": demand})
    return {
        "case": f"SYN_M{M}_N{N}_s{seed}",
        "M": M, "N": N, "block": "SYN", "step_minutes": 30,
        "vertiports": vertiports,
        "routes": routes,
        "aircraft": {"count": N, "capacity": capacity, "seats": capacity + 1,
                     "battery_kwh": battery_kwh, "range_miles": range_miles, "cruise_mph": 150.0},
        "economics": {"fare_per_passenger_mile": 4.0, "cost_per_seat_mile": 1.0},
        "steps": steps,
    }


def synthetic_instance(M: int, N: int, T: int = 6, seed: int = 0, **kw) -> Instance:
    """:func:`synthetic_instance_dict` validated into an :class:`Instance`.

    Parameters
    ----------
    M : int
        Vertiports.
    N : int
        Aircraft.
    T : int, default 6
        Steps.
    seed : int, default 0
        The random seed.
    **kw
        The other keyword arguments of :func:`synthetic_instance_dict`.

    Returns
    -------
    Instance
        The instance, its source ``synthetic(seed=...)``.
    """
    return Instance.from_dict(synthetic_instance_dict(M, N, T, seed, **kw),
                              source=f"synthetic(seed={seed})")
