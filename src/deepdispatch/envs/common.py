"""Shared pieces of the environments: reward scaling, cached arrays, dollar info.

Rewards (SPEC section 4), per aircraft and step:

- ``"paper"``: the study's normalised reward (Eq. 7 and 10), flight profit divided by
  ``C * l_max`` and recharge cost divided by ``B_max * E_max``
  (:func:`deepdispatch.dynamics.paper_reward`).
- ``"dollar"``: profit in dollars divided by one constant, ``C * l_max`` (so flights get
  the same reward as in ``"paper"``, and recharges are weighted like any other dollar).
  Its episode return is exactly the episode profit / (C * l_max).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from deepdispatch.dynamics import BATTERY_TOL_KWH, StepOutcome
from deepdispatch.instance import Instance, load_instance

__all__ = ["REWARD_TYPES", "reward_scales", "outcome_reward", "FastArrays", "dollar_info",
           "env_instance", "step_start"]

REWARD_TYPES = ("paper", "dollar")


def step_start(inst: Instance, t: int, location: np.ndarray, battery_kwh: np.ndarray,
               demand_t: np.ndarray | None) -> tuple[int, np.ndarray, np.ndarray]:
    """``(t, location, battery_kwh)`` checked and copied for beginning step ``t`` of
    ``inst`` from any state (the views' ``start_step``).

    Parameters
    ----------
    inst : Instance
        The instance.
    t : int
        The step, 0 <= t < T.
    location : numpy.ndarray
        (N,) vertiport ids.
    battery_kwh : numpy.ndarray
        (N,) battery levels in kWh.
    demand_t : numpy.ndarray, optional
        None or (M+1, M+1) requests of step ``t``.

    Returns
    -------
    tuple[int, numpy.ndarray, numpy.ndarray]
        ``(t, location, battery_kwh)``, the arrays copied (int64, float64).

    Raises
    ------
    ValueError
        Saying which is wrong.
    """
    if not 0 <= int(t) < inst.T:
        raise ValueError(f"step {t} outside 0..{inst.T - 1}")
    loc = np.array(location, dtype=np.int64)
    bat = np.array(battery_kwh, dtype=np.float64)
    if loc.shape != (inst.N,) or bat.shape != (inst.N,):
        raise ValueError(f"location and battery_kwh must have shape ({inst.N},)")
    if demand_t is not None and np.shape(demand_t) != (inst.M + 1, inst.M + 1):
        raise ValueError(f"demand_t must have shape ({inst.M + 1}, {inst.M + 1})")
    return int(t), loc, bat


def env_instance(instance: Instance | str | os.PathLike | dict[str, Any]) -> Instance:
    """The instance an environment runs on: an :class:`Instance`, the path of an instance
    file (``results/instances/<case>.json``, checked by
    :func:`deepdispatch.instance.load_instance`) or such a file's content as a dict.

    Parameters
    ----------
    instance : Instance or str or os.PathLike or dict[str, Any]
        One of those.

    Returns
    -------
    Instance
        The instance.

    Raises
    ------
    TypeError
        When ``instance`` is none of those.
    """
    if isinstance(instance, Instance):
        return instance
    if isinstance(instance, dict):
        return Instance.from_dict(instance)
    if isinstance(instance, (str, os.PathLike)):
        return load_instance(instance)
    raise TypeError("instance must be an Instance, a path or a dict, got "
                    f"{type(instance).__name__}")


def reward_scales(inst: Instance, reward: str) -> tuple[float, float]:
    """(flight divisor, recharge divisor) in dollars per reward unit for ``reward``.

    Parameters
    ----------
    inst : Instance
        The instance.
    reward : str
        One of :data:`REWARD_TYPES` (module docstring).

    Returns
    -------
    tuple[float, float]
        (flight divisor, recharge divisor).

    Raises
    ------
    ValueError
        When ``reward`` is unknown.
    """
    if reward not in REWARD_TYPES:
        raise ValueError(f"reward must be one of {REWARD_TYPES}, got {reward!r}")
    flight = inst.capacity * inst.l_max
    recharge = inst.battery_kwh * inst.e_max if reward == "paper" else flight
    return float(flight), float(recharge)


def outcome_reward(outcome: StepOutcome, scales: tuple[float, float]) -> np.ndarray:
    """Per-aircraft reward (N,) of a real step outcome under ``scales``.

    Parameters
    ----------
    outcome : StepOutcome
        The step's outcome.
    scales : tuple[float, float]
        (flight divisor, recharge divisor) of :func:`reward_scales`.

    Returns
    -------
    numpy.ndarray
        (N,) rewards.
    """
    flight = (outcome.revenue - outcome.operating_cost) / scales[0]
    recharge = outcome.charging_cost / scales[1]
    return flight - recharge


def dollar_info(outcome: StepOutcome) -> dict[str, float]:
    """Dollar components of one step (sums over aircraft).

    Parameters
    ----------
    outcome : StepOutcome
        The step's outcome.

    Returns
    -------
    dict[str, float]
        revenue, operating_cost, charging_cost and profit.
    """
    revenue = float(outcome.revenue.sum())
    operating_cost = float(outcome.operating_cost.sum())
    charging_cost = float(outcome.charging_cost.sum())
    return {"revenue": revenue, "operating_cost": operating_cost, "charging_cost": charging_cost,
            "profit": revenue - operating_cost - charging_cost}


@dataclass(frozen=True)
class FastArrays:
    """Instance arrays cached once per environment (the Instance recomputes properties).

    routes_j/routes_k: (R,) origin/destination ids of the feasible routes (demand
    vector order); energy (M+1, M+1) kWh; d_scale: largest demand of the instance
    (passengers, >= 1), used to normalise demand observations.
    """

    M: int
    N: int
    T: int
    pads: np.ndarray
    feasible: np.ndarray
    miles: np.ndarray
    energy: np.ndarray
    need: np.ndarray  # energy - tolerance: a flight is valid when battery >= need
    routes_j: np.ndarray
    routes_k: np.ndarray
    d_scale: float
    e_max: float
    b_max: float

    @classmethod
    def of(cls, inst: Instance) -> FastArrays:
        """The arrays of ``inst``.

        Parameters
        ----------
        inst : Instance
            The instance.

        Returns
        -------
        FastArrays
            Its cached arrays.
        """
        origins, destinations = np.nonzero(inst.feasible)
        energy = np.asarray(inst.energy_kwh, dtype=np.float64)
        need = np.where(inst.feasible, energy - BATTERY_TOL_KWH, np.inf)
        return cls(
            M=inst.M, N=inst.N, T=inst.T,
            pads=np.asarray(inst.pads, dtype=np.int64),
            feasible=np.asarray(inst.feasible),
            miles=np.asarray(inst.miles, dtype=np.float64),
            energy=energy, need=need,
            routes_j=origins.astype(np.int64), routes_k=destinations.astype(np.int64),
            d_scale=float(max(1, int(inst.demand.max()) if inst.demand.size else 1)),
            e_max=float(inst.e_max), b_max=float(inst.battery_kwh),
        )
