"""Sampled days (SPEC section 9): the demand model, seeded streams, scenario files.

**Demand model**

A case's instance demand d_jk(t) is the *mean*. A sampled day draws every (t, j, k)
count independently, given the day's shock S:

- ``poisson`` (default): n ~ Poisson(S d), variance (without shock) = d;
- ``negative_binomial`` with dispersion k: n ~ NB with mean S d and variance
  S d + (S d)^2 / k, drawn as numpy's ``negative_binomial(k, k / (k + S d))``
  (a Gamma(k, S d / k)-mixed Poisson); k -> infinity is the Poisson.

The optional day-level shock is lognormal, shared by every route and step of the day:
S = exp(sigma Z - sigma^2 / 2), Z ~ N(0, 1), so ``sigma`` is the standard deviation of
ln S and E[S] = 1: the drift -sigma^2/2 makes the shock mean-preserving, E[n] = d. With
the shock the variance grows by d^2 (e^{sigma^2} - 1) (Poisson) or becomes
d + d^2 e^{sigma^2} / k + d^2 (e^{sigma^2} - 1) (negative binomial). sigma = 0: no shock.
Prices are the instance's.

**Streams**

Test days and training days come from separate numpy ``SeedSequence`` streams: day s of
stream ``test`` (``train``) of a case is drawn from
``SeedSequence(seed, spawn_key=(stream id, crc32(case), s))`` with stream ids 0 (test)
and 1 (train), i.e. the s-th child of the case's child of the stream's child of
``SeedSequence(seed)``. Day s is the same however many days are drawn. Independent
streams can still produce an equal day by chance when the demand is tiny, so
:func:`training_days` skips any day equal to a given test day: training days never
equal test days.

**Scenario files**

``results/scenarios/test/{case}.csv``: columns ``scenario, t, origin, destination,
passengers`` (:data:`SCENARIO_COLUMNS`), one row per (scenario, t, route of the
instance's R_f), zeros included, scenarios numbered 0..S-1. :func:`read_scenarios`
checks a file against an instance before any work and raises :class:`ScenarioError`
naming the file, the column, the row (or key) and what was expected.
:func:`scenario_instance` turns (instance, one day's demand) into an
:class:`~deepdispatch.instance.Instance` with that demand (the one place that does).
"""

from __future__ import annotations

import copy
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import pandas as pd

from deepdispatch.instance import Instance

__all__ = [
    "DISTRIBUTIONS",
    "STREAMS",
    "SCENARIO_COLUMNS",
    "DemandModel",
    "ScenarioError",
    "Scenarios",
    "day_seed",
    "sample_day",
    "sample_days",
    "training_days",
    "possible_test_days",
    "scenario_frame",
    "write_scenarios",
    "read_scenarios",
    "scenario_instance",
]

DISTRIBUTIONS = ("poisson", "negative_binomial")
STREAMS = {"test": 0, "train": 1}
SCENARIO_COLUMNS = ["scenario", "t", "origin", "destination", "passengers"]
MAX_SKIPS = 10_000  # training_days gives up after this many test-day repeats in a row


class ScenarioError(ValueError):
    """A scenario file (or demand array) breaks SPEC section 9's scenario format."""


@dataclass(frozen=True)
class DemandModel:
    """How a day is drawn around the instance's mean demand (module docstring).

    Attributes
    ----------
    distribution : str
        ``poisson`` (default) or ``negative_binomial``.
    dispersion : float or None
        k of the negative binomial (> 0; ignored for Poisson).
    sigma : float
        sd of the log of the day's lognormal shock (>= 0; 0 = no shock, the default).

    Raises
    ------
    ValueError
        When built with an unknown distribution, a negative binomial without a
        dispersion k > 0, or a sigma < 0.
    """

    distribution: str = "poisson"
    dispersion: float | None = None
    sigma: float = 0.0

    def __post_init__(self) -> None:
        if self.distribution not in DISTRIBUTIONS:
            raise ValueError(f"distribution must be one of {list(DISTRIBUTIONS)}, got "
                             f"{self.distribution!r}")
        if self.distribution == "negative_binomial":
            if self.dispersion is None or not float(self.dispersion) > 0:
                raise ValueError("negative_binomial needs a dispersion k > 0, got "
                                 f"{self.dispersion!r}")
        if not float(self.sigma) >= 0:
            raise ValueError(f"sigma must be >= 0, got {self.sigma!r}")

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DemandModel:
        """The model of a config's ``stochastic.demand``.

        Parameters
        ----------
        d : dict[str, Any]
            ``{distribution, dispersion, sigma}``; a missing key takes its default.

        Returns
        -------
        DemandModel
            The model.
        """
        return cls(distribution=str(d.get("distribution", "poisson")),
                   dispersion=None if d.get("dispersion") is None else float(d["dispersion"]),
                   sigma=float(d.get("sigma", 0.0)))

    def variance(self, mean: np.ndarray | float) -> np.ndarray:
        """Variance of one count with mean ``mean`` (unconditional on the shock).

        Parameters
        ----------
        mean : numpy.ndarray or float
            The counts' means.

        Returns
        -------
        numpy.ndarray
            The variances, the shape of ``mean``.
        """
        mean = np.asarray(mean, dtype=float)
        s2 = np.exp(self.sigma**2)  # E[S^2]
        if self.distribution == "poisson":
            return mean + mean**2 * (s2 - 1.0)
        return mean + mean**2 * s2 / float(self.dispersion) + mean**2 * (s2 - 1.0)

    def label(self) -> str:
        """Short name of the model.

        Returns
        -------
        str
            ``poisson``, ``nb_k2``, ``poisson_sigma0.2``, ...
        """
        base = "poisson" if self.distribution == "poisson" else f"nb_k{self.dispersion:g}"
        return base + (f"_sigma{self.sigma:g}" if self.sigma > 0 else "")


def day_seed(seed: int, stream: str, case: str, scenario: int) -> np.random.SeedSequence:
    """The SeedSequence of day ``scenario`` of ``stream`` of ``case`` (module docstring).

    Parameters
    ----------
    seed : int
        The streams' seed (>= 0).
    stream : str
        ``"test"`` or ``"train"``.
    case : str
        The case's name.
    scenario : int
        The day's number (>= 0).

    Returns
    -------
    numpy.random.SeedSequence
        ``SeedSequence(seed, spawn_key=(stream id, crc32(case), scenario))``.

    Raises
    ------
    ValueError
        When the stream is unknown or ``seed`` or ``scenario`` is negative.
    """
    if stream not in STREAMS:
        raise ValueError(f"stream must be one of {list(STREAMS)}, got {stream!r}")
    if int(seed) < 0 or int(scenario) < 0:
        raise ValueError(f"seed and scenario must be >= 0, got {seed}, {scenario}")
    case_key = zlib.crc32(str(case).encode())
    return np.random.SeedSequence(int(seed), spawn_key=(STREAMS[stream], case_key, int(scenario)))


def sample_day(mean: np.ndarray, model: DemandModel, rng: np.random.Generator) -> np.ndarray:
    """One day's integer demand drawn around ``mean`` (module docstring).

    Parameters
    ----------
    mean : numpy.ndarray
        The mean counts, e.g. (T, M+1, M+1).
    model : DemandModel
        How the day is drawn.
    rng : numpy.random.Generator
        The day's generator (the shock is drawn first, when there is one).

    Returns
    -------
    numpy.ndarray
        The counts, int64 >= 0, the shape of ``mean``.
    """
    mean = np.asarray(mean, dtype=float)
    shock = 1.0
    if model.sigma > 0:
        shock = float(np.exp(model.sigma * rng.standard_normal() - 0.5 * model.sigma**2))
    lam = mean * shock
    if model.distribution == "poisson":
        out = rng.poisson(lam)
    else:
        k = float(model.dispersion)
        out = rng.negative_binomial(k, k / (k + lam))  # p = 1 where lam = 0: draws 0
    return out.astype(np.int64)


def sample_days(inst: Instance, model: DemandModel, seed: int, n: int, stream: str = "test",
                first: int = 0) -> np.ndarray:
    """Days ``first..first+n-1`` of ``stream``.

    Only routes of R_f get demand (the instance has none elsewhere).

    Parameters
    ----------
    inst : Instance
        The instance whose demand is the mean.
    model : DemandModel
        How the days are drawn.
    seed : int
        The streams' seed.
    n : int
        How many days.
    stream : str
        ``"test"`` (default) or ``"train"``.
    first : int
        The number of the first day (0 by default).

    Returns
    -------
    numpy.ndarray
        Demand of shape (n, T, M+1, M+1), int64.
    """
    mean = np.where(inst.feasible[None], inst.demand, 0)
    out = np.empty((n, *mean.shape), dtype=np.int64)
    for i in range(n):
        rng = np.random.default_rng(day_seed(seed, stream, inst.case, first + i))
        out[i] = sample_day(mean, model, rng)
    return out


def possible_test_days(inst: Instance, model: DemandModel, seed: int, max_days: int) -> np.ndarray:
    """Days ``0..max_days-1`` of the test stream: every day that can be a test day of a
    stage whose cases have at most ``max_days`` (stochastic.precision.max_days).

    Parameters
    ----------
    inst : Instance
        The instance whose demand is the mean.
    model : DemandModel
        How the days are drawn.
    seed : int
        The streams' seed.
    max_days : int
        The most days a case of the stage can have.

    Returns
    -------
    numpy.ndarray
        Demand of shape (max_days, T, M+1, M+1).
    """
    return sample_days(inst, model, int(seed), int(max_days), stream="test")


def training_days(inst: Instance, model: DemandModel, seed: int,
                  exclude: np.ndarray | None = None, first: int = 0) -> Iterator[np.ndarray]:
    """Endless training days of the ``train`` stream, in order from day ``first``.

    Any day equal to one of ``exclude`` is skipped, so training days never equal test days.

    Parameters
    ----------
    inst : Instance
        The instance whose demand is the mean.
    model : DemandModel
        How the days are drawn.
    seed : int
        The streams' seed.
    exclude : numpy.ndarray, optional
        Test days, shape (S, T, M+1, M+1).
    first : int
        The number of the first day drawn (0 by default).

    Yields
    ------
    numpy.ndarray
        A training day (T, M+1, M+1).

    Raises
    ------
    ScenarioError
        After :data:`MAX_SKIPS` skips in a row (a demand so small that nearly every day is
        a test day).
    """
    banned = set()
    if exclude is not None:
        banned = {np.ascontiguousarray(d, dtype=np.int64).tobytes() for d in exclude}
    s, skipped = int(first), 0
    while True:
        day = sample_days(inst, model, seed, 1, stream="train", first=s)[0]
        s += 1
        if day.tobytes() not in banned:
            skipped = 0
            yield day
        else:
            skipped += 1
            if skipped >= MAX_SKIPS:
                raise ScenarioError(f"{inst.case}: {MAX_SKIPS} training days in a row equal test "
                                    "days: the demand leaves too few distinct days")


# --------------------------------------------------------------------------- files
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
