"""An independent per-aircraft MILP of SPEC section 4 (as the study's model indexes vehicles).

Used in tests to cross-check :mod:`deepdispatch.optimize.flow` on small instances; it is
highly symmetric (any permutation of aircraft is another optimum) and so slow on large
ones. Indices: aircraft i, step t, vertiport ids j, k.

Variables:
- z[i, t, k] in {0, 1}, t = 0..T: aircraft i is at k at the start of step t;
- y[i, t, j, k] in {0, 1}: in step t aircraft i moves j -> k ((j, k) in R_f) or stays
  (k = j); r[i, t, k] in {0, 1}: it recharges at k (a stay);
- B[i, t] in [0, B_max] (kWh), t = 0..T: battery at the start of step t, B[i, 0] = B_max;
- q[i, t] >= 0 (kWh): energy bought; w[i, t, j, k] in [0, C]: passengers.

Constraints:
- one location: sum_k z[i, 0, k] = 1; moves: sum_k y[i, t, j, k] = z[i, t, j] and
  z[i, t+1, k] = sum_j y[i, t, j, k]; r[i, t, k] <= y[i, t, k, k];
- battery: B[i, t+1] = B[i, t] - sum_{j != k} e l_jk y[i, t, j, k] + q[i, t] with
  B[i, t+1] >= 0 (so a flight needs B >= e l); a recharge fills the battery:
  with R = sum_k r[i, t, k]: q <= B_max R and |q - (B_max - B[i, t])| <= B_max (1 - R);
- pads: sum_i z[i, t, k] <= pads[k] for t = 0..T (initial placement and every end of step);
- numbering (SPEC 4): aircraft i's initial vertiport id <= aircraft i+1's; and the valid
  cut q[i, t] <= B_max - B[i, t];
- passengers: w[i, t, j, k] <= C y[i, t, j, k], sum_i w[i, t, j, k] <= d_jk(t).

Objective: sum rho l w - rho_o (C+1) l y (flights) - E(t) q.
"""

from __future__ import annotations

import time
from pathlib import Path

import linopy
import numpy as np
import xarray as xr

from deepdispatch.dynamics import RECHARGE, simulate
from deepdispatch.instance import Instance
from deepdispatch.optimize.decompose import renumber
from deepdispatch.optimize.flow import validate_for_optimizer
from deepdispatch.optimize.highs import check_solver_options, solve_highs, solver_version
from deepdispatch.optimize.result import ABS_GAP_TOL, OptimizeError, OptResult

__all__ = ["build_per_aircraft", "solve_per_aircraft"]


def _da(values, dims, coords) -> xr.DataArray:
    """A labelled array for the model's bounds and coefficients."""
    return xr.DataArray(values, dims=dims, coords=coords)


def build_per_aircraft(inst: Instance) -> tuple[linopy.Model, dict[str, linopy.Variable]]:
    """The linopy model of the module docstring and its variables by name.

    Parameters
    ----------
    inst : Instance
        The instance modelled.

    Returns
    -------
    model : linopy.Model
        The maximisation model.
    variables : dict[str, linopy.Variable]
        ``z``, ``y``, ``r``, ``B``, ``q`` and ``w`` of the module docstring.
    """
    N, T, M = inst.N, inst.T, inst.M
    ids = np.arange(1, M + 1)
    ac, ts, ts1 = np.arange(N), np.arange(T), np.arange(T + 1)
    bmax = inst.battery_kwh
    m = linopy.Model()

    c_itjk = {"i": ac, "t": ts, "j": ids, "k": ids}
    allowed = inst.feasible[1:, 1:] | np.eye(M, dtype=bool)
    y_ub = _da(np.broadcast_to(allowed, (N, T, M, M)).astype(float), ["i", "t", "j", "k"], c_itjk)
    z = m.add_variables(binary=True, coords=[ac, ts1, ids], dims=["i", "t", "k"], name="z")
    y = m.add_variables(lower=0, upper=y_ub, integer=True, name="y")
    r = m.add_variables(binary=True, coords=[ac, ts, ids], dims=["i", "t", "k"], name="r")
    B = m.add_variables(lower=0, upper=bmax, coords=[ac, ts1], dims=["i", "t"], name="B")
    q = m.add_variables(lower=0, upper=bmax, coords=[ac, ts], dims=["i", "t"], name="q")
    flight_mask = inst.feasible[1:, 1:]
    w_ub = _da(np.broadcast_to(flight_mask * float(inst.capacity), (N, T, M, M)).copy(),
              ["i", "t", "j", "k"], c_itjk)
    w = m.add_variables(lower=0, upper=w_ub, name="w")

    m.add_constraints(z.isel(t=0).sum("k") == 1, name="one_place")
    m.add_constraints(B.isel(t=0) == bmax, name="full_start")
    # SPEC 4 numbers aircraft in increasing vertiport order at t = 0 (also breaks symmetry)
    if N > 1:
        kid = xr.DataArray(ids.astype(float), dims=["k"], coords={"k": ids})
        place = (z.isel(t=0) * kid).sum("k")
        m.add_constraints(
            place.isel(i=slice(0, N - 1)) - place.isel(i=slice(1, N)).assign_coords(i=ac[:-1]) <= 0,
            name="numbering",
        )
    z_now = z.isel(t=slice(0, T))
    z_next = z.isel(t=slice(1, T + 1)).assign_coords(t=ts)
    m.add_constraints(y.sum("k").rename(j="k") == z_now, name="leave")
    m.add_constraints(y.sum("j") == z_next, name="arrive")
    stay = xr.DataArray(np.eye(M), dims=["j", "k"], coords={"j": ids, "k": ids})
    m.add_constraints(r <= (y * stay).sum("j"), name="recharge_stays")

    energy = _da(inst.energy_kwh[1:, 1:] * flight_mask, ["j", "k"], {"j": ids, "k": ids})
    B_now = B.isel(t=slice(0, T))
    B_next = B.isel(t=slice(1, T + 1)).assign_coords(t=ts)
    m.add_constraints(B_next == B_now - (y * energy).sum(["j", "k"]) + q, name="battery")
    R = r.sum("k")
    m.add_constraints(q <= bmax * R, name="buy_only_recharging")
    m.add_constraints(q <= bmax - B_now, name="buy_at_most_empty")
    m.add_constraints(q - (bmax - B_now) <= bmax * (1 - R), name="fill_hi")
    m.add_constraints((bmax - B_now) - q <= bmax * (1 - R), name="fill_lo")

    pads = _da(inst.pads[1:].astype(float), ["k"], {"k": ids})
    m.add_constraints(z.sum("i") <= pads, name="pads")

    m.add_constraints(w <= inst.capacity * y, name="seats")
    dem = _da(inst.demand[:, 1:, 1:].astype(float), ["t", "j", "k"], {"t": ts, "j": ids, "k": ids})
    m.add_constraints(w.sum("i") <= dem, name="demand")

    miles = _da(inst.miles[1:, 1:] * flight_mask, ["j", "k"], {"j": ids, "k": ids})
    price = _da(inst.price_per_kwh, ["t"], {"t": ts})
    obj = (
        (w * (inst.fare_per_passenger_mile * miles)).sum()
        - (y * (inst.cost_per_seat_mile * inst.seats * miles)).sum()
        - (q * price).sum()
    )
    m.add_objective(obj, sense="max")
    return m, {"z": z, "y": y, "r": r, "B": B, "q": q, "w": w}


def solve_per_aircraft(
    inst: Instance,
    *,
    time_limit_s: float = 600.0,
    mip_rel_gap: float = 0.0,
    threads: int = 1,
    seed: int = 0,
    log_file: str | Path | None = None,
) -> OptResult:
    """Solve the per-aircraft model; the plan is renumbered in increasing vertiport order
    at t = 0, replayed, and checked against the objective to the cent.

    Parameters
    ----------
    inst : Instance
        The instance solved.
    time_limit_s : float
        Solver wall-clock limit (seconds).
    mip_rel_gap : float
        Relative gap at which HiGHS stops (0: proven optimum).
    threads : int
        HiGHS threads.
    seed : int
        HiGHS random seed.
    log_file : str or Path, optional
        Where HiGHS writes its log; None: no log.

    Returns
    -------
    OptResult
        The solve (formulation ``per_aircraft``); its plan None when HiGHS found none.

    Raises
    ------
    OptimizeError
        For an instance the optimiser cannot solve, or a plan whose replayed profit differs
        from the objective by a cent or more.
    """
    validate_for_optimizer(inst)
    check_solver_options(time_limit_s, mip_rel_gap, threads, seed)
    t0 = time.perf_counter()
    m, v = build_per_aircraft(inst)
    build_s = time.perf_counter() - t0
    info = solve_highs(m, time_limit_s=time_limit_s, mip_rel_gap=mip_rel_gap, threads=threads,
                       seed=seed, log_file=log_file)
    placement = actions = traj = None
    if info.has_solution:
        z0 = np.rint(v["z"].solution.isel(t=0).values)  # (N, M)
        y = np.rint(v["y"].solution.values)  # (N, T, M, M)
        r = np.rint(v["r"].solution.values)  # (N, T, M)
        loc0 = z0.argmax(axis=1) + 1
        dest = y.sum(axis=2).argmax(axis=2) + 1  # (N, T): k with y[i, t, *, k] = 1
        act = np.where(r.sum(axis=2) > 0.5, RECHARGE, dest).T  # (T, N)
        placement, actions = renumber(loc0, act)
        traj = simulate(inst, placement, actions)
        if abs(traj.total_profit - info.objective) >= ABS_GAP_TOL:
            raise OptimizeError(
                f"{inst.source}: per-aircraft plan replays to {traj.total_profit:.6f}, "
                f"objective {info.objective:.6f}"
            )
    proven = info.has_solution and info.termination == "optimal" and (
        info.bound - info.objective
    ) < ABS_GAP_TOL
    return OptResult(
        objective=info.objective, bound=info.bound, gap=info.gap,
        status="optimal" if proven else info.termination, optimal=bool(proven),
        placement=placement, actions=actions, trajectory=traj, build_seconds=build_s,
        solve_seconds=info.seconds, solver_version=solver_version(), formulation="per_aircraft",
        threads=int(threads), seed=int(seed),
    )
