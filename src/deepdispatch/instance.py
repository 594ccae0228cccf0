"""Problem instances (SPEC section 8): load, validate, and expose as numpy arrays.

An instance file is self-contained JSON. :func:`load_instance` validates it against
``schemas/instance.schema.json`` and against the semantic rules below, and returns an
:class:`Instance` whose arrays are padded at index 0 so that vertiport *ids* (1..M, the
paper's action encoding) index them directly:

- ``pads[k]``            pads at vertiport k, shape (M+1,), ``pads[0] = 0``
- ``miles[j, k]``        route length in statute miles, shape (M+1, M+1), 0 off R_f
- ``feasible[j, k]``     True where (j, k) is in R_f, shape (M+1, M+1)
- ``demand[t, j, k]``    passengers wanting j -> k in step t, shape (T, M+1, M+1)
- ``price_per_kwh[t]``   electricity price in force in step t, shape (T,)

Every error is an :class:`InstanceError` naming the file and the offending key.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

__all__ = ["Instance", "InstanceError", "load_instance", "instance_schema"]


class InstanceError(ValueError):
    """An instance file (or dict) breaks SPEC section 8."""


@cache
def instance_schema() -> dict[str, Any]:
    """The JSON schema of SPEC section 8's instance file.

    Returns
    -------
    dict[str, Any]
        ``schemas/instance.schema.json`` of the package, parsed (read once, cached).
    """
    text = resources.files("deepdispatch").joinpath("schemas/instance.schema.json").read_text()
    return json.loads(text)


def _json_path(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<root>"


@dataclass(frozen=True, eq=False)
class Instance:
    """One dispatch problem. Arrays are indexed by vertiport id (index 0 is padding)."""

    data: dict[str, Any]
    source: str
    case: str
    M: int
    N: int
    T: int
    block: str
    step_minutes: float
    capacity: int
    seats: int
    battery_kwh: float
    range_miles: float
    cruise_mph: float
    fare_per_passenger_mile: float
    cost_per_seat_mile: float
    pads: np.ndarray
    miles: np.ndarray
    feasible: np.ndarray
    demand: np.ndarray
    price_per_kwh: np.ndarray
    step_starts: tuple[str, ...]
    vertiport_ids: tuple[int, ...] = field(default=())

    # --- derived quantities -------------------------------------------------------
    @property
    def kwh_per_mile(self) -> float:
        """Energy per mile e = B_max / range (SPEC section 2)."""
        return self.battery_kwh / self.range_miles

    @property
    def energy_kwh(self) -> np.ndarray:
        """Energy of each route's flight, e * l_jk, shape (M+1, M+1)."""
        return self.miles * self.kwh_per_mile

    @property
    def l_max(self) -> float:
        """Longest route of R_f (paper reward normaliser); 1.0 when R_f is empty."""
        return float(self.miles.max()) if self.feasible.any() else 1.0

    @property
    def e_max(self) -> float:
        """Highest price of the episode (paper reward normaliser); 1.0 if all zero."""
        m = float(self.price_per_kwh.max())
        return m if m > 0 else 1.0

    @property
    def routes(self) -> list[tuple[int, int]]:
        """Feasible directed routes (origin id, destination id), sorted."""
        js, ks = np.nonzero(self.feasible)
        return [(int(j), int(k)) for j, k in zip(js, ks, strict=True)]

    @property
    def total_pads(self) -> int:
        """Pads of all the vertiports together."""
        return int(self.pads.sum())

    # --- construction -------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<dict>") -> Instance:
        """Validate ``data`` (SPEC section 8) and build the arrays.

        Parameters
        ----------
        data : dict[str, Any]
            The instance dict, as the JSON file holds it; kept as :attr:`data`.
        source : str, default "<dict>"
            What the errors name as the instance (the file's path for :func:`load_instance`).

        Returns
        -------
        Instance
            The instance, its arrays padded at index 0 and read-only.

        Raises
        ------
        InstanceError
            When ``data`` breaks the JSON schema or a semantic rule of SPEC section 8, naming
            ``source`` and the offending key.
        """
        _check_schema(data, source)
        M, N = int(data["M"]), int(data["N"])
        ac = data["aircraft"]
        _check_counts(data, source, M, N)
        range_miles = float(ac["range_miles"])
        pads = _pads_array(data["vertiports"], source, M, N)
        miles, feasible = _route_arrays(data["routes"], source, M, range_miles)
        demand, price, starts = _step_arrays(data["steps"], source, M)
        T = len(data["steps"])

        for arr in (pads, miles, feasible, demand, price):
            arr.setflags(write=False)
        return cls(
            data=data,
            source=source,
            case=str(data["case"]),
            M=M,
            N=N,
            T=T,
            block=str(data["block"]),
            step_minutes=float(data["step_minutes"]),
            capacity=int(ac["capacity"]),
            seats=int(ac["seats"]),
            battery_kwh=float(ac["battery_kwh"]),
            range_miles=range_miles,
            cruise_mph=float(ac["cruise_mph"]),
            fare_per_passenger_mile=float(data["economics"]["fare_per_passenger_mile"]),
            cost_per_seat_mile=float(data["economics"]["cost_per_seat_mile"]),
            pads=pads,
            miles=miles,
            feasible=feasible,
            demand=demand,
            price_per_kwh=price,
            step_starts=tuple(starts),
            vertiport_ids=tuple(range(1, M + 1)),
        )

    def to_json(self, path: str | Path) -> None:
        """Write the instance's JSON (exactly the validated input dict).

        Parameters
        ----------
        path : str or Path
            The file to write.
        """
        Path(path).write_text(json.dumps(self.data, indent=1) + "\n")

    def check_placement(self, location: np.ndarray, what: str = "initial placement") -> None:
        """Raise InstanceError unless ``location`` fits the pads.

        Parameters
        ----------
        location : numpy.ndarray
            Vertiport id of each aircraft, shape (N,).
        what : str, default "initial placement"
            What the error calls ``location``.

        Raises
        ------
        InstanceError
            When ``location`` is not N ids in 1..M or a vertiport holds more aircraft than
            it has pads.
        """
        location = np.asarray(location)
        if location.shape != (self.N,):
            raise InstanceError(f"{self.source}: {what}: expected {self.N} locations, got "
                                f"{location.shape}")
        if location.min() < 1 or location.max() > self.M:
            raise InstanceError(f"{self.source}: {what}: locations must be ids in 1..{self.M}")
        occ = np.bincount(location, minlength=self.M + 1)
        over = np.nonzero(occ > self.pads)[0]
        if over.size:
            k = int(over[0])
            raise InstanceError(
                f"{self.source}: {what}: vertiport {k} holds {int(occ[k])} aircraft "
                f"but has {int(self.pads[k])} pads"
            )



# --- the checks of Instance.from_dict, in the order it makes them ---------------------
def _fail(source: str, key: str, msg: str) -> NoReturn:
    """Raise the :class:`InstanceError` of ``source`` naming ``key``."""
    raise InstanceError(f"{source}: key '{key}': {msg}")


def _check_schema(data: dict[str, Any], source: str) -> None:
    """The JSON schema's check; the first error (by key path) is raised."""
    import jsonschema  # a quarter of a second to import: only where an instance is validated

    validator = jsonschema.Draft202012Validator(instance_schema())
    errors = sorted(validator.iter_errors(data), key=lambda e: list(e.absolute_path))
    if errors:
        e = errors[0]
        raise InstanceError(
            f"{source}: key '{_json_path(e.absolute_path)}': {e.message} "
            f"(docs/spec.md section 8 instance format)"
        )


def _check_counts(data: dict[str, Any], source: str, M: int, N: int) -> None:
    """The vertiports are ids 1..M, the aircraft N, with seats >= capacity."""
    vps = data["vertiports"]
    ids = [int(v["id"]) for v in vps]
    if len(vps) != M:
        _fail(source, "vertiports", f"has {len(vps)} entries, expected M = {M}")
    if sorted(ids) != list(range(1, M + 1)):
        _fail(source, "vertiports[].id", f"ids {ids} must be exactly 1..{M}")
    ac = data["aircraft"]
    if int(ac["count"]) != N:
        _fail(source, "aircraft.count", f"is {ac['count']}, expected N = {N}")
    if int(ac["seats"]) < int(ac["capacity"]):
        _fail(source, "aircraft.seats", "must be at least aircraft.capacity")


def _pads_array(vps: list[dict[str, Any]], source: str, M: int, N: int) -> np.ndarray:
    """Pads by id, shape (M+1,); their total must hold the N aircraft."""
    pads = np.zeros(M + 1, dtype=np.int64)
    for v in vps:
        pads[int(v["id"])] = int(v["pads"])
    if pads.sum() < N:
        _fail(
            source,
            "vertiports[].pads",
            f"total pads {int(pads.sum())} < N = {N} aircraft: no initial placement fits",
        )
    return pads


def _route_arrays(
    routes: list[dict[str, Any]], source: str, M: int, range_miles: float
) -> tuple[np.ndarray, np.ndarray]:
    """Miles and feasibility of R_f, shape (M+1, M+1) each: distinct ids, no duplicate
    route, none longer than the range."""
    miles = np.zeros((M + 1, M + 1), dtype=np.float64)
    feasible = np.zeros((M + 1, M + 1), dtype=bool)
    for r_i, r in enumerate(routes):
        j, k, mi = int(r["origin"]), int(r["destination"]), float(r["miles"])
        key = f"routes[{r_i}]"
        if not (1 <= j <= M and 1 <= k <= M):
            _fail(source, key, f"origin/destination ({j}, {k}) must be vertiport ids in 1..{M}")
        if j == k:
            _fail(source, key, f"origin equals destination ({j})")
        if feasible[j, k]:
            _fail(source, key, f"duplicate route ({j}, {k})")
        if mi > range_miles + 1e-9:
            _fail(
                source,
                key,
                f"route ({j}, {k}) is {mi:.3f} mi, longer than the range "
                f"{range_miles} mi (docs/spec.md section 1 feasibility)",
            )
        miles[j, k] = mi
        feasible[j, k] = True
    return miles, feasible


def _step_arrays(
    steps: list[dict[str, Any]], source: str, M: int
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Demand (T, M+1, M+1), price (T,) and start times of the steps, which must be in
    order from 0 with finite prices and demand between distinct ids."""
    T = len(steps)
    demand = np.zeros((T, M + 1, M + 1), dtype=np.int64)
    price = np.zeros(T, dtype=np.float64)
    starts = []
    for t, s in enumerate(steps):
        if int(s["t"]) != t:
            _fail(source, f"steps[{t}].t", f"is {s['t']}, expected {t} (steps in order from 0)")
        price[t] = float(s["price_per_kwh"])
        if not math.isfinite(price[t]):
            _fail(source, f"steps[{t}].price_per_kwh", "must be a finite number")
        starts.append(str(s["start"]))
        for d_i, d in enumerate(s["demand"]):
            j, k, p = int(d["origin"]), int(d["destination"]), int(d["passengers"])
            if not (1 <= j <= M and 1 <= k <= M) or j == k:
                _fail(
                    source,
                    f"steps[{t}].demand[{d_i}]",
                    f"origin/destination ({j}, {k}) must be distinct ids in 1..{M}",
                )
            demand[t, j, k] += p
    return demand, price, starts


def load_instance(path: str | Path) -> Instance:
    """Read and validate an instance file (SPEC section 8).

    Parameters
    ----------
    path : str or Path
        The instance's JSON file.

    Returns
    -------
    Instance
        The instance (:meth:`Instance.from_dict`, with the path as its source).

    Raises
    ------
    InstanceError
        When the file is missing, is not valid JSON or breaks SPEC section 8.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InstanceError(f"{path}: instance file not found") from None
    except json.JSONDecodeError as exc:
        raise InstanceError(f"{path}: not valid JSON ({exc})") from None
    return Instance.from_dict(data, source=str(path))
