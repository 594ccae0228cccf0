"""Local search over a whole plan: the (T, N) action codes, scored by the dynamics.

A plan-space improvement step for any method's plan (used after the rollout of a trained
dispatcher, :mod:`deepdispatch.agents.rollout`). Where the rollout completes every tried
action with the network's greedy policy (closed loop: the other aircraft react), this
search keeps every other action of the plan as it is (open loop) and re-scores the
changed plan with :func:`deepdispatch.dynamics.step`, so a move that needs the rest of
the fleet to carry on unchanged, which the greedy completion would undo, is found here.

Moves, each tried against the incumbent and kept only when the plan earns more:

- *1-moves*: one aircraft's code in one step replaced by any other code 0..M;
- *2-moves*: two such changes at once, for two cells (t1, i1) < (t2, i2) of the same
  aircraft (any steps), or of two aircraft in the same or in adjacent steps
  (|t1 - t2| <= 1). Exchanging which of two aircraft flies a route, or moving a recharge
  of one aircraft to another step, are 2-moves;
- *shifts*: one aircraft's codes from step t on moved one step earlier (the last code
  repeated) or one step later (any code inserted at t, the last code dropped): the same
  rotation, started a step sooner or later.

The descent applies 1-moves until none improves, then shifts, then the first improving
2-move (in a fixed order), and repeats; it stops at a local optimum of both neighbourhoods or when
``max_evals`` plans have been scored. Codes are interpreted by the dynamics as in any
plan (an invalid flight is a wait, pad resolution applies), so the result is a valid
plan that replays to its profit exactly. Each scored plan re-simulates only the steps
from its first changed step on.

The candidates of a neighbourhood are scored many at a time
(:func:`deepdispatch.dynamics.step_batch`, the same floats as one at a time) and taken in
the order above: the first that earns more is applied, the ones after it are rescored
against the new incumbent, and the budget counts every plan up to the applied one. The
search is therefore the same as scoring the plans one by one, move for move and eval for
eval (tested), about 20 times cheaper per plan on the study's cases.

*Iterated local search* (Lourenco, Martin & Stuetzle 2003), with ``kick`` > 0: when the
descent ends at a local optimum before the budget is spent, ``kick`` random cells of the
best plan get random other codes (the kick), the descent runs from there, and the result
is kept as the new incumbent when it earns at least as much as the best plan (so the
search can move along plateaus); otherwise the search goes back to the best plan. Kicks
repeat until ``max_evals`` plans have been scored. The random numbers come from ``seed``
only, so the search is deterministic.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from deepdispatch.dynamics import step as dynamics_step
from deepdispatch.dynamics import step_batch, valid_flights
from deepdispatch.instance import Instance

__all__ = ["LocalSearchResult", "improve_plan"]

CHUNK = 256  # candidate plans scored at once (more wastes work past an improving one)


@dataclass
class LocalSearchResult:
    """The improved plan (T, N), its profit ($), the start plan's profit, plans scored,
    improving moves applied, whether the budget stopped the search, seconds, and kicks of
    the iterated local search (0 without one)."""

    actions: np.ndarray
    profit: float
    start_profit: float
    evals: int
    moves: int
    exhausted: bool
    seconds: float
    kicks: int = 0


class _Plan:
    """Incumbent plan with its per-step states and profits, for partial re-simulation."""

    def __init__(self, inst: Instance, placement: np.ndarray, actions: np.ndarray):
        self.inst = inst
        self.placement = np.asarray(placement, dtype=np.int64)
        self.set(np.array(actions, dtype=np.int64))

    def _run(self, actions: np.ndarray, t0: int, loc, bat):
        """(locations, batteries, step profits) of steps t0..T-1 from state (loc, bat)."""
        locs, bats, prof = [], [], []
        for t in range(t0, self.inst.T):
            locs.append(loc)
            bats.append(bat)
            out = dynamics_step(self.inst, t, loc, bat, actions[t])
            prof.append(float(out.profit.sum()))
            loc, bat = out.next_location, out.next_battery_kwh
        return locs, bats, prof

    def set(self, actions: np.ndarray) -> None:
        self.actions = actions
        bat0 = np.full(self.inst.N, self.inst.battery_kwh)
        self.locs, self.bats, self.prof = self._run(actions, 0, self.placement, bat0)
        self.cum = np.r_[0.0, np.cumsum(self.prof)]  # cum[t] = profit of steps < t
        self.total = float(self.cum[-1])

    def effects(self, t: int) -> np.ndarray:
        """(N, M+1) what each code does in step t from the incumbent's state before
        pads: 0..M for a flight to k, -1 wait, -2 a recharge that buys energy (an invalid
        flight and a recharge of a full battery are waits)."""
        inst, loc, bat = self.inst, self.locs[t], self.bats[t]
        N, A = inst.N, inst.M + 1
        eff = np.full((N, A), -1, dtype=np.int64)
        for a in range(A):
            col = np.full(N, a, dtype=np.int64)
            _, valid = valid_flights(inst, loc, bat, col)
            eff[valid, a] = a
        eff[bat < inst.battery_kwh, 0] = -2
        return eff

    def score(self, actions: np.ndarray, t0: int) -> float:
        """Profit of ``actions``, equal to the incumbent's before step t0."""
        _, _, prof = self._run(actions, t0, self.locs[t0], self.bats[t0])
        return float(self.cum[t0] + sum(prof))

    def score_many(self, cands: np.ndarray, t0: int) -> np.ndarray:
        """(B,) profits of the plans ``cands`` (B, T, N), each equal to the incumbent
        before step t0: row b is ``score(cands[b], t0)``, bit for bit."""
        B, N = cands.shape[0], self.inst.N
        loc = np.broadcast_to(self.locs[t0], (B, N))
        bat = np.broadcast_to(self.bats[t0], (B, N))
        total = np.zeros(B)
        for t in range(t0, self.inst.T):  # the steps' profits summed in order, as score's sum
            out = step_batch(self.inst, t, loc, bat, cands[:, t])
            total = total + out.total_profit
            loc, bat = out.next_location, out.next_battery_kwh
        return self.cum[t0] + total


class _PlanSearch:
    """One search of :func:`improve_plan`: the incumbent plan, the budget of plans scored
    and the counters (plans scored, improving moves, kicks, whether the budget ran out)."""

    def __init__(self, plan: _Plan, max_evals: int, tol: float):
        self.plan, self.max_evals, self.tol = plan, max_evals, tol
        self.T, self.N, self.A = plan.inst.T, plan.inst.N, plan.inst.M + 1
        self.evals = self.moves = self.kicks = 0
        self.exhausted = False
        # the 1-moves of a step, in order: aircraft pairs_i[j] gets code pairs_a[j]
        self.pairs_i, self.pairs_a = np.divmod(np.arange(self.N * self.A), self.A)
        self.cells = [(t, i) for t in range(self.T) for i in range(self.N)]

    def budget_left(self) -> bool:
        if self.evals >= self.max_evals:
            self.exhausted = True
        return not self.exhausted

    def first_better(self, cands: np.ndarray, t0: int) -> int | None:
        """Score ``cands`` (B, T, N; each equal to the incumbent before step t0) in order
        until one earns more than the incumbent: apply it and return its index. None when
        none does, or when the budget ends first (then ``exhausted``). Counts the plans
        scored up to the applied one, as scoring them one at a time would."""
        plan = self.plan
        left = self.max_evals - self.evals
        for lo in range(0, min(len(cands), left), CHUNK):
            part = cands[lo:min(lo + CHUNK, left)]
            hit = np.flatnonzero(plan.score_many(part, t0) > plan.total + self.tol)
            if hit.size:
                self.evals += int(hit[0]) + 1
                plan.set(cands[lo + int(hit[0])].copy())
                self.moves += 1
                return lo + int(hit[0])
            self.evals += len(part)
        if len(cands) > left:
            self.exhausted = True
        return None

    def with_cells(self, t: np.ndarray, i: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Copies of the incumbent, copy b with code a[b] in cell (t[b], i[b])."""
        cands = np.repeat(self.plan.actions[None], len(a), axis=0)
        cands[np.arange(len(a)), t, i] = a
        return cands

    def one_moves(self) -> bool:
        """One pass of 1-moves over the steps; whether any improved the plan."""
        plan, pairs_i, pairs_a = self.plan, self.pairs_i, self.pairs_a
        improved = False
        for t in range(self.T):
            start = 0
            while True:
                eff = plan.effects(t)
                cur = eff[np.arange(self.N), plan.actions[t]]
                pos = np.flatnonzero(eff[pairs_i, pairs_a] != cur[pairs_i])
                pos = pos[pos >= start]
                if pos.size == 0:
                    break
                cands = self.with_cells(np.full(pos.size, t), pairs_i[pos], pairs_a[pos])
                j = self.first_better(cands, t)
                if j is None:
                    if self.exhausted:
                        return improved
                    break
                improved = True
                start = pos[j] + 1
        return improved

    def two_move(self) -> bool:
        """Apply the first improving 2-move; whether there was one."""
        effs = np.stack([self.plan.effects(t) for t in range(self.T)])  # (T, N, A)
        for x in range(len(self.cells)):
            cands = self._two_moves_from(effs, x)
            if cands is None:
                continue
            if self.first_better(cands, self.cells[x][0]) is not None:
                return True
            if self.exhausted:
                return False
        return False

    def _two_moves_from(self, effs: np.ndarray, x: int) -> np.ndarray | None:
        """The 2-moves whose first cell is ``cells[x]``, in order (second cell, its code
        a1, the second's code a2), as plans; None when there are none. effs: (T, N, A)
        effects of the incumbent."""
        plan, cells = self.plan, self.cells
        t1, i1 = cells[x]
        e1 = effs[t1, i1]
        a1_ok = e1 != e1[plan.actions[t1, i1]]
        if not a1_ok.any():
            return None
        # second cells after (t1, i1): the same aircraft in any step, another in the
        # same or the next step
        later = np.array([c for c in cells[x + 1:] if c[1] == i1 or c[0] - t1 <= 1],
                         dtype=np.int64)
        if later.size == 0:
            return None
        t2, i2 = later[:, 0], later[:, 1]
        cur2 = plan.actions[t2, i2]
        e2 = effs[t2, i2]  # (C, A)
        # in step t1 the state is the incumbent's: a code of the same effect is the same plan
        same_effect = (t2 == t1)[:, None] & (e2 == e2[np.arange(len(later)), cur2][:, None])
        a2_ok = (np.arange(self.A)[None, :] != cur2[:, None]) & ~same_effect
        # order: cell, a1, a2
        c, a1, a2 = np.nonzero(a1_ok[None, :, None] & a2_ok[:, None, :])
        if c.size == 0:
            return None
        cands = self.with_cells(np.full(c.size, t1), np.full(c.size, i1), a1)
        cands[np.arange(c.size), t2[c], i2[c]] = a2
        return cands

    def shifts(self) -> bool:
        """One pass of shifts over the aircraft and steps; whether any improved the plan."""
        plan = self.plan
        improved = False
        for i in range(self.N):
            for t in range(self.T - 1):
                row = plan.actions[:, i]
                tails = np.array([np.r_[row[t + 1:], row[-1]]]  # one step earlier
                                 + [np.r_[a, row[t:-1]] for a in range(self.A)])  # later, a at t
                start = 0
                while True:
                    pos = np.flatnonzero((tails != plan.actions[t:, i]).any(axis=1))
                    pos = pos[pos >= start]
                    if pos.size == 0:
                        break
                    cands = np.repeat(plan.actions[None], pos.size, axis=0)
                    cands[:, t:, i] = tails[pos]
                    j = self.first_better(cands, t)
                    if j is None:
                        if self.exhausted:
                            return improved
                        break
                    improved = True
                    start = pos[j] + 1
        return improved

    def descend(self) -> None:
        """1-moves until none improves, then shifts, then the first improving 2-move, and
        again, to a local optimum or the end of the budget."""
        while self.budget_left():
            while self.one_moves():
                pass
            if self.budget_left() and self.shifts():
                continue
            if not self.budget_left() or not self.two_move():
                break

    def iterate(self, kick: int, seed: int | Sequence[int]) -> None:
        """Kicks of ``kick`` cells from the best plan, each followed by a descent, until the
        budget is spent; the incumbent ends as the best plan."""
        plan = self.plan
        best_actions, best = plan.actions.copy(), plan.total
        rng = np.random.default_rng(seed)
        n_cells = min(int(kick), self.T * self.N)
        while self.budget_left():
            plan.set(self._kicked(best_actions, rng, n_cells))
            self.evals += 1
            self.kicks += 1
            self.descend()
            if plan.total >= best - self.tol:
                best_actions, best = plan.actions.copy(), max(best, plan.total)
            # the best plan is never lost: a worse descent goes back to it
        plan.set(best_actions)

    def _kicked(self, actions: np.ndarray, rng: np.random.Generator, n_cells: int) -> np.ndarray:
        """A copy of ``actions`` with ``n_cells`` random cells given random other codes."""
        cand = actions.copy()
        for c in rng.choice(self.T * self.N, size=n_cells, replace=False):
            t, i = divmod(int(c), self.N)
            cand[t, i] = (cand[t, i] + rng.integers(1, self.A)) % self.A  # another code, uniform
        return cand


def improve_plan(inst: Instance, placement, actions, *, max_evals: int = 200_000,
                 kick: int = 0, seed: int | Sequence[int] = 0,
                 tol: float = 1e-6) -> LocalSearchResult:
    """Local search from ``actions`` starting at ``placement``.

    The returned plan never earns less than the given one. See the module docstring for
    the moves.

    Parameters
    ----------
    inst : Instance
        The instance.
    placement : numpy.ndarray
        (N,) initial vertiport ids (checked against the pads).
    actions : numpy.ndarray
        (T, N) paper codes of the plan searched from.
    max_evals : int
        Most plans scored (>= 0; 0 returns the plan as it is).
    kick : int
        Cells changed at random per kick of the iterated local search (0: one descent
        only).
    seed : int or Sequence[int]
        The kicks' random numbers (anything :func:`numpy.random.default_rng` takes, e.g.
        ``[seed, k]``).
    tol : float
        Profit ($) by which a move must improve the plan to be taken; a kick's descent
        within ``tol`` of the best plan becomes the new best.

    Returns
    -------
    LocalSearchResult
        The improved plan, its profit and the start's, and the search's counts and time.

    Raises
    ------
    ValueError
        For max_evals or kick < 0, a plan of the wrong shape or a placement that does not
        fit the pads.
    """
    if max_evals < 0:
        raise ValueError(f"local search max_evals must be >= 0, got {max_evals}")
    if kick < 0:
        raise ValueError(f"local search kick must be >= 0 cells, got {kick}")
    acts = np.asarray(actions, dtype=np.int64)
    if acts.shape != (inst.T, inst.N):
        raise ValueError(f"plan must have shape (T, N) = ({inst.T}, {inst.N}), got {acts.shape}")
    inst.check_placement(np.asarray(placement, dtype=np.int64))
    t_start = time.perf_counter()
    plan = _Plan(inst, placement, acts)
    start = plan.total
    search = _PlanSearch(plan, max_evals, tol)
    search.descend()
    if kick > 0:
        search.iterate(kick, seed)
    return LocalSearchResult(actions=plan.actions.copy(), profit=plan.total, start_profit=start,
                             evals=search.evals, moves=search.moves, exhausted=search.exhausted,
                             seconds=time.perf_counter() - t_start, kicks=search.kicks)
