"""The turn-by-turn process both multi-agent views share (SPEC section 4).

Within step t, aircraft 0, 1, ..., N-1 choose a paper action code (0 = recharge,
k = vertiport id) one after another. Aircraft i observes the *provisional* state: the
choices of aircraft 0..i-1 already applied (rule 1 validity, their new location and
battery, rule 3 passengers taken from the remaining demand; no pad resolution), plus its
own identity. After aircraft N-1 the joint action is applied by
:func:`deepdispatch.dynamics.step` (rules 1-4), which alone sets the next state and the
dollars; the provisional state only shapes the observations.

:class:`SequentialCore` is that state machine (provisional state, observation, action
mask, the real transition when a step closes) and :class:`ObsLayout` where each block of
its observation starts. The views over it, :class:`~deepdispatch.envs.multi.MultiDispatchEnv`
and :class:`~deepdispatch.envs.multi.SequentialDispatchEnv`, are in
:mod:`deepdispatch.envs.multi`.

Observation of aircraft i (float32, shape (n_obs,), normalised to [0, 1]; price in [-1, 1]):

==========================  ==========  ============================================
block                       size        content
==========================  ==========  ============================================
time                        1           t / T
batteries                   N           provisional B_j / B_max
locations                   N * M       provisional location of each aircraft, one-hot
price                       1           E(t) / E_max
demand                      R           remaining d_jk(t) / d_max on feasible routes
identity                    N           one-hot of i
own state                   M + 1       own location one-hot, own B_i / B_max
extra (obs_extra)           6 M + 1     free pads (pads_k - committed_k) / pads_k (>= 0);
                                        from the own location l to each k: min(d_lk, C) / C,
                                        d_lk / d_max, l_lk / l_max, battery left after the
                                        flight / B_max (0 if not valid); outbound demand of
                                        each k in step t+1 / ((M-1) d_max); E(t+1) / E_max
mask (obs_mask)             M + 1       the action mask below, 0/1 (last entries)
==========================  ==========  ============================================

Action mask of aircraft i (int8, (M+1,)): a flight to k is allowed when rule 1 makes it
valid and fewer than pads_k aircraft are *committed* to end at k (earlier aircraft's
provisional end locations plus later aircraft that have no valid flight at all). When
staying would overfill its own vertiport and some flight is allowed, recharge and wait
are masked (the aircraft must leave). Followed by every aircraft, such masks make the
provisional state the real one (pad resolution never drops a flight), and they allow two
full vertiports to swap aircraft. Masks never change the dynamics.

Requests other than the instance's (uncertain demand, :mod:`deepdispatch.stochastic`):
the instance is then the *forecast* and an episode's requests may differ from it.
:meth:`SequentialCore.set_demand` (or ``SequentialDispatchEnv.reset(options={"demand":
...})``) plays the episode on other (T, M+1, M+1) requests: each step's remaining demand
and its real transition use them, while the observation's next-step features (extra
block) and every normalisation constant (d_max, E_max) stay the instance's, so the
observation at step t holds the realized requests of step t and only the forecast of
step t+1, as an online dispatcher knows them. :meth:`SequentialCore.start_step` begins a
step from any state and requests (the online policy of a trained network). A demand
above the instance's d_max gives demand features above 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from deepdispatch.dynamics import step as dynamics_step
from deepdispatch.envs.common import (
    FastArrays,
    dollar_info,
    outcome_reward,
    reward_scales,
    step_start,
)
from deepdispatch.instance import Instance
from deepdispatch.plans import initial_placement

__all__ = ["ObsLayout", "SequentialCore"]


@dataclass(frozen=True)
class ObsLayout:
    """Where each block of the observation starts (indices into the (size,) vector; the
    table of the module docstring). Time is entry 0.

    battery: N provisional batteries; location: N one-hot blocks of M; price: one entry;
    demand: R remaining demands; identity: N entries; own: own location one-hot (M) and
    own battery; extra: the obs_extra block (free pads first; empty without obs_extra);
    mask: the obs_mask block (empty without obs_mask); size: the observation's length.
    """

    battery: int
    location: int
    price: int
    demand: int
    identity: int
    own: int
    extra: int
    mask: int
    size: int

    @classmethod
    def of(cls, N: int, M: int, R: int, obs_extra: bool, obs_mask: bool) -> ObsLayout:
        """The layout of an observation with these sizes and optional blocks.

        Parameters
        ----------
        N : int
            Aircraft.
        M : int
            Vertiports.
        R : int
            Feasible routes.
        obs_extra : bool
            With the extra block.
        obs_mask : bool
            With the mask block.

        Returns
        -------
        ObsLayout
            The layout.
        """
        price = 1 + N + N * M
        demand = price + 1
        identity = demand + R
        own = identity + N
        extra = own + M + 1
        mask = extra + (6 * M + 1 if obs_extra else 0)
        return cls(battery=1, location=1 + N, price=price, demand=demand, identity=identity,
                   own=own, extra=extra, mask=mask, size=mask + (M + 1 if obs_mask else 0))


class SequentialCore:
    """State machine of the turn-by-turn process shared by both views.

    Attributes: t (step), i (aircraft to decide), location/battery (N,) at the start of
    the step, provisional_location/provisional_battery (N,) the same with the choices of
    aircraft 0..i-1 applied, demand (T, M+1, M+1) the episode's requests (the instance's
    unless :meth:`set_demand`), step_demand (M+1, M+1) the requests of step t,
    remaining_demand (M+1, M+1) the requests of step t not yet taken by a decision,
    actions (T, N) chosen so far, last_outcome (StepOutcome of the last closed step),
    arrays (the instance's :class:`~deepdispatch.envs.common.FastArrays`), layout (the
    observation's :class:`ObsLayout`), n_obs (the observation's length).

    Parameters
    ----------
    inst : Instance
        The instance.
    placement : numpy.ndarray, optional
        (N,) initial vertiport ids, None for the deterministic fill
        (:func:`~deepdispatch.plans.initial_placement`).
    reward : str, default "paper"
        "paper" or "dollar" (see :mod:`deepdispatch.envs.common`).
    obs_mask : bool, default False
        The observation's mask block.
    obs_extra : bool, default False
        The observation's extra block.
    """

    def __init__(self, inst: Instance, placement, reward: str = "paper", *,
                 obs_mask: bool = False, obs_extra: bool = False):
        self.inst = inst
        self.arrays = arrays = FastArrays.of(inst)
        self.reward_type = reward
        self.scales = reward_scales(inst, reward)
        self.placement = initial_placement(inst, placement)
        self.obs_mask, self.obs_extra = obs_mask, obs_extra
        N, M, R = arrays.N, arrays.M, arrays.routes_j.size
        self.layout = layout = ObsLayout.of(N, M, R, obs_extra, obs_mask)
        self.n_obs = layout.size
        low = np.zeros(self.n_obs, dtype=np.float32)
        high = np.ones(self.n_obs, dtype=np.float32)
        low[layout.price] = -1.0  # a negative price is clipped at -E_max
        if obs_extra:
            low[layout.mask - 1] = -1.0  # the extra block's last entry, E(t+1) / E_max
        # extra-feature constants: row t holds step t+1's outbound demand per vertiport and price
        demand = np.asarray(inst.demand, dtype=np.float64)
        outbound = demand.sum(axis=2)[:, 1:] / (max(M - 1, 1) * arrays.d_scale)  # (T, M)
        next_outbound = np.vstack([outbound[1:], np.zeros((2, M))]).astype(np.float32)
        next_price = (np.r_[np.asarray(inst.price_per_kwh, dtype=np.float64)[1:], 0.0, 0.0]
                      / arrays.e_max)
        self._next_step_features = np.hstack(
            [next_outbound, np.maximum(next_price, -1.0).astype(np.float32)[:, None]])
        # row l: miles from l to each vertiport / l_max
        self._miles_features = (arrays.miles[:, 1:] * (1.0 / inst.l_max)).astype(np.float32)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        # constants of the hot path
        self._capacity = inst.capacity
        self._fare_per_passenger_mile = inst.fare_per_passenger_mile
        self._cost_per_aircraft_mile = inst.cost_per_seat_mile * inst.seats
        self._price_per_kwh = np.asarray(inst.price_per_kwh, dtype=np.float64)
        self._pads = arrays.pads
        # observe's free pads of vertiports 1..M: (pads_k - committed_k) / pads_k, 0 pads -> 0
        self._vertiport_pads = arrays.pads[1:]
        self._inv_vertiport_pads = np.where(arrays.pads > 0, 1.0 / np.maximum(arrays.pads, 1),
                                            0.0)[1:]
        # one-hot column of aircraft n at id k: location block start + base[n] + k
        self._location_column_base = np.arange(N) * M - 1
        # observation index of the remaining-demand feature of route (j, k)
        self._demand_column = np.zeros((M + 1, M + 1), dtype=np.int64)
        self._demand_column[arrays.routes_j, arrays.routes_k] = layout.demand + np.arange(R)
        # observe's route-demand features from the own location l, one operation for both:
        # row l of remaining_demand twice, capped at C then divided by C, then divided by d_max
        self._route_demand_ids = np.r_[1:M + 1, 1:M + 1]
        self._route_demand_cap = np.r_[np.full(M, float(self._capacity)), np.full(M, np.inf)]
        self._route_demand_divisor = np.r_[np.full(M, float(self._capacity)),
                                           np.full(M, float(arrays.d_scale))]
        self.demand = inst.demand
        self.reset()

    # --- episode -----------------------------------------------------------------
    def reset(self) -> None:
        """Start an episode at step 0 from the placement, batteries full, aircraft 0 to
        decide (on :attr:`demand`)."""
        self.t = 0
        self.i = 0
        self.location = self.placement.copy()
        self.battery = np.full(self.arrays.N, self.arrays.b_max)
        self.actions = np.zeros((self.arrays.T, self.arrays.N), dtype=np.int64)
        self.last_outcome = None
        self._begin_step()

    def set_demand(self, demand: np.ndarray | None) -> None:
        """Play the next steps begun (:meth:`reset`, :meth:`start_step`) on other requests.

        The observation's next-step features and its normalisation stay the instance's
        (module docstring).

        Parameters
        ----------
        demand : numpy.ndarray, optional
            (T, M+1, M+1) integers >= 0 (None: the instance's own).

        Raises
        ------
        ValueError
            When ``demand`` is not integers >= 0 of that shape.
        """
        if demand is None:
            self.demand = self.inst.demand
            return
        requests = np.asarray(demand)
        shape = (self.arrays.T, self.arrays.M + 1, self.arrays.M + 1)
        if (requests.shape != shape or not np.issubdtype(requests.dtype, np.integer)
                or (requests < 0).any()):
            raise ValueError(f"demand must be integers >= 0 of shape {shape}, "
                             f"got {requests.dtype} {requests.shape}")
        self.demand = requests.astype(np.int64)

    def start_step(self, t: int, location: np.ndarray, battery_kwh: np.ndarray,
                   demand_t: np.ndarray | None = None) -> None:
        """Begin step ``t`` from a given state, as if the episode had reached it: aircraft 0
        decides next. The actions of other steps are left as they are.

        Parameters
        ----------
        t : int
            The step, 0 <= t < T.
        location : numpy.ndarray
            (N,) vertiport ids.
        battery_kwh : numpy.ndarray
            (N,) battery levels in kWh.
        demand_t : numpy.ndarray, optional
            Step t's requests (M+1, M+1) (None: row t of :attr:`demand`).

        Raises
        ------
        ValueError
            When the step or the arrays are not of the instance
            (:func:`~deepdispatch.envs.common.step_start`).
        """
        self.t, self.location, self.battery = step_start(self.inst, t, location, battery_kwh,
                                                         demand_t)
        self.i = 0
        self._begin_step(demand_t)

    @property
    def done(self) -> bool:
        """Whether the episode is over (every step closed)."""
        return self.t >= self.arrays.T

    def _begin_step(self, demand_t: np.ndarray | None = None) -> None:
        """Reset the provisional state to the step's start and build the observation
        entries every aircraft of the step shares (time, batteries, locations, price,
        remaining demand), updated by :meth:`decide` as the aircraft choose.

        decided_ends (M+1,): aircraft that have decided in this step, by provisional end
        vertiport; cannot_fly (N,): aircraft without any valid flight from the step's
        start state (they end the step where they are); undecided_cannot_fly (M+1,): those
        of them yet to decide, by vertiport."""
        arrays, N = self.arrays, self.arrays.N
        layout = self.layout
        self.provisional_location = self.location.copy()
        self.provisional_battery = self.battery.copy()
        self.decided_ends = np.zeros(arrays.M + 1, dtype=np.int64)
        self.provisional_reward = 0.0
        self.provisional_dollars = [0.0, 0.0, 0.0]  # revenue, operating, charging
        # zeros from the identity block on: observe fills them
        shared = np.zeros(self.n_obs, dtype=np.float32)
        shared[layout.battery:layout.battery + N] = self.battery / arrays.b_max
        shared[layout.location + self._location_column_base + self.location] = 1.0
        if self.t < arrays.T:
            t = self.t
            self.step_demand = self.demand[t] if demand_t is None else demand_t
            self.remaining_demand = np.array(self.step_demand, dtype=np.int64)
            shared[0] = t / arrays.T
            shared[layout.price] = max(-1.0, self._price_per_kwh[t] / arrays.e_max)
            shared[layout.demand:layout.identity] = (
                self.remaining_demand[arrays.routes_j, arrays.routes_k] / arrays.d_scale)
            cannot_fly = ~(self.battery[:, None] >= arrays.need[self.location]).any(axis=1)
            self.cannot_fly = cannot_fly
            self.undecided_cannot_fly = np.bincount(self.location[cannot_fly],
                                                    minlength=arrays.M + 1)
        else:
            shared[0] = 1.0
            self.remaining_demand = np.zeros((arrays.M + 1, arrays.M + 1), dtype=np.int64)
            self.cannot_fly = np.zeros(N, dtype=bool)
            self.undecided_cannot_fly = np.zeros(arrays.M + 1, dtype=np.int64)
        self._shared_obs = shared

    # --- observation and mask ---------------------------------------------------
    def committed(self, i: int) -> np.ndarray:
        """(M+1,) aircraft committed to end the step at each vertiport, seen by i: the
        provisional ends of aircraft 0..i-1 plus the aircraft after i (i excluded) that
        have no valid flight (``undecided_cannot_fly`` counts only those yet to decide).

        Parameters
        ----------
        i : int
            The aircraft.

        Returns
        -------
        numpy.ndarray
            (M+1,) counts.
        """
        committed = self.decided_ends + self.undecided_cannot_fly
        if self.cannot_fly[i]:
            committed = committed.copy()
            committed[self.location[i]] -= 1
        return committed

    def mask(self, i: int) -> np.ndarray:
        """int8 (M+1,) action mask of aircraft i in the current provisional state.

        Parameters
        ----------
        i : int
            The aircraft.

        Returns
        -------
        numpy.ndarray
            The mask (all ones once the episode is over).
        """
        if self.done:
            return np.ones(self.arrays.M + 1, dtype=np.int8)
        loc = int(self.provisional_location[i])
        committed = self.committed(i)
        can_fly = ((self.provisional_battery[i] >= self.arrays.need[loc])
                   & (committed < self._pads))
        mask = can_fly.astype(np.int8)
        if not (committed[loc] >= self._pads[loc] and can_fly.any()):
            mask[0] = 1
            mask[loc] = 1
        return mask

    def observe(self, i: int, mask: np.ndarray | None = None) -> np.ndarray:
        """Observation (n_obs,) float32 of aircraft i (see the module docstring).

        Parameters
        ----------
        i : int
            The aircraft.
        mask : numpy.ndarray, optional
            Its mask when already computed (default: :meth:`mask` of ``i``); used only
            with ``obs_mask``.

        Returns
        -------
        numpy.ndarray
            The observation.
        """
        arrays, layout = self.arrays, self.layout
        obs = self._shared_obs.copy()
        obs[layout.identity + i] = 1.0
        loc = int(self.provisional_location[i])
        bat = self.provisional_battery[i]
        obs[layout.own + loc - 1] = 1.0
        obs[layout.own + arrays.M] = bat / arrays.b_max
        if self.obs_extra:
            M, extra = arrays.M, layout.extra
            committed = self.committed(i) if not self.done else self.decided_ends
            obs[extra:extra + M] = np.maximum(
                (self._vertiport_pads - committed[1:]) * self._inv_vertiport_pads, 0.0)
            # min(d_lk, C) / C, then d_lk / d_max
            obs[extra + M:extra + 3 * M] = (
                np.minimum(self.remaining_demand[loc, self._route_demand_ids],
                           self._route_demand_cap)
                / self._route_demand_divisor)
            obs[extra + 3 * M:extra + 4 * M] = self._miles_features[loc]
            obs[extra + 4 * M:extra + 5 * M] = np.where(
                bat >= arrays.need[loc, 1:], (bat - arrays.energy[loc, 1:]) / arrays.b_max, 0.0)
            obs[extra + 5 * M:extra + 6 * M + 1] = self._next_step_features[min(self.t, arrays.T)]
        if self.obs_mask:
            obs[layout.mask:] = self.mask(i) if mask is None else mask
        return obs

    # --- one decision -------------------------------------------------------------
    def decide(self, action: int) -> tuple[int, float, dict[str, float], bool]:
        """Aircraft ``self.i`` chooses ``action``.

        The real per-aircraft rewards of a closed step are in ``self.last_rewards``.

        Parameters
        ----------
        action : int
            A paper action code, 0..M.

        Returns
        -------
        tuple[int, float, dict[str, float], bool]
            (aircraft, reward, dollars, closed). reward/dollars: the decision's provisional
            reward and dollar components; when it closes the step (``closed``), plus the
            correction to the real outcome.

        Raises
        ------
        RuntimeError
            When the episode is over.
        ValueError
            When ``action`` is outside 0..M.
        """
        if self.done:
            raise RuntimeError("episode is over; call reset()")
        arrays, layout, shared = self.arrays, self.layout, self._shared_obs
        i, t = self.i, self.t
        a = int(action)
        if not 0 <= a <= arrays.M:
            raise ValueError(f"action {a} outside 0..{arrays.M}")
        self.actions[t, i] = a
        loc = int(self.location[i])
        bat = float(self.battery[i])
        revenue = operating_cost = charging_cost = 0.0
        end = loc
        if a == 0:  # recharge
            charging_cost = (arrays.b_max - bat) * self._price_per_kwh[t]
            self.provisional_battery[i] = arrays.b_max
            shared[layout.battery + i] = 1.0
        elif bat >= arrays.need[loc, a]:  # valid flight (need is inf off R_f and on the diagonal)
            passengers = min(self._capacity, int(self.remaining_demand[loc, a]))
            if passengers:
                self.remaining_demand[loc, a] -= passengers
                shared[self._demand_column[loc, a]] = self.remaining_demand[loc, a] / arrays.d_scale
            miles = arrays.miles[loc, a]
            revenue = self._fare_per_passenger_mile * passengers * miles
            operating_cost = self._cost_per_aircraft_mile * miles
            end = a
            self.provisional_location[i] = a
            new_battery = bat - arrays.energy[loc, a]
            self.provisional_battery[i] = new_battery
            shared[layout.battery + i] = new_battery / arrays.b_max
            location_column = layout.location + self._location_column_base[i]
            shared[location_column + loc] = 0.0
            shared[location_column + a] = 1.0
        self.decided_ends[end] += 1
        if self.cannot_fly[i]:  # now in decided_ends: undecided_cannot_fly drops it
            self.undecided_cannot_fly[loc] -= 1
        reward = (revenue - operating_cost) / self.scales[0] - charging_cost / self.scales[1]
        self.provisional_reward += reward
        provisional = self.provisional_dollars
        provisional[0] += revenue
        provisional[1] += operating_cost
        provisional[2] += charging_cost
        dollars = {"revenue": revenue, "operating_cost": operating_cost,
                   "charging_cost": charging_cost,
                   "profit": revenue - operating_cost - charging_cost}
        self.i = i + 1
        if self.i < arrays.N:
            return i, reward, dollars, False
        # close the step: the real transition
        outcome = dynamics_step(self.inst, t, self.location, self.battery, self.actions[t],
                                demand=self.step_demand)
        self.last_outcome = outcome
        self.last_rewards = outcome_reward(outcome, self.scales)
        real = dollar_info(outcome)
        reward += float(self.last_rewards.sum()) - self.provisional_reward
        dollars["revenue"] += real["revenue"] - provisional[0]
        dollars["operating_cost"] += real["operating_cost"] - provisional[1]
        dollars["charging_cost"] += real["charging_cost"] - provisional[2]
        dollars["profit"] = (dollars["revenue"] - dollars["operating_cost"]
                             - dollars["charging_cost"])
        self.location, self.battery = outcome.next_location, outcome.next_battery_kwh
        self.t = t + 1
        self.i = 0
        self._begin_step()
        return i, reward, dollars, True
