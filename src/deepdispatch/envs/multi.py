"""Multi-agent environments: aircraft decide in turn within a step (SPEC section 4).

Within step t, aircraft 0, 1, ..., N-1 choose a paper action code (0 = recharge,
k = vertiport id) one after another. Aircraft i observes the *provisional* state: the
choices of aircraft 0..i-1 already applied (rule 1 validity, their new location and
battery, rule 3 passengers taken from the remaining demand; no pad resolution), plus its
own identity. After aircraft N-1 the joint action is applied by
:func:`deepdispatch.dynamics.step` (rules 1-4), which alone sets the next state and the
dollars; the provisional state only shapes the observations.

Two views of the same process:

- :class:`MultiDispatchEnv`, a PettingZoo AEC env (agents ``aircraft_0..``). Rewards are
  given when a step closes: each aircraft gets its own real reward of that step.
- :class:`SequentialDispatchEnv`, a Gymnasium env whose every ``step`` is one aircraft's
  decision, so one shared Q-network can be trained with stable-baselines3. The reward of
  a decision is its provisional reward; the last decision of a step also gets the
  correction (real step reward - sum of provisional rewards), so an episode's return is
  exactly the real return. ``info`` carries the same split in dollars, so the
  ``profit`` entries of an episode sum to its profit.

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

import os
from typing import Any

import gymnasium as gym
import numpy as np
from pettingzoo import AECEnv

from deepdispatch.dynamics import step as dynamics_step
from deepdispatch.envs.common import (
    FastArrays,
    dollar_info,
    env_instance,
    outcome_reward,
    reward_scales,
    step_start,
)
from deepdispatch.instance import Instance
from deepdispatch.plans import initial_placement

__all__ = ["SequentialCore", "MultiDispatchEnv", "SequentialDispatchEnv"]

class SequentialCore:
    """State machine of the turn-by-turn process shared by both views.

    Attributes: t (step), i (aircraft to decide), location/battery (N,) at the start of
    the step, ploc/pbat (N,) provisional, demand (T, M+1, M+1) the episode's requests
    (the instance's unless :meth:`set_demand`), step_demand (M+1, M+1) the requests of
    step t, rem (M+1, M+1) remaining demand of step t, actions (T, N) chosen so far,
    last_outcome (StepOutcome of the last closed step).
    """

    def __init__(self, inst: Instance, placement, reward: str = "paper", *,
                 obs_mask: bool = False, obs_extra: bool = False):
        self.inst = inst
        self.fa = fa = FastArrays.of(inst)
        self.reward_type = reward
        self.scales = reward_scales(inst, reward)
        self.placement = initial_placement(inst, placement)
        self.obs_mask, self.obs_extra = obs_mask, obs_extra
        N, M, R = fa.N, fa.M, fa.routes_j.size
        self.o_bat = 1
        self.o_loc = 1 + N
        self.o_price = 1 + N + N * M
        self.o_dem = self.o_price + 1
        self.o_id = self.o_dem + R
        self.o_own = self.o_id + N
        self.o_free = self.o_own + M + 1
        self.o_mask = self.o_free + (6 * M + 1 if obs_extra else 0)
        self.n_obs = self.o_mask + (M + 1 if obs_mask else 0)
        low = np.zeros(self.n_obs, dtype=np.float32)
        high = np.ones(self.n_obs, dtype=np.float32)
        low[self.o_price] = -1.0  # a negative price is clipped at -E_max
        if obs_extra:
            low[self.o_mask - 1] = -1.0
        # extra-feature constants: row t holds step t+1's outbound demand per vertiport and price
        d = np.asarray(inst.demand, dtype=np.float64)
        out = d.sum(axis=2)[:, 1:] / (max(M - 1, 1) * fa.d_scale)  # (T, M)
        next_out = np.vstack([out[1:], np.zeros((2, M))]).astype(np.float32)
        nxt = np.r_[np.asarray(inst.price_per_kwh, dtype=np.float64)[1:], 0.0, 0.0] / fa.e_max
        self._next_feat = np.hstack([next_out, np.maximum(nxt, -1.0).astype(np.float32)[:, None]])
        self._miles_feat = (fa.miles[:, 1:] * (1.0 / inst.l_max)).astype(np.float32)  # row l: from l
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        # constants of the hot path
        self._cap = inst.capacity
        self._fare = inst.fare_per_passenger_mile
        self._seat_cost = inst.cost_per_seat_mile * inst.seats
        self._prices = np.asarray(inst.price_per_kwh, dtype=np.float64)
        self._pads = fa.pads
        self._pads1 = fa.pads[1:]  # observe's free pads: (pads_k - committed_k) / pads_k, 0 pads -> 0
        self._inv_pads1 = np.where(fa.pads > 0, 1.0 / np.maximum(fa.pads, 1), 0.0)[1:]
        self._loc_cols = np.arange(N) * M - 1  # one-hot column of aircraft n at id k: base + k
        self._dem_col = np.zeros((M + 1, M + 1), dtype=np.int64)  # demand feature of route (j, k)
        self._dem_col[fa.routes_j, fa.routes_k] = self.o_dem + np.arange(R)
        # observe's remaining-demand features, one operation for both
        self._rem_cols = np.r_[1:M + 1, 1:M + 1]  # row l of rem twice: capped, then raw
        self._rem_cap = np.r_[np.full(M, float(self._cap)), np.full(M, np.inf)]
        self._rem_div = np.r_[np.full(M, float(self._cap)), np.full(M, float(fa.d_scale))]
        self.demand = inst.demand
        self.reset()

    # --- episode -----------------------------------------------------------------
    def reset(self) -> None:
        self.t = 0
        self.i = 0
        self.location = self.placement.copy()
        self.battery = np.full(self.fa.N, self.fa.b_max)
        self.actions = np.zeros((self.fa.T, self.fa.N), dtype=np.int64)
        self.last_outcome = None
        self._begin_step()

    def set_demand(self, demand: np.ndarray | None) -> None:
        """Play the next steps begun (:meth:`reset`, :meth:`start_step`) on the requests
        ``demand`` (T, M+1, M+1) integers >= 0 (None: the instance's own). The
        observation's next-step features and its normalisation stay the instance's
        (module docstring)."""
        if demand is None:
            self.demand = self.inst.demand
            return
        d = np.asarray(demand)
        shape = (self.fa.T, self.fa.M + 1, self.fa.M + 1)
        if d.shape != shape or not np.issubdtype(d.dtype, np.integer) or (d < 0).any():
            raise ValueError(f"demand must be integers >= 0 of shape {shape}, got {d.dtype} {d.shape}")
        self.demand = d.astype(np.int64)

    def start_step(self, t: int, location: np.ndarray, battery_kwh: np.ndarray,
                   demand_t: np.ndarray | None = None) -> None:
        """Begin step ``t`` (0 <= t < T) from the state ``location`` (N,) ids and
        ``battery_kwh`` (N,) with step t's requests ``demand_t`` (M+1, M+1) (None: row t
        of :attr:`demand`), as if the episode had reached it: aircraft 0 decides next.
        The actions of other steps are left as they are."""
        self.t, self.location, self.battery = step_start(self.inst, t, location, battery_kwh, demand_t)
        self.i = 0
        self._begin_step(demand_t)

    @property
    def done(self) -> bool:
        return self.t >= self.fa.T

    def _begin_step(self, demand_t: np.ndarray | None = None) -> None:
        fa, N = self.fa, self.fa.N
        self.ploc = self.location.copy()
        self.pbat = self.battery.copy()
        self.ahead = np.zeros(fa.M + 1, dtype=np.int64)
        self.prov_reward = 0.0
        self.prov_dollars = [0.0, 0.0, 0.0]  # revenue, operating, charging
        base = np.zeros(self.n_obs, dtype=np.float32)  # zeros after o_id: observe fills them
        base[self.o_bat:self.o_bat + N] = self.battery / fa.b_max
        base[self.o_loc + self._loc_cols + self.location] = 1.0
        if self.t < fa.T:
            t = self.t
            self.step_demand = self.demand[t] if demand_t is None else demand_t
            self.rem = np.array(self.step_demand, dtype=np.int64)
            base[0] = t / fa.T
            base[self.o_price] = max(-1.0, self._prices[t] / fa.e_max)
            base[self.o_dem:self.o_id] = self.rem[fa.routes_j, fa.routes_k] / fa.d_scale
            stuck = ~(self.battery[:, None] >= fa.need[self.location]).any(axis=1)
            self.stuck = stuck
            self.fixed = np.bincount(self.location[stuck], minlength=fa.M + 1)
        else:
            base[0] = 1.0
            self.rem = np.zeros((fa.M + 1, fa.M + 1), dtype=np.int64)
            self.stuck = np.zeros(N, dtype=bool)
            self.fixed = np.zeros(fa.M + 1, dtype=np.int64)
        self._base = base

    # --- observation and mask ---------------------------------------------------
    def committed(self, i: int) -> np.ndarray:
        """(M+1,) aircraft committed to end the step at each vertiport, seen by i: the
        provisional ends of aircraft 0..i-1 plus the aircraft after i (i excluded) that
        have no valid flight (``fixed`` counts only the stuck aircraft yet to decide)."""
        c = self.ahead + self.fixed
        if self.stuck[i]:
            c = c.copy()
            c[self.location[i]] -= 1
        return c

    def mask(self, i: int) -> np.ndarray:
        """int8 (M+1,) action mask of aircraft i in the current provisional state."""
        if self.done:
            return np.ones(self.fa.M + 1, dtype=np.int8)
        loc = int(self.ploc[i])
        c = self.committed(i)
        fly = (self.pbat[i] >= self.fa.need[loc]) & (c < self._pads)
        m = fly.astype(np.int8)
        if not (c[loc] >= self._pads[loc] and fly.any()):
            m[0] = 1
            m[loc] = 1
        return m

    def observe(self, i: int, mask: np.ndarray | None = None) -> np.ndarray:
        """Observation (n_obs,) float32 of aircraft i (see the module docstring)."""
        fa = self.fa
        o = self._base.copy()
        o[self.o_id + i] = 1.0
        loc = int(self.ploc[i])
        bat = self.pbat[i]
        o[self.o_own + loc - 1] = 1.0
        o[self.o_own + fa.M] = bat / fa.b_max
        if self.obs_extra:
            M, f = fa.M, self.o_free
            c = self.committed(i) if not self.done else self.ahead
            o[f:f + M] = np.maximum((self._pads1 - c[1:]) * self._inv_pads1, 0.0)
            # min(d_lk, C) / C, then d_lk / d_max
            o[f + M:f + 3 * M] = np.minimum(self.rem[loc, self._rem_cols], self._rem_cap) / self._rem_div
            o[f + 3 * M:f + 4 * M] = self._miles_feat[loc]
            o[f + 4 * M:f + 5 * M] = np.where(bat >= fa.need[loc, 1:], (bat - fa.energy[loc, 1:]) / fa.b_max, 0.0)
            o[f + 5 * M:f + 6 * M + 1] = self._next_feat[min(self.t, fa.T)]
        if self.obs_mask:
            o[self.o_mask:] = self.mask(i) if mask is None else mask
        return o

    # --- one decision -------------------------------------------------------------
    def decide(self, action: int) -> tuple[int, float, dict[str, float], bool]:
        """Aircraft ``self.i`` chooses ``action``. Returns (aircraft, reward, dollars, closed).

        reward/dollars: the decision's provisional reward and dollar components; when it
        closes the step (``closed``), plus the correction to the real outcome. The real
        per-aircraft rewards of a closed step are in ``self.last_rewards``.
        """
        if self.done:
            raise RuntimeError("episode is over; call reset()")
        fa = self.fa
        i, t = self.i, self.t
        a = int(action)
        if not 0 <= a <= fa.M:
            raise ValueError(f"action {a} outside 0..{fa.M}")
        self.actions[t, i] = a
        loc = int(self.location[i])
        bat = float(self.battery[i])
        rev = op = ch = 0.0
        end = loc
        if a == 0:  # recharge
            ch = (fa.b_max - bat) * self._prices[t]
            self.pbat[i] = fa.b_max
            self._base[self.o_bat + i] = 1.0
        elif bat >= fa.need[loc, a]:  # valid flight (need is inf off R_f and on the diagonal)
            w = min(self._cap, int(self.rem[loc, a]))
            if w:
                self.rem[loc, a] -= w
                self._base[self._dem_col[loc, a]] = self.rem[loc, a] / fa.d_scale
            miles = fa.miles[loc, a]
            rev = self._fare * w * miles
            op = self._seat_cost * miles
            end = a
            self.ploc[i] = a
            nb = bat - fa.energy[loc, a]
            self.pbat[i] = nb
            self._base[self.o_bat + i] = nb / fa.b_max
            col = self.o_loc + self._loc_cols[i]
            self._base[col + loc] = 0.0
            self._base[col + a] = 1.0
        self.ahead[end] += 1
        if self.stuck[i]:  # now counted in ahead: fixed holds only the undecided stuck ones
            self.fixed[loc] -= 1
        reward = (rev - op) / self.scales[0] - ch / self.scales[1]
        self.prov_reward += reward
        pd = self.prov_dollars
        pd[0] += rev
        pd[1] += op
        pd[2] += ch
        dollars = {"revenue": rev, "operating_cost": op, "charging_cost": ch, "profit": rev - op - ch}
        self.i = i + 1
        if self.i < fa.N:
            return i, reward, dollars, False
        # close the step: the real transition
        out = dynamics_step(self.inst, t, self.location, self.battery, self.actions[t],
                            demand=self.step_demand)
        self.last_outcome = out
        self.last_rewards = outcome_reward(out, self.scales)
        real = dollar_info(out)
        reward += float(self.last_rewards.sum()) - self.prov_reward
        dollars["revenue"] += real["revenue"] - pd[0]
        dollars["operating_cost"] += real["operating_cost"] - pd[1]
        dollars["charging_cost"] += real["charging_cost"] - pd[2]
        dollars["profit"] = dollars["revenue"] - dollars["operating_cost"] - dollars["charging_cost"]
        self.location, self.battery = out.next_location, out.next_battery_kwh
        self.t = t + 1
        self.i = 0
        self._begin_step()
        return i, reward, dollars, True


class SequentialDispatchEnv(gym.Env):
    """Single-model Gymnasium view: each ``step`` is one aircraft's decision.

    An episode has T * N decisions. ``info``: ``agent`` (who acted), ``t``, dollar
    components of the decision (see module docstring), ``step_closed`` (when it is,
    ``aircraft_rewards``: (N,) every aircraft's real reward of the closed step) and
    ``action_mask`` (int8 (M+1,)) of the next aircraft to decide. The StepOutcome of the last closed step is
    ``env.core.last_outcome``. ``instance``, ``placement``, ``reward``: as
    :class:`~deepdispatch.envs.joint.JointDispatchEnv`; ``obs_mask``, ``obs_extra``: the
    optional observation blocks of the module docstring.
    """

    metadata = {"render_modes": []}

    def __init__(self, instance: Instance | str | os.PathLike, placement=None, reward: str = "paper", *,
                 obs_mask: bool = False, obs_extra: bool = False):
        super().__init__()
        self.inst = inst = env_instance(instance)
        self.core = SequentialCore(inst, placement, reward, obs_mask=obs_mask, obs_extra=obs_extra)
        self.reward_type = reward
        self.observation_space = self.core.observation_space
        self.action_space = gym.spaces.Discrete(inst.M + 1)

    @property
    def agent(self) -> int:
        """The aircraft that decides next."""
        return self.core.i

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode; ``options={"demand": (T, M+1, M+1) array}`` plays it on those
        requests instead of the instance's (:meth:`SequentialCore.set_demand`); without
        it, on the instance's."""
        super().reset(seed=seed)
        demand = (options or {}).get("demand")
        if demand is not None or self.core.demand is not self.inst.demand:
            self.core.set_demand(demand)
        self.core.reset()
        mask = self.core.mask(0)
        return self.core.observe(0, mask), {"t": 0, "agent": 0, "action_mask": mask}

    def start_step(self, t: int, location: np.ndarray, battery_kwh: np.ndarray,
                   demand_t: np.ndarray | None = None):
        """Begin step ``t`` from the state ``location`` (N,), ``battery_kwh`` (N,) with
        step t's requests ``demand_t`` (None: the episode's), as if the episode had reached
        it (:meth:`SequentialCore.start_step`); returns ``(observation, info)`` of aircraft
        0, who decides next, as :meth:`reset` does."""
        self.core.start_step(t, location, battery_kwh, demand_t)
        mask = self.core.mask(0)
        return self.core.observe(0, mask), {"t": self.core.t, "agent": 0, "action_mask": mask}

    def step(self, action):
        core = self.core
        t = core.t
        i, reward, dollars, closed = core.decide(action)
        terminated = core.done
        nxt = core.i
        mask = core.mask(nxt)
        info: dict[str, Any] = dollars
        info["agent"] = i
        info["t"] = t
        info["step_closed"] = closed
        if closed:
            info["aircraft_rewards"] = core.last_rewards.copy()
        info["action_mask"] = mask
        return core.observe(nxt, mask), reward, terminated, False, info

    def joint_actions(self) -> np.ndarray:
        """(T, N) paper action codes chosen so far in this episode."""
        return self.core.actions.copy()


class MultiDispatchEnv(AECEnv):
    """PettingZoo AEC env: agents ``aircraft_0..aircraft_{N-1}`` act in aircraft order.

    Rewards: when a step closes, every aircraft gets its real reward of that step
    (zero at other decisions). ``infos[agent]``: ``action_mask`` (int8 (M+1,)) and, at
    a step's close, the step's dollar components. All agents terminate after step T-1.
    Arguments as :class:`SequentialDispatchEnv`.
    """

    metadata = {"render_modes": [], "name": "deepdispatch_multi_v0", "is_parallelizable": False}

    def __init__(self, instance: Instance | str | os.PathLike, placement=None, reward: str = "paper", *,
                 obs_mask: bool = False, obs_extra: bool = False):
        super().__init__()
        self.inst = inst = env_instance(instance)
        self.core = SequentialCore(inst, placement, reward, obs_mask=obs_mask, obs_extra=obs_extra)
        self.possible_agents = [f"aircraft_{i}" for i in range(inst.N)]
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._act_space = gym.spaces.Discrete(inst.M + 1)
        self.observation_spaces = {a: self.core.observation_space for a in self.possible_agents}
        self.action_spaces = {a: self._act_space for a in self.possible_agents}
        self.agents = []

    def observation_space(self, agent):
        return self.core.observation_space

    def action_space(self, agent):
        return self._act_space

    def observe(self, agent):
        return self.core.observe(self._index[agent])

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._act_space.seed(seed)
        self.core.reset()
        self.agents = self.possible_agents[:]
        self.rewards = {a: 0.0 for a in self.agents}
        self._cumulative_rewards = {a: 0.0 for a in self.agents}
        self.terminations = {a: False for a in self.agents}
        self.truncations = {a: False for a in self.agents}
        self.infos = {a: {} for a in self.agents}
        self.agent_selection = self.agents[0]
        self.infos[self.agent_selection] = {"action_mask": self.core.mask(0)}

    def step(self, action):
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        self._cumulative_rewards[agent] = 0.0
        core = self.core
        _, _, dollars, closed = core.decide(action)
        self.rewards = {a: 0.0 for a in self.agents}
        self.infos = {a: {} for a in self.agents}
        if closed:
            step_dollars = dollar_info(core.last_outcome)
            for j, a in enumerate(self.agents):
                self.rewards[a] = float(core.last_rewards[j])
                self.infos[a] = dict(step_dollars)
        if core.done:
            self.terminations = {a: True for a in self.agents}
        self.agent_selection = self.possible_agents[core.i]
        self.infos[self.agent_selection]["action_mask"] = core.mask(core.i)
        self._accumulate_rewards()
