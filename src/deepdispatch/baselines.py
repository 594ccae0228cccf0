"""Baseline dispatch policies: a seeded random policy and a one-step-lookahead greedy.

Both roll the episode forward through :func:`deepdispatch.dynamics.step` (the only
implementation of SPEC section 4); they only choose the joint action of each step.
Every baseline starts from the given placement with full batteries.

``random`` (seeded)
    Each step, each aircraft in order draws uniformly (``numpy.random.default_rng(seed)``)
    among its *individually valid* actions: recharge, wait, and every flight on a route
    of R_f out of its location that its battery covers (rule 1). Pads are not looked at,
    so pad conflicts are left to rule 2 of the dynamics. Drawing among valid actions
    rather than all M+1 codes keeps the policy from wasting most steps on refused
    requests, so it is a (slightly) harder reference.

``greedy`` (deterministic)
    Each step the aircraft decide in order (lowest number first) on a provisional state:
    the demand of step t left by the earlier aircraft, the end-of-step pad occupancy
    (earlier aircraft at their chosen end locations, later ones assumed to stay), and the
    demand of step t+1 already *claimed* by the earlier aircraft. Aircraft i scores:

    - fly to k (route in R_f, battery covers it, a pad free at k):
      (rho * w - rho_o * (C + 1)) * l  -  e * l * v(t)  +  V(k, B - e * l),
      with w = min(C, remaining d_{L,k}(t));
    - wait: V(L, B);
    - recharge (t < T-1 only, battery not full): V(L, B_max) - (B_max - B) * E(t)
      + (B_max - B) * v(t) if the energy may still be needed, i.e. B is below
      min(B_max, (T-1-t) * the longest route's energy);

    where v(t) = the cheapest price of a later step at which charging can still pay
    (steps t+1..T-2; 0 if none) values the energy in the battery, and
    V(k, b) = max(0, best immediate profit of a flight out of k in step t+1 on the
    unclaimed demand with battery b) is a one-step lookahead (0 at t = T-1). It takes the
    best-scoring action (ties: wait, then flights in vertiport order, then recharge),
    updates the provisional state, and claims min(C, demand) of its best route for step
    t+1 from its end location. Because a flight is only chosen into a free pad, the
    joint action always fits the pads and rule 2 never alters it.
"""

from __future__ import annotations

import numpy as np

from deepdispatch import registry
from deepdispatch.dynamics import BATTERY_TOL_KWH, RECHARGE, Trajectory, step
from deepdispatch.instance import Instance

__all__ = ["run_baseline", "random_policy", "random_actions", "greedy_actions", "rollout"]

def rollout(inst: Instance, placement: np.ndarray, policy) -> Trajectory:
    """Run ``policy(t, location, battery_kwh) -> actions (N,)`` through :func:`step`.

    Parameters
    ----------
    inst : Instance
        The instance.
    placement : numpy.ndarray
        (N,) vertiport ids (checked against the pads); batteries start full.
    policy : callable
        ``policy(t, location, battery_kwh) -> actions (N,)``.

    Returns
    -------
    Trajectory
        The episode.
    """
    loc = np.asarray(placement, dtype=np.int64)
    inst.check_placement(loc)
    bat = np.full(inst.N, inst.battery_kwh)
    acts, locs, bats, outs = [], [], [], []
    for t in range(inst.T):
        a = np.asarray(policy(t, loc, bat), dtype=np.int64)
        out = step(inst, t, loc, bat, a)
        acts.append(a)
        locs.append(loc)
        bats.append(bat)
        outs.append(out)
        loc, bat = out.next_location, out.next_battery_kwh
    return Trajectory(
        actions=np.stack(acts), location=np.stack(locs), battery_kwh=np.stack(bats),
        outcomes=tuple(outs),
    )


def random_actions(inst: Instance, rng: np.random.Generator, location: np.ndarray,
                   battery_kwh: np.ndarray) -> np.ndarray:
    """One joint action: per aircraft uniform over recharge, wait, valid flights.

    Parameters
    ----------
    inst : Instance
        The instance.
    rng : numpy.random.Generator
        The random numbers.
    location : numpy.ndarray
        (N,) vertiport ids.
    battery_kwh : numpy.ndarray
        (N,) batteries (kWh).

    Returns
    -------
    numpy.ndarray
        (N,) int64 paper codes.
    """
    energy = inst.energy_kwh
    a = np.empty(inst.N, dtype=np.int64)
    for i in range(inst.N):
        L = int(location[i])
        ok = inst.feasible[L] & (battery_kwh[i] >= energy[L] - BATTERY_TOL_KWH)
        choices = np.r_[RECHARGE, L, np.nonzero(ok)[0]]
        a[i] = choices[rng.integers(choices.size)]
    return a


class _Greedy:
    """The greedy policy of the module docstring; precomputes per-instance arrays."""

    def __init__(self, inst: Instance):
        self.inst = inst
        self.energy = inst.energy_kwh  # (M+1, M+1) kWh
        self.cost = inst.cost_per_seat_mile * inst.seats * inst.miles  # $ per flight
        self.fare_mile = inst.fare_per_passenger_mile * inst.miles  # $ per passenger
        self.max_energy = float(self.energy.max()) if inst.feasible.any() else 0.0
        T = inst.T
        # v[t]: cheapest price over steps t+1..T-2 (a later recharge that can still pay)
        self.v = np.array([
            float(inst.price_per_kwh[t + 1: T - 1].min()) if t + 1 < T - 1 else 0.0
            for t in range(T)
        ])

    def _best_next(self, t: int, k: int, b: float,
                   rem_next: np.ndarray | None) -> tuple[float, int]:
        """(V(k, b), best destination or 0): lookahead value of being at k with b kWh."""
        if rem_next is None:
            return 0.0, 0
        inst = self.inst
        ok = inst.feasible[k] & (b >= self.energy[k] - BATTERY_TOL_KWH)
        if not ok.any():
            return 0.0, 0
        w = np.minimum(inst.capacity, rem_next[k])
        val = w * self.fare_mile[k] - self.cost[k] - self.energy[k] * self.v[t + 1]
        val = np.where(ok, val, -np.inf)
        m = int(np.argmax(val))
        return (float(val[m]), m) if val[m] > 0 else (0.0, 0)

    def __call__(self, t: int, location: np.ndarray, battery_kwh: np.ndarray) -> np.ndarray:
        inst = self.inst
        B_max = inst.battery_kwh
        rem = inst.demand[t].copy()
        rem_next = inst.demand[t + 1].copy() if t + 1 < inst.T else None
        occ = np.bincount(location, minlength=inst.M + 1)
        v = self.v[t]
        price = float(inst.price_per_kwh[t])
        need = min(B_max, (inst.T - 1 - t) * self.max_energy)
        a = np.empty(inst.N, dtype=np.int64)
        for i in range(inst.N):
            L, B = int(location[i]), float(battery_kwh[i])
            # wait
            best_val, _ = self._best_next(t, L, B, rem_next)
            best_a, best_end, best_b = L, L, B
            # flights
            ok = (inst.feasible[L] & (B >= self.energy[L] - BATTERY_TOL_KWH)
                  & (occ < inst.pads))
            for k in np.nonzero(ok)[0]:
                k = int(k)
                w = min(inst.capacity, int(rem[L, k]))
                b_end = B - float(self.energy[L, k])
                val = (w * self.fare_mile[L, k] - self.cost[L, k] - self.energy[L, k] * v
                       + self._best_next(t, k, b_end, rem_next)[0])
                if val > best_val:
                    best_val, best_a, best_end, best_b = val, k, k, b_end
            # recharge
            if t < inst.T - 1 and B < B_max - BATTERY_TOL_KWH:
                bought = B_max - B
                credit = v if B < need - BATTERY_TOL_KWH else 0.0
                val = self._best_next(t, L, B_max, rem_next)[0] - bought * (price - credit)
                if val > best_val:
                    best_val, best_a, best_end, best_b = val, RECHARGE, L, B_max
            a[i] = best_a
            if best_a not in (RECHARGE, L):
                rem[L, best_a] -= min(inst.capacity, int(rem[L, best_a]))
                occ[L] -= 1
                occ[best_a] += 1
            if rem_next is not None:
                val, m = self._best_next(t, best_end, best_b, rem_next)
                if m:
                    rem_next[best_end, m] -= min(inst.capacity, int(rem_next[best_end, m]))
        return a


def random_policy(inst: Instance, seed: int = 0):
    """The seeded random policy as ``policy(t, location, battery_kwh) -> (N,)``.

    Parameters
    ----------
    inst : Instance
        The instance.
    seed : int
        Seed of the policy's random numbers.

    Returns
    -------
    callable
        The policy (:func:`random_actions` on one generator).
    """
    rng = np.random.default_rng(seed)
    return lambda t, loc, bat: random_actions(inst, rng, loc, bat)


def greedy_actions(inst: Instance, t: int, location: np.ndarray,
                   battery_kwh: np.ndarray) -> np.ndarray:
    """The greedy joint action of step t from the given state (see module doc).

    Parameters
    ----------
    inst : Instance
        The instance.
    t : int
        The step.
    location : numpy.ndarray
        (N,) vertiport ids.
    battery_kwh : numpy.ndarray
        (N,) batteries (kWh).

    Returns
    -------
    numpy.ndarray
        (N,) int64 paper codes.
    """
    return _Greedy(inst)(t, np.asarray(location, dtype=np.int64),
                         np.asarray(battery_kwh, dtype=float))


def run_baseline(inst: Instance, name: str, placement: np.ndarray, seed: int = 0) -> Trajectory:
    """Run baseline ``name`` from ``placement``.

    Parameters
    ----------
    inst : Instance
        The instance.
    name : str
        "random" or "greedy".
    placement : numpy.ndarray
        (N,) vertiport ids.
    seed : int
        Seeds the random policy; greedy is deterministic and ignores it.

    Returns
    -------
    Trajectory
        The episode (actions (T, N), states, outcomes).

    Raises
    ------
    ValueError
        For an unknown baseline.
    """
    if name == "random":
        policy = random_policy(inst, seed)
    elif name == "greedy":
        policy = _Greedy(inst)
    else:
        raise ValueError(f"unknown baseline {name!r}; expected one of "
                         f"{list(registry.names(family='baseline'))}")
    return rollout(inst, placement, policy)
