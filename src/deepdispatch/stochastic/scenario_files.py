"""Scenario files (SPEC section 9): write and read sampled days, the instance of one day.

The days are drawn by :mod:`deepdispatch.stochastic.scenarios` (demand model, streams).

**Scenario files**

``results/scenarios/test/{case}.csv``: columns ``scenario, t, origin, destination,
passengers`` (:data:`SCENARIO_COLUMNS`), one row per (scenario, t, route of the
instance's R_f), zeros included, scenarios numbered 0..S-1. :func:`read_scenarios`
checks a file against an instance before any work and raises
:class:`~deepdispatch.stochastic.scenarios.ScenarioError`
naming the file, the column, the row (or key) and what was expected.
:func:`scenario_instance` turns (instance, one day's demand) into an
:class:`~deepdispatch.instance.Instance` with that demand (the one place that does).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import pandas as pd

from deepdispatch.instance import Instance
from deepdispatch.stochastic.scenarios import ScenarioError

__all__ = [
    "SCENARIO_COLUMNS",
    "Scenarios",
    "scenario_frame",
    "write_scenarios",
    "read_scenarios",
    "scenario_instance",
]

SCENARIO_COLUMNS = ["scenario", "t", "origin", "destination", "passengers"]


@dataclass(frozen=True)
class Scenarios:
    """Sampled days of one instance.

    Attributes
    ----------
    demand : numpy.ndarray
        (S, T, M+1, M+1) integers >= 0, indexed by vertiport id like
        :attr:`Instance.demand`.
    source : str
        Where the days come from (a scenario file), for messages.
    """

    demand: np.ndarray
    source: str = "<scenarios>"

    @property
    def ids(self) -> np.ndarray:
        """Scenario numbers 0..S-1."""
        return np.arange(self.demand.shape[0])

    def __len__(self) -> int:
        return int(self.demand.shape[0])


def scenario_frame(inst: Instance, demand: np.ndarray) -> pd.DataFrame:
    """The scenario-file frame of ``demand``.

    Parameters
    ----------
    inst : Instance
        The instance the days are of (its routes give the rows).
    demand : numpy.ndarray
        (S, T, M+1, M+1) integers >= 0 (one day (T, M+1, M+1) is S = 1), on routes only.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`SCENARIO_COLUMNS`, one row per (s, t, route), zeros included.

    Raises
    ------
    ScenarioError
        When ``demand`` has another shape, is not integers >= 0, or has demand off the
        instance's routes.
    """
    demand = _check_demand(inst, demand)
    S = demand.shape[0]
    routes = np.array(inst.routes, dtype=np.int64).reshape(-1, 2)
    R = routes.shape[0]
    s_idx = np.repeat(np.arange(S), inst.T * R)
    t_idx = np.tile(np.repeat(np.arange(inst.T), R), S)
    j = np.tile(routes[:, 0], S * inst.T)
    k = np.tile(routes[:, 1], S * inst.T)
    return pd.DataFrame({"scenario": s_idx, "t": t_idx, "origin": j, "destination": k,
                         "passengers": demand[s_idx, t_idx, j, k]}, columns=SCENARIO_COLUMNS)


def write_scenarios(path: str | Path, inst: Instance, demand: np.ndarray) -> None:
    """Write a scenario file (:func:`scenario_frame`).

    Parameters
    ----------
    path : str or Path
        Where to write; parent folders are created.
    inst : Instance
        The instance the days are of.
    demand : numpy.ndarray
        (S, T, M+1, M+1) integers >= 0.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    scenario_frame(inst, demand).to_csv(path, index=False)


def _check_demand(inst: Instance, demand: np.ndarray) -> np.ndarray:
    d = np.asarray(demand)
    if d.ndim == 3:
        d = d[None]
    if d.shape[1:] != (inst.T, inst.M + 1, inst.M + 1):
        raise ScenarioError(f"demand must have shape (S, {inst.T}, {inst.M + 1}, {inst.M + 1}), "
                            f"got {d.shape}")
    if not np.all(np.equal(np.mod(d, 1), 0)) or (d < 0).any():
        raise ScenarioError("demand must be integers >= 0")
    off = (d != 0) & ~inst.feasible[None, None]
    if off.any():
        s, t, j, k = (int(v) for v in np.argwhere(off)[0])
        raise ScenarioError(f"scenario {s} step {t}: demand on ({j}, {k}), which is not a route of "
                            "the instance")
    return d.astype(np.int64)


def _cell(v: Any) -> str:
    """How an offending cell is quoted in an error message.

    Parameters
    ----------
    v : Any
        The cell's value as pandas read it.

    Returns
    -------
    str
        Strings in quotes (``repr``), anything else as ``str``.
    """
    return repr(v) if isinstance(v, str) else str(v)


def _fail(src: str, column: str | None, msg: str) -> NoReturn:
    """Raise the :class:`ScenarioError` of a scenario file that breaks the format.

    Parameters
    ----------
    src : str
        The file, named first in the message.
    column : str or None
        The offending column, named after the file; None when the fault is the file's.
    msg : str
        What is wrong and what was expected.

    Raises
    ------
    ScenarioError
        Always: "FILE: column 'c': msg (docs/spec.md section 9 scenario format)".
    """
    where = f"column '{column}': " if column else ""
    raise ScenarioError(f"{src}: {where}{msg} (docs/spec.md section 9 scenario format)")


def _read_scenario_csv(path: Path) -> pd.DataFrame:
    """Read a scenario file as it stands, before any check of its content.

    Parameters
    ----------
    path : Path
        The scenario file.

    Returns
    -------
    pandas.DataFrame
        The file's rows as pandas reads them.

    Raises
    ------
    ScenarioError
        When the file is missing, empty or not a readable CSV.
    """
    src = str(path)
    try:
        return pd.read_csv(path)
    except FileNotFoundError:
        raise ScenarioError(f"{src}: scenario file not found") from None
    except pd.errors.EmptyDataError:
        raise ScenarioError(f"{src}: scenario file is empty "
                            "(docs/spec.md section 9 scenario format)") from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{src}: not a readable CSV ({exc})") from None


def _integer_columns(df: pd.DataFrame, src: str) -> dict[str, np.ndarray]:
    """The columns of :data:`SCENARIO_COLUMNS` as integers, checked to be there and whole.

    Parameters
    ----------
    df : pandas.DataFrame
        The file's rows (:func:`_read_scenario_csv`).
    src : str
        The file, for the messages.

    Returns
    -------
    dict[str, numpy.ndarray]
        Each column of :data:`SCENARIO_COLUMNS`: its values (one per row) as int64.

    Raises
    ------
    ScenarioError
        For the first missing column, a file without rows, or the first cell (column by
        column) that is not a finite number or not an integer.
    """
    missing = [c for c in SCENARIO_COLUMNS if c not in df.columns]
    if missing:
        _fail(src, missing[0], f"missing; a scenario file needs the columns {SCENARIO_COLUMNS}")
    if len(df) == 0:
        _fail(src, None, "has no rows")
    vals = {}
    for c in SCENARIO_COLUMNS:
        v = pd.to_numeric(df[c], errors="coerce").to_numpy(dtype=np.float64, na_value=np.nan)
        bad = ~np.isfinite(v)
        if bad.any():
            i = int(np.nonzero(bad)[0][0])
            _fail(src, c, f"row {i + 2} of the file holds {_cell(df[c].iloc[i])}, "
                  "not a finite number")
        frac = v != np.round(v)
        if frac.any():
            i = int(np.nonzero(frac)[0][0])
            _fail(src, c, f"row {i + 2} of the file holds {_cell(df[c].iloc[i])}, not an integer")
        vals[c] = np.round(v).astype(np.int64)
    return vals


def _check_values(vals: dict[str, np.ndarray], inst: Instance, src: str) -> None:
    """Check every row's values on their own: counts >= 0, known steps, routes of ``inst``.

    Parameters
    ----------
    vals : dict[str, numpy.ndarray]
        The file's integer columns (:func:`_integer_columns`).
    inst : Instance
        The instance the days are of.
    src : str
        The file, for the messages.

    Raises
    ------
    ScenarioError
        For the first row (checks in the order passengers, scenario, t, origin,
        destination, route) with a negative count or scenario number, an unknown step or
        vertiport, or an (origin, destination) that is not a route of ``inst``.
    """
    def first_bad(c: str, bad: np.ndarray, what: str) -> None:
        if bad.any():
            i = int(np.nonzero(bad)[0][0])
            _fail(src, c, f"row {i + 2} of the file holds {int(vals[c][i])}: {what}")

    s, t, j, k, p = (vals[c] for c in SCENARIO_COLUMNS)
    first_bad("passengers", p < 0, "passenger counts must be integers >= 0")
    first_bad("scenario", s < 0, "scenario numbers must be integers >= 0")
    first_bad("t", (t < 0) | (t >= inst.T), f"unknown step; the instance has steps 0..{inst.T - 1}")
    in_ids = (j >= 1) & (j <= inst.M) & (k >= 1) & (k <= inst.M)
    first_bad("origin", (j < 1) | (j > inst.M), f"unknown vertiport; ids are 1..{inst.M}")
    first_bad("destination", (k < 1) | (k > inst.M), f"unknown vertiport; ids are 1..{inst.M}")
    on_route = in_ids & inst.feasible[np.where(in_ids, j, 0), np.where(in_ids, k, 0)]
    if (~on_route).any():
        i = int(np.nonzero(~on_route)[0][0])
        _fail(src, "origin", f"row {i + 2} of the file: ({int(j[i])}, {int(k[i])}) is not a route "
              f"of the instance {inst.case}; its routes are {inst.routes}")


def _check_keys(vals: dict[str, np.ndarray], inst: Instance, src: str) -> int:
    """Check the rows together: scenarios 0..S-1, each (scenario, t, route) exactly once.

    Parameters
    ----------
    vals : dict[str, numpy.ndarray]
        The file's integer columns, each row's values already checked
        (:func:`_check_values`).
    inst : Instance
        The instance the days are of.
    src : str
        The file, for the messages.

    Returns
    -------
    int
        S, the number of scenarios.

    Raises
    ------
    ScenarioError
        For scenario numbers with a gap, the first repeated (scenario, t, origin,
        destination), or a row count other than S x T x routes (naming the first
        (scenario, t, route) without a row).
    """
    s, t, j, k, _ = (vals[c] for c in SCENARIO_COLUMNS)
    ids = np.unique(s)
    if not np.array_equal(ids, np.arange(ids.size)):
        gap = int(np.setdiff1d(np.arange(ids.max() + 1), ids)[0])
        _fail(src, "scenario", f"scenario numbers must be 0..S-1 without gaps; {gap} is missing "
              f"(found {ids.size} scenarios, largest {int(ids.max())})")
    S = int(ids.size)
    size = inst.M + 1
    key = ((s * inst.T + t) * size + j) * size + k
    dup = pd.Series(key).duplicated().to_numpy()
    if dup.any():
        i = int(np.nonzero(dup)[0][0])
        _fail(src, "scenario", f"row {i + 2} of the file repeats (scenario, t, origin, "
              f"destination) = ({int(s[i])}, {int(t[i])}, {int(j[i])}, {int(k[i])})")
    routes = inst.routes
    expected = S * inst.T * len(routes)
    if s.size != expected:
        have = set(key.tolist())
        gap = next((sc, tt, a, b) for sc in range(S) for tt in range(inst.T) for a, b in routes
                   if ((sc * inst.T + tt) * size + a) * size + b not in have)
        _fail(src, None, f"has {s.size} rows, expected one per (scenario, t, route) = {S} x "
              f"{inst.T} x {len(routes)} = {expected}; missing route ({gap[2]}, {gap[3]}) at "
              f"step {gap[1]} of scenario {gap[0]}")
    return S


def _build_demand(vals: dict[str, np.ndarray], inst: Instance, S: int) -> np.ndarray:
    """The checked rows as one read-only demand array.

    Parameters
    ----------
    vals : dict[str, numpy.ndarray]
        The file's integer columns, checked (:func:`_check_values`, :func:`_check_keys`).
    inst : Instance
        The instance the days are of.
    S : int
        The number of scenarios.

    Returns
    -------
    numpy.ndarray
        Demand (S, T, M+1, M+1), int64, zero off the rows' routes, not writeable.
    """
    s, t, j, k, p = (vals[c] for c in SCENARIO_COLUMNS)
    size = inst.M + 1
    demand = np.zeros((S, inst.T, size, size), dtype=np.int64)
    demand[s, t, j, k] = p
    demand.setflags(write=False)
    return demand


def read_scenarios(path: str | Path, inst: Instance) -> Scenarios:
    """Read a scenario file and check it against ``inst`` (module docstring).

    Parameters
    ----------
    path : str or Path
        The scenario file (``scenario, t, origin, destination, passengers``).
    inst : Instance
        The instance whose days the file holds; steps and routes are checked against it.

    Returns
    -------
    Scenarios
        The days' demand (S, T, M+1, M+1), read-only, with ``source`` the file.

    Raises
    ------
    ScenarioError
        ("FILE: column 'c': row r of the file ...: what was expected") for: a missing
        column, a value that is not an integer, a negative count, an unknown step or route,
        a repeated (scenario, t, origin, destination), scenario numbers that are not
        0..S-1, or a (scenario, t, route) without a row; also when the file is missing,
        empty or not a readable CSV.
    """
    path = Path(path)
    src = str(path)
    vals = _integer_columns(_read_scenario_csv(path), src)
    _check_values(vals, inst, src)
    S = _check_keys(vals, inst, src)
    return Scenarios(demand=_build_demand(vals, inst, S), source=src)


def scenario_instance(inst: Instance, demand: np.ndarray, scenario: int | None = None) -> Instance:
    """``inst`` with the demand of one day.

    The instance's JSON with every step's ``demand`` list replaced (one entry per route,
    zeros included; what :meth:`Instance.write` writes) and its demand array replaced. The
    demand is checked here (shape, integers >= 0, routes of R_f only: what the instance
    schema asks of it); everything else is the already validated instance's, so the JSON
    is not validated again (that took 9 ms a day, most of an online greedy run). Prices and
    everything else stay as they are.

    Parameters
    ----------
    inst : Instance
        The instance (the mean day).
    demand : numpy.ndarray
        The day's demand, (T, M+1, M+1) integers >= 0.
    scenario : int, optional
        The day's scenario number, named in the instance's ``source``.

    Returns
    -------
    Instance
        The day's instance.

    Raises
    ------
    ScenarioError
        When the demand fails the checks or holds more than one day.
    """
    d = _check_demand(inst, demand)
    if d.shape[0] != 1:
        raise ScenarioError(f"one day's demand expected, got {d.shape[0]}")
    d = d[0]
    data = copy.deepcopy({k: v for k, v in inst.data.items() if k != "steps"})
    steps = []
    for t, step in enumerate(inst.data["steps"]):
        s = {k: v for k, v in step.items() if k != "demand"}
        s["demand"] = [{"origin": j, "destination": k, "passengers": int(d[t, j, k])}
                       for j, k in inst.routes]
        steps.append(s)
    data["steps"] = steps
    what = "day" if scenario is None else f"scenario {scenario}"
    return replace(inst, data=data, demand=d, source=f"{inst.source} ({what})")
