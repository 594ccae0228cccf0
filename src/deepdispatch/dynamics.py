"""The dynamics of SPEC section 4: the one implementation everything calls.

The environments, the optimiser's plan replay, the baselines and the tests all step the
system through :func:`step` (one joint action) or :func:`simulate` (a whole plan).
:func:`step_batch` applies the same rules to B independent states at once (numpy over a
leading batch axis, the same arithmetic per row, so the same floats bit for bit; tested
against :func:`step`): for callers that score many plans, such as the local search.

Conventions: aircraft are numbered 0..N-1, a lower number has priority. Locations are
vertiport *ids* 1..M; instance arrays are padded at index 0 so ids index them directly
(see :mod:`deepdispatch.instance`). Action per aircraft (paper encoding): ``0`` = recharge;
``k in 1..M``: wait when ``k == L_i``, otherwise fly to ``k``.

One joint step (SPEC section 4):

1. A flight request is *valid* when (L_i, k) is in R_f and B_i >= e * l - 1e-9;
   an invalid flight becomes a wait.
2. Pad resolution on end-of-step occupancy: while some vertiport is over its pads, take
   the lowest-numbered such vertiport and drop its highest-numbered incoming flight (it
   becomes a wait). Departures free pads in the same step.
3. Passengers: flights in aircraft order take w_i = min(C, remaining d_jk(t)).
4. A flight moves the aircraft and uses e * l kWh; a recharge fills the battery and buys
   (B_max - B_i) kWh at E(t); a wait changes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deepdispatch.instance import Instance

__all__ = [
    "RECHARGE", "WAIT", "FLIGHT", "REFUSED_NONE", "REFUSED_INVALID", "REFUSED_PADS",
    "BATTERY_TOL_KWH", "StepOutcome", "Trajectory", "check_actions", "valid_flights",
    "resolve_pads", "assign_passengers", "step", "BatchOutcome", "step_batch", "simulate",
    "paper_reward",
]

RECHARGE = 0  # action code for a recharge

# Applied kind of an aircraft's move in a step.
WAIT, FLIGHT, RECHARGE_KIND = 0, 1, 2
# Why a requested flight became a wait.
REFUSED_NONE, REFUSED_INVALID, REFUSED_PADS = 0, 1, 2

BATTERY_TOL_KWH = 1e-9  # rule 1's tolerance on the battery check


@dataclass(frozen=True)
class _Outcome:
    """The fields of :class:`StepOutcome` and :class:`BatchOutcome`, defined once."""

    kind: np.ndarray
    refused: np.ndarray
    next_location: np.ndarray
    next_battery_kwh: np.ndarray
    passengers: np.ndarray
    miles: np.ndarray
    energy_bought_kwh: np.ndarray
    revenue: np.ndarray
    operating_cost: np.ndarray
    charging_cost: np.ndarray
    remaining_demand: np.ndarray  # (M+1, M+1) demand of step t left after this step

    @property
    def profit(self) -> np.ndarray:
        """Per-aircraft profit (dollars): revenue - operating cost - charging cost; shape
        (N,) for a :class:`StepOutcome`, (B, N) for a :class:`BatchOutcome`."""
        return self.revenue - self.operating_cost - self.charging_cost


@dataclass(frozen=True)
class StepOutcome(_Outcome):
    """What one joint step did. Per-aircraft arrays have shape (N,); money in dollars,
    energy in kWh, miles in statute miles.

    Attributes
    ----------
    kind, refused : numpy.ndarray
        WAIT / FLIGHT / RECHARGE_KIND as applied; why a requested flight became a wait (REFUSED_*).
    next_location, next_battery_kwh : numpy.ndarray
        Vertiport ids and batteries (kWh) after the step.
    passengers, miles, energy_bought_kwh : numpy.ndarray
        Passengers carried, miles flown and energy bought by a recharge (kWh).
    revenue, operating_cost, charging_cost : numpy.ndarray
        Fares earned, flight operating cost and cost of the energy bought ($).
    remaining_demand : numpy.ndarray
        (M+1, M+1) demand of step t left after this step.
    profit : numpy.ndarray
        Per-aircraft profit ($): revenue - operating cost - charging cost.
    total_profit : float
        The step's profit over all aircraft ($).
    """

    @property
    def total_profit(self) -> float:
        """The step's profit over all aircraft ($)."""
        return float(self.profit.sum())


def check_actions(inst: Instance, actions: np.ndarray) -> np.ndarray:
    """Return ``actions`` as an int64 array of shape (N,), or raise ValueError.

    Parameters
    ----------
    inst : Instance
        The instance.
    actions : numpy.ndarray
        (N,) joint action, paper codes (integers, also as floats).

    Returns
    -------
    numpy.ndarray
        (N,) int64 actions.

    Raises
    ------
    ValueError
        For a wrong shape, a non-integer, or a code outside 0..M.
    """
    a = np.asarray(actions)
    if a.shape != (inst.N,):
        raise ValueError(f"joint action must have shape ({inst.N},), got {a.shape}")
    if not np.issubdtype(a.dtype, np.integer):
        if not np.all(np.equal(np.mod(a, 1), 0)):
            raise ValueError(f"actions must be integers, got {a}")
    a = a.astype(np.int64)
    if a.min() < 0 or a.max() > inst.M:
        raise ValueError(f"actions must be in 0..{inst.M} "
                         f"(0 = recharge, k = vertiport id), got {a}")
    return a


def valid_flights(inst: Instance, location: np.ndarray, battery_kwh: np.ndarray,
                  actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rule 1: which flights are requested and which of them are valid.

    Parameters
    ----------
    inst : Instance
        The instance.
    location, battery_kwh, actions : numpy.ndarray
        (N,) vertiport ids, batteries (kWh) and paper codes.

    Returns
    -------
    requested : numpy.ndarray
        (N,) bool: the action asks for a flight (not a recharge, not the own vertiport).
    valid : numpy.ndarray
        (N,) bool: requested, on a route of R_f, and the battery holds its energy.
    """
    requested = (actions != RECHARGE) & (actions != location)
    dest = np.where(requested, actions, location)
    valid = (
        requested
        & inst.feasible[location, dest]
        & (battery_kwh >= inst.energy_kwh[location, dest] - BATTERY_TOL_KWH)
    )
    return requested, valid


def resolve_pads(inst: Instance, location: np.ndarray, dest: np.ndarray,
                 flying: np.ndarray) -> np.ndarray:
    """Rule 2. Return the flight mask after end-of-step pad resolution.

    Parameters
    ----------
    inst : Instance
        The instance.
    location, dest : numpy.ndarray
        (N,) vertiport ids and each aircraft's requested destination (used where ``flying``).
    flying : numpy.ndarray
        (N,) bool: the valid flights; not modified.

    Returns
    -------
    numpy.ndarray
        (N,) bool flights left after pad resolution.

    Raises
    ------
    ValueError
        When a vertiport is over its pads with no incoming flight (so it was before the step).
    """
    flying = flying.copy()
    size = inst.M + 1
    while True:
        end = np.where(flying, dest, location)
        occ = np.bincount(end, minlength=size)
        over = np.nonzero(occ > inst.pads)[0]
        if over.size == 0:
            return flying
        k = over[0]
        incoming = np.nonzero(flying & (dest == k))[0]
        if incoming.size == 0:  # only possible from a state that was already over its pads
            raise ValueError(
                f"vertiport {int(k)} is over its {int(inst.pads[k])} pads with no incoming "
                "flight: the state before the step already broke the pad limit"
            )
        flying[incoming[-1]] = False


def assign_passengers(inst: Instance, remaining: np.ndarray, location: np.ndarray,
                      dest: np.ndarray, flying: np.ndarray) -> np.ndarray:
    """Rule 3. Passengers per aircraft: the r-th flight (in aircraft order) on a route with
    demand d takes clip(d - r * C, 0, C), which equals taking min(C, remaining) one flight
    at a time.

    Parameters
    ----------
    inst : Instance
        The instance.
    remaining : numpy.ndarray
        (M+1, M+1) demand of the step; not modified.
    location, dest : numpy.ndarray
        (N,) vertiport ids and destinations (used where ``flying``).
    flying : numpy.ndarray
        (N,) bool flights.

    Returns
    -------
    numpy.ndarray
        (N,) int64 passengers.
    """
    w = np.zeros(inst.N, dtype=np.int64)
    idx = np.nonzero(flying)[0]
    if idx.size == 0:
        return w
    route = location[idx] * (inst.M + 1) + dest[idx]
    order = np.argsort(route, kind="stable")  # stable keeps aircraft order within a route
    r_sorted = route[order]
    first = np.r_[True, r_sorted[1:] != r_sorted[:-1]]
    group_start = np.maximum.accumulate(np.where(first, np.arange(idx.size), 0))
    rank = np.empty(idx.size, dtype=np.int64)
    rank[order] = np.arange(idx.size) - group_start
    d = remaining.reshape(-1)[route]
    w[idx] = np.clip(d - rank * inst.capacity, 0, inst.capacity)
    return w


def step(inst: Instance, t: int, location: np.ndarray, battery_kwh: np.ndarray,
         actions: np.ndarray, demand: np.ndarray | None = None) -> StepOutcome:
    """Apply one joint action in step ``t`` (rules 1-4 of SPEC section 4).

    Parameters
    ----------
    inst : Instance
        The instance.
    t : int
        The step.
    location, battery_kwh, actions : numpy.ndarray
        (N,) vertiport ids, batteries in [0, B_max] (kWh) and paper codes.
    demand : numpy.ndarray, optional
        The (M+1, M+1) demand of step t (defaults to ``inst.demand[t]``).

    Returns
    -------
    StepOutcome
        What the step did.

    Raises
    ------
    ValueError
        For bad actions, or a state already over some vertiport's pads.
    """
    location = np.asarray(location, dtype=np.int64)
    battery_kwh = np.asarray(battery_kwh, dtype=np.float64)
    a = check_actions(inst, actions)
    d = inst.demand[t] if demand is None else demand

    requested, valid = valid_flights(inst, location, battery_kwh, a)
    dest = np.where(requested, a, location)
    flying = resolve_pads(inst, location, dest, valid)
    recharge = a == RECHARGE

    refused = np.full(inst.N, REFUSED_NONE, dtype=np.int8)
    refused[requested & ~valid] = REFUSED_INVALID
    refused[valid & ~flying] = REFUSED_PADS

    w = assign_passengers(inst, d, location, dest, flying)
    remaining = d.copy()
    if flying.any():
        np.subtract.at(remaining, (location[flying], dest[flying]), w[flying])
    return StepOutcome(refused=refused, remaining_demand=remaining,
                       **_moves(inst, t, location, battery_kwh, recharge=recharge, flying=flying,
                                dest=dest, w=w))


def _moves(inst: Instance, t: int, location: np.ndarray, battery_kwh: np.ndarray, *,
           recharge: np.ndarray, flying: np.ndarray, dest: np.ndarray,
           w: np.ndarray) -> dict[str, np.ndarray]:
    """Rule 4 and the dollars, elementwise over any shape ((N,) for :func:`step`, (B, N) for
    :func:`step_batch`): the outcome fields but ``refused`` and ``remaining_demand``."""
    miles = np.where(flying, inst.miles[location, dest], 0.0)
    used = miles * inst.kwh_per_mile
    bought = np.where(recharge, inst.battery_kwh - battery_kwh, 0.0)
    # clamp at 0: rule 1's 1e-9 tolerance and float round-off (e.g. 140 - 3 * 46.666...)
    # could otherwise leave a battery a hair below empty, outside [0, B_max]
    next_battery = np.where(recharge, inst.battery_kwh, np.maximum(battery_kwh - used, 0.0))
    return {
        "kind": np.where(flying, FLIGHT, np.where(recharge, RECHARGE_KIND, WAIT)).astype(np.int8),
        "next_location": np.where(flying, dest, location),
        "next_battery_kwh": next_battery,
        "passengers": w,
        "miles": miles,
        "energy_bought_kwh": bought,
        "revenue": inst.fare_per_passenger_mile * w * miles,
        "operating_cost": inst.cost_per_seat_mile * inst.seats * miles,
        "charging_cost": bought * inst.price_per_kwh[t],
    }


@dataclass(frozen=True)
class BatchOutcome(_Outcome):
    """What :func:`step_batch` did to B states: every :class:`StepOutcome` field with a
    leading batch axis ((B, N) per aircraft, remaining_demand (B, M+1, M+1)); row b is
    the StepOutcome of :func:`step` on state b, bit for bit.

    Attributes
    ----------
    total_profit : numpy.ndarray
        (B,) profit of each state's step.
    """

    @property
    def total_profit(self) -> np.ndarray:
        """(B,) profit of each state's step: row b equals ``step(...).total_profit``."""
        return self.profit.sum(axis=1)

    def row(self, b: int) -> StepOutcome:
        """The :class:`StepOutcome` of state b.

        Parameters
        ----------
        b : int
            The state's row.

        Returns
        -------
        StepOutcome
            Row b of every field.
        """
        return StepOutcome(**{f: getattr(self, f)[b] for f in StepOutcome.__dataclass_fields__})


def step_batch(inst: Instance, t: int, location: np.ndarray, battery_kwh: np.ndarray,
               actions: np.ndarray, demand: np.ndarray | None = None) -> BatchOutcome:
    """:func:`step` on B independent states of step ``t`` at once, rules 1-4 row by row.

    Rule 2's loop drops, in every state still over some pads, that state's flight
    :func:`resolve_pads` would drop next, until none is over.

    Parameters
    ----------
    inst : Instance
        The instance.
    t : int
        The step.
    location, battery_kwh, actions : numpy.ndarray
        (B, N) vertiport ids, batteries (kWh) and paper codes.
    demand : numpy.ndarray, optional
        Step t's demand, (M+1, M+1) for every state or (B, M+1, M+1) one per state
        (default ``inst.demand[t]``).

    Returns
    -------
    BatchOutcome
        What the step did to each state.

    Raises
    ------
    ValueError
        For a bad shape or action, or a state already over some vertiport's pads.
    """
    loc, bat, a, d = _batch_inputs(inst, t, location, battery_kwh, actions, demand)
    # rule 1
    requested = (a != RECHARGE) & (a != loc)
    dest = np.where(requested, a, loc)
    valid = (requested & inst.feasible[loc, dest]
             & (bat >= inst.energy_kwh[loc, dest] - BATTERY_TOL_KWH))
    flying = _resolve_pads_batch(inst, loc, dest, valid)
    recharge = a == RECHARGE

    refused = np.full(loc.shape, REFUSED_NONE, dtype=np.int8)
    refused[requested & ~valid] = REFUSED_INVALID
    refused[valid & ~flying] = REFUSED_PADS

    w = _passengers_batch(inst, d, loc, dest, flying)
    remaining = np.array(d)  # a writable copy, d's dtype (as step's d.copy())
    if flying.any():
        bi, ii = np.nonzero(flying)
        np.subtract.at(remaining, (bi, loc[bi, ii], dest[bi, ii]), w[bi, ii])
    return BatchOutcome(refused=refused, remaining_demand=remaining,
                        **_moves(inst, t, loc, bat, recharge=recharge, flying=flying, dest=dest,
                                 w=w))


def _batch_inputs(
    inst: Instance, t: int, location: np.ndarray, battery_kwh: np.ndarray, actions: np.ndarray,
    demand: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`step_batch`'s inputs checked and as arrays: location and actions (B, N) int64,
    battery_kwh (B, N) float64, demand (B, M+1, M+1); ValueError on a bad shape or action."""
    loc = np.asarray(location, dtype=np.int64)
    bat = np.asarray(battery_kwh, dtype=np.float64)
    a = np.asarray(actions)
    B, N, M = loc.shape[0], inst.N, inst.M
    if loc.shape != (B, N) or bat.shape != (B, N) or a.shape != (B, N):
        raise ValueError(f"location, battery_kwh and actions must have shape (B, {N}), got "
                         f"{loc.shape}, {bat.shape} and {a.shape}")
    if not np.issubdtype(a.dtype, np.integer) and not np.all(np.equal(np.mod(a, 1), 0)):
        raise ValueError("actions must be integers")
    a = a.astype(np.int64)
    if B and (a.min() < 0 or a.max() > M):
        raise ValueError(f"actions must be in 0..{M} (0 = recharge, k = vertiport id)")
    size = M + 1
    d = inst.demand[t] if demand is None else np.asarray(demand)
    d = np.broadcast_to(d, (B, size, size)) if d.ndim == 2 else d
    if d.shape != (B, size, size):
        raise ValueError(f"demand must have shape ({size}, {size}) or ({B}, {size}, {size}), "
                         f"got {d.shape}")
    return loc, bat, a, d


def _resolve_pads_batch(inst: Instance, loc: np.ndarray, dest: np.ndarray,
                        valid: np.ndarray) -> np.ndarray:
    """Rule 2 on (B, N) states, the flight mask after pad resolution: in each state over some
    pads, drop the highest-numbered flight into the lowest-numbered such vertiport, until no
    state is over (as :func:`resolve_pads` per state)."""
    B, N = loc.shape
    size = inst.M + 1
    flying = valid.copy()
    offsets = (np.arange(B) * size)[:, None]
    while True:
        end = np.where(flying, dest, loc)
        occ = np.bincount((end + offsets).ravel(), minlength=B * size).reshape(B, size)
        over = occ > inst.pads[None, :]
        rows = np.nonzero(over.any(axis=1))[0]
        if rows.size == 0:
            return flying
        k = over[rows].argmax(axis=1)  # lowest-numbered vertiport over its pads
        incoming = flying[rows] & (dest[rows] == k[:, None])
        has = incoming.any(axis=1)
        if not has.all():
            b = int(rows[~has][0])
            raise ValueError(
                f"state {b}: vertiport {int(k[~has][0])} is over its "
                f"{int(inst.pads[k[~has][0]])} pads with no incoming flight: the state before the "
                "step already broke the pad limit")
        last = N - 1 - incoming[:, ::-1].argmax(axis=1)  # highest-numbered incoming flight
        flying[rows, last] = False


def _passengers_batch(inst: Instance, d: np.ndarray, loc: np.ndarray, dest: np.ndarray,
                      flying: np.ndarray) -> np.ndarray:
    """Rule 3 on (B, N) states: the r-th flight (aircraft order) on a route takes
    clip(d - r C, 0, C); (B, N) int64 passengers."""
    B, N = loc.shape
    size = inst.M + 1
    route = np.where(flying, loc * size + dest, -1)
    earlier = np.tri(N, N, -1, dtype=bool)  # earlier[i, j]: j < i
    same = (route[:, :, None] == route[:, None, :]) & flying[:, None, :] & earlier[None, :, :]
    rank = same.sum(axis=2)
    dem = d[np.arange(B)[:, None], loc, dest]
    return np.where(flying, np.clip(dem - rank * inst.capacity, 0, inst.capacity),
                    0).astype(np.int64)


def paper_reward(inst: Instance, outcome: StepOutcome, t: int) -> np.ndarray:
    """Per-aircraft normalised reward of the study (Eq. 7 and 10).

    flight: (w * rho - rho_o * (C + 1)) * l / (C * l_max);
    recharge: -(B_max - B) * E(t) / (B_max * E_max); wait: 0.

    Parameters
    ----------
    inst : Instance
        The instance.
    outcome : StepOutcome
        The step's outcome.
    t : int
        The step (unused: the price is already in the outcome's charging cost).

    Returns
    -------
    numpy.ndarray
        (N,) rewards.
    """
    flight = (
        (outcome.passengers * inst.fare_per_passenger_mile - inst.cost_per_seat_mile * inst.seats)
        * outcome.miles
        / (inst.capacity * inst.l_max)
    )
    recharge = -outcome.charging_cost / (inst.battery_kwh * inst.e_max)
    del t  # the price is already in the outcome's charging cost
    return np.where(outcome.kind == FLIGHT, flight,
                    np.where(outcome.kind == RECHARGE_KIND, recharge, 0.0))


@dataclass(frozen=True)
class Trajectory:
    """A whole episode. Arrays have shape (T, N) unless noted; money in dollars.

    Attributes
    ----------
    actions : numpy.ndarray
        The plan, int64 paper codes.
    location, battery_kwh : numpy.ndarray
        Vertiport ids and batteries (kWh) at the start of every step.
    outcomes : tuple[StepOutcome, ...]
        The T steps' outcomes.
    profit : numpy.ndarray
        Per-aircraft profit of every step.
    total_profit : float
        The episode's profit.
    """

    actions: np.ndarray
    location: np.ndarray
    battery_kwh: np.ndarray
    outcomes: tuple[StepOutcome, ...]

    def stacked(self, name: str) -> np.ndarray:
        """Stack one StepOutcome field over steps.

        Parameters
        ----------
        name : str
            The field, e.g. ``"passengers"``.

        Returns
        -------
        numpy.ndarray
            (T, N) the field per step.
        """
        return np.stack([getattr(o, name) for o in self.outcomes])

    @property
    def profit(self) -> np.ndarray:
        """(T, N) per-aircraft profit of every step."""
        return np.stack([o.profit for o in self.outcomes])

    @property
    def total_profit(self) -> float:
        """The episode's profit (dollars)."""
        return float(self.profit.sum())


def simulate(inst: Instance, initial_location: np.ndarray, actions: np.ndarray,
             initial_battery_kwh: np.ndarray | None = None) -> Trajectory:
    """Replay a plan: ``actions`` of shape (T, N) from ``initial_location``.

    Parameters
    ----------
    inst : Instance
        The instance.
    initial_location, actions : numpy.ndarray
        (N,) vertiport ids at t = 0 and the (T, N) paper codes.
    initial_battery_kwh : numpy.ndarray, optional
        (N,) batteries at t = 0 (kWh); they start full unless given.

    Returns
    -------
    Trajectory
        The episode.

    Raises
    ------
    ValueError
        For a plan of the wrong shape, a placement that does not fit the pads
        (:class:`~deepdispatch.instance.InstanceError`) or bad actions.
    """
    actions = np.asarray(actions)
    if actions.shape != (inst.T, inst.N):
        raise ValueError(f"plan must have shape (T, N) = ({inst.T}, {inst.N}), got {actions.shape}")
    loc = np.asarray(initial_location, dtype=np.int64)
    inst.check_placement(loc)
    bat = (
        np.full(inst.N, inst.battery_kwh)
        if initial_battery_kwh is None
        else np.asarray(initial_battery_kwh, dtype=np.float64)
    )
    locs, bats, outs = [], [], []
    for t in range(inst.T):
        locs.append(loc)
        bats.append(bat)
        out = step(inst, t, loc, bat, actions[t])
        outs.append(out)
        loc, bat = out.next_location, out.next_battery_kwh
    return Trajectory(actions=actions.astype(np.int64), location=np.stack(locs),
                      battery_kwh=np.stack(bats), outcomes=tuple(outs))
