"""The study's regime: a small, stated set of parameters that moves our inputs
towards the demand, route lengths and prices implied by the study's published OPT profits.

The study publishes its 36 OPT profits but not its demand tables, route lengths or the
prices of two of its three tariffs. :mod:`deepdispatch.inputs.calibrate` fits the
parameters below so that our exact optima match those profits; this module applies a
parameter set to the inputs tables, so that the instance builder
(:func:`deepdispatch.inputs.instances.build_instance`) makes the *implied* instances.
Parameters of 1 (and no implied prices) give the default tables unchanged, so the
default instances come back byte for byte.

- ``demand[block][group]``: a multiplier of the expected demand of every route of the
  group, in every half-hour bin, before the integer apportionment of
  :func:`deepdispatch.inputs.demand.apportion` (so daily totals stay integers and bins
  stay within one passenger of their expectation). Groups: ``base`` = the routes among the
  vertiports of the smallest network of the grid (1..3 in the study), then ``v{k}`` = the
  routes touching vertiport k (and no higher one): the routes each added vertiport brings.
- ``route_length_factor``: every route length times this factor (a global scale of the
  geodesic lengths; a route the factor pushes beyond the range drops out of R_f).
- ``range_factor``: the aircraft's range times this factor at the same battery, so the
  energy per mile B_max / range falls by it (the study's per-aircraft profits exceed what
  its published aircraft can earn on any network: see the calibration's notes).
- ``prices``: the price per period of ``price_supplier``, a configured tariff whose prices
  are not published here (null in config): filled in, that supplier joins the mean E(t)
  of :func:`deepdispatch.inputs.prices.price_table` wherever it has a price.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .common import InputError
from .demand import apportion
from .prices import price_table

__all__ = [
    "BASE_GROUP",
    "RegimeParameters",
    "route_group",
    "demand_groups",
    "implied_periods",
    "regime_inputs",
    "load_fit",
]

BASE_GROUP = "base"


def route_group(origin: int, destination: int, base_size: int) -> str:
    """Demand group of a route: ``base`` among vertiports 1..base_size, else ``v{highest id}``.

    Parameters
    ----------
    origin : int
        The route's origin id.
    destination : int
        The route's destination id.
    base_size : int
        Vertiports of the smallest network of the grid.

    Returns
    -------
    str
        The group's name.
    """
    top = max(int(origin), int(destination))
    return BASE_GROUP if top <= base_size else f"v{top}"


def demand_groups(n_vertiports: int, base_size: int) -> list[str]:
    """Every demand group of a network of ``n_vertiports`` (``base`` first).

    Parameters
    ----------
    n_vertiports : int
        Vertiports of the network.
    base_size : int
        Vertiports of the smallest network of the grid.

    Returns
    -------
    list of str
        ``base``, then ``v{k}`` for k = base_size+1..n_vertiports.
    """
    return [BASE_GROUP] + [f"v{k}" for k in range(base_size + 1, n_vertiports + 1)]


def implied_periods(suppliers: dict[str, dict], supplier: str | None) -> list[str]:
    """Period names of ``supplier`` whose price is null in config (the ones a fit implies).

    Parameters
    ----------
    suppliers : dict[str, dict]
        The ``prices.suppliers`` config section.
    supplier : str, optional
        The supplier whose prices are fitted; None fits none.

    Returns
    -------
    list of str
        The period names; empty when ``supplier`` is None.

    Raises
    ------
    InputError
        When ``supplier`` is not a supplier of ``suppliers`` or has no period without a
        price.
    """
    if supplier is None:
        return []
    if supplier not in suppliers:
        raise InputError(f"study_regime.fit.price_supplier: '{supplier}' is not a supplier of "
                         f"prices.suppliers (expected one of {sorted(suppliers)})")  # fmt: skip
    periods = [p["name"] for p in suppliers[supplier].get("periods") or []
               if p.get("price_per_kwh") is None]
    if not periods:
        raise InputError(f"study_regime.fit.price_supplier: supplier '{supplier}' has no period "
                         "without a price (nothing to imply)")  # fmt: skip
    return periods


@dataclass(frozen=True)
class RegimeParameters:
    """One parameter set (see the module docstring). ``prices`` maps a period name of
    ``price_supplier`` to $/kWh; empty (and ``price_supplier`` None) = the configured prices."""

    demand: dict[str, dict[str, float]]
    route_length_factor: float = 1.0
    range_factor: float = 1.0
    price_supplier: str | None = None
    prices: dict[str, float] = field(default_factory=dict)

    @classmethod
    def neutral(cls, blocks: list[str], groups: list[str]) -> RegimeParameters:
        """Multipliers of 1, lengths as measured, the configured prices: the default inputs.

        Parameters
        ----------
        blocks : list of str
            The demand blocks.
        groups : list of str
            The demand groups (:func:`demand_groups`).

        Returns
        -------
        RegimeParameters
            The neutral parameter set.
        """
        return cls(demand={b: {g: 1.0 for g in groups} for b in blocks})

    def with_value(self, key: tuple, value: float) -> RegimeParameters:
        """A copy with one coordinate changed.

        Parameters
        ----------
        key : tuple
            ``("demand", block, group)``, ``("route_length_factor",)``, ``("range_factor",)``
            or ``("prices", period)``.
        value : float
            The coordinate's new value.

        Returns
        -------
        RegimeParameters
            The copy.

        Raises
        ------
        KeyError
            When ``key`` names no coordinate.
        """
        if key[0] == "demand":
            demand = {b: dict(g) for b, g in self.demand.items()}
            demand[key[1]][key[2]] = float(value)
            return replace(self, demand=demand)
        if key[0] in ("route_length_factor", "range_factor"):
            return replace(self, **{key[0]: float(value)})
        if key[0] == "prices":
            return replace(self, prices={**self.prices, key[1]: float(value)})
        raise KeyError(key)

    def value(self, key: tuple) -> float:
        """One coordinate's value.

        Parameters
        ----------
        key : tuple
            The coordinate, as :meth:`with_value` takes it.

        Returns
        -------
        float
            Its value.
        """
        if key[0] == "demand":
            return self.demand[key[1]][key[2]]
        if key[0] in ("route_length_factor", "range_factor"):
            return getattr(self, key[0])
        return self.prices[key[1]]

    def to_dict(self) -> dict[str, Any]:
        """The parameter set as JSON-ready data, which :meth:`from_dict` reads back.

        Returns
        -------
        dict[str, Any]
            demand, route_length_factor, range_factor, price_supplier, prices (copies).
        """
        return {
            "demand": {b: dict(g) for b, g in self.demand.items()},
            "route_length_factor": self.route_length_factor,
            "range_factor": self.range_factor,
            "price_supplier": self.price_supplier,
            "prices": dict(self.prices),
        }

    @classmethod
    def from_dict(
        cls, data: dict[str, Any], blocks: list[str], groups: list[str], suppliers: dict[str, dict],
        where: str = "study_regime.parameters",
    ) -> RegimeParameters:  # fmt: skip
        """Parse and check a parameter set: every block and group, positive finite values,
        and a price for every null-priced period of ``price_supplier``.

        Parameters
        ----------
        data : dict[str, Any]
            The parameter set (:meth:`to_dict`).
        blocks : list of str
            The demand blocks it must have, and only those.
        groups : list of str
            The demand groups each block must have, and only those.
        suppliers : dict[str, dict]
            The ``prices.suppliers`` config section (:func:`implied_periods`).
        where : str, default "study_regime.parameters"
            The key the errors name.

        Returns
        -------
        RegimeParameters
            The parameter set, values as floats.

        Raises
        ------
        InputError
            Naming the key of a missing or unknown entry or of a value that is not a finite
            number > 0.
        """
        for key in ("demand", "route_length_factor", "range_factor", "price_supplier", "prices"):
            if key not in data:
                raise InputError(f"{where}: missing key '{key}'")
        demand = data["demand"]
        for b in blocks:
            if b not in demand:
                raise InputError(f"{where}.demand: missing block '{b}' (expected blocks {blocks})")
            for g in groups:
                if g not in demand[b]:
                    raise InputError(f"{where}.demand.{b}: missing group '{g}' (expected "
                                     f"groups {groups})")
        for b, gs in demand.items():
            if b not in blocks:
                raise InputError(f"{where}.demand: unknown block '{b}' (expected {blocks})")
            for g, v in gs.items():
                if g not in groups:
                    raise InputError(f"{where}.demand.{b}: unknown group '{g}' (expected {groups})")
                _positive(v, f"{where}.demand.{b}.{g}")
        _positive(data["route_length_factor"], f"{where}.route_length_factor")
        _positive(data["range_factor"], f"{where}.range_factor")
        supplier = data["price_supplier"]
        periods = implied_periods(suppliers, supplier)
        prices = dict(data["prices"] or {})
        for p in periods:
            if p not in prices:
                raise InputError(f"{where}.prices: missing period '{p}' of supplier '{supplier}' "
                                 f"(expected {periods})")
        for p, v in prices.items():
            if p not in periods:
                raise InputError(f"{where}.prices: '{p}' is not a null-priced period of supplier "
                                 f"'{supplier}' (expected {periods})")  # fmt: skip
            _positive(v, f"{where}.prices.{p}")
        return cls(
            demand={b: {g: float(demand[b][g]) for g in groups} for b in blocks},
            route_length_factor=float(data["route_length_factor"]),
            range_factor=float(data["range_factor"]),
            price_supplier=supplier,
            prices={p: float(prices[p]) for p in periods},
        )


def _positive(v: Any, key: str) -> None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise InputError(f"{key}: {v!r} must be a finite number > 0")


def load_fit(path: str | Path) -> tuple[RegimeParameters, int, dict[str, dict]]:
    """The parameters of a fit file written by the calibration rule, with the ``base_size``
    and the price ``suppliers`` they were fitted with.

    Parameters
    ----------
    path : str or Path
        The fit file.

    Returns
    -------
    RegimeParameters
        The parameters.
    int
        The ``base_size``.
    dict[str, dict]
        The price ``suppliers``.

    Raises
    ------
    InputError
        Naming the file when a key is missing or the parameters are unusable.
    """
    data = json.loads(Path(path).read_text())
    for key in ("parameters", "blocks", "groups", "base_size", "suppliers"):
        if key not in data:
            raise InputError(f"{path}: missing key '{key}'")
    params = RegimeParameters.from_dict(data["parameters"], data["blocks"], data["groups"],
                                        data["suppliers"], where=f"{path}: parameters")  # fmt: skip
    return params, int(data["base_size"]), data["suppliers"]


def regime_inputs(
    params: RegimeParameters,
    block: str,
    *,
    routes: pd.DataFrame,
    daily: pd.DataFrame,
    demand: pd.DataFrame,
    prices: pd.DataFrame,
    aircraft: dict,
    suppliers: dict[str, dict],
    base_size: int,
) -> dict[str, Any]:
    """The inputs of ``block`` under ``params``.

    Parameters
    ----------
    params : RegimeParameters
        The parameter set.
    block : str
        The demand block.
    routes : pandas.DataFrame
        The route table.
    daily : pandas.DataFrame
        Daily demand per route.
    demand : pandas.DataFrame
        Passengers per route and bin.
    prices : pandas.DataFrame
        The price per bin.
    aircraft : dict
        The aircraft config section.
    suppliers : dict[str, dict]
        The ``prices.suppliers`` config section.
    base_size : int
        Vertiports of the smallest network of the grid (:func:`route_group`).

    Returns
    -------
    dict[str, Any]
        routes, daily, demand, prices and aircraft (keyword arguments of
        :func:`deepdispatch.inputs.instances.build_instance`); a table the parameters leave
        unchanged is the input itself.
    """
    out_aircraft = aircraft
    if params.range_factor != 1.0:
        out_aircraft = {**aircraft, "range_miles": round(float(aircraft["range_miles"])
                                                         * params.range_factor, 6)}
    range_miles = float(out_aircraft["range_miles"])
    out_routes = routes
    if params.route_length_factor != 1.0 or params.range_factor != 1.0:
        out_routes = routes.copy()
        out_routes["miles"] = (routes["miles"] * params.route_length_factor).round(6)
        out_routes["within_range"] = out_routes["miles"] <= range_miles
    mult = params.demand[block]
    out_daily, out_demand = daily, demand
    if any(v != 1.0 for v in mult.values()):
        out_demand = demand.sort_values(["origin", "destination", "bin"]).copy()
        passengers = np.empty(len(out_demand), dtype=np.int64)
        expected = np.empty(len(out_demand))
        totals = {}
        idx = 0
        for (o, d), part in out_demand.groupby(["origin", "destination"], sort=False):
            # a group beyond the grid's M: in no instance
            m = mult.get(route_group(o, d, base_size), 1.0)
            x = part["expected"].to_numpy(float) * m
            n = apportion(x)
            expected[idx : idx + len(x)] = x
            passengers[idx : idx + len(x)] = n
            totals[(int(o), int(d))] = int(n.sum())
            idx += len(x)
        out_demand["expected"] = expected
        out_demand["passengers"] = passengers
        out_daily = daily.copy()
        out_daily["daily_passengers"] = [
            totals[(int(o), int(d))]
            for o, d in zip(daily["origin"], daily["destination"], strict=True)]
    out_prices = prices
    if params.price_supplier is not None:
        filled = json.loads(json.dumps(suppliers))
        for p in filled[params.price_supplier]["periods"]:
            if p.get("price_per_kwh") is None:
                p["price_per_kwh"] = params.prices[p["name"]]
        out_prices = price_table(filled)
    return {"routes": out_routes, "daily": out_daily, "demand": out_demand, "prices": out_prices,
            "aircraft": out_aircraft}  # fmt: skip
