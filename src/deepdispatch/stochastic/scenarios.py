"""Sampled days (SPEC section 9): the demand model and the seeded streams.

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

The scenario files that hold the days, and the instance of one day, are in
:mod:`deepdispatch.stochastic.scenario_files`; both modules raise :class:`ScenarioError`.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from deepdispatch.instance import Instance

__all__ = [
    "DISTRIBUTIONS",
    "STREAMS",
    "DemandModel",
    "ScenarioError",
    "day_seed",
    "sample_day",
    "sample_days",
    "training_days",
    "possible_test_days",
]

DISTRIBUTIONS = ("poisson", "negative_binomial")
STREAMS = {"test": 0, "train": 1}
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
