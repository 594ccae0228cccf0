"""Scale study of the benchmark optimiser: a full day (48 steps), up to N = 100 aircraft
and M = 20 vertiports (real Bay Area airports), SYNTHETIC demand and prices.

Usage::

    .venv/bin/python benchmarks/bench_scale.py [--time-limit 60] [--quick] [--out FILE.csv]

Vertiports: the study's five (KRHV, KHAF, KOAK, KTCY, KC83) followed by the nearest
public airports to KOAK from ``airportsdata`` (all within 60 mi of KOAK); route length is
the WGS84 geodesic (pyproj), routes up to the 60-mi range are feasible; pads ceil(N/2).
Demand is synthetic (labelled ``block = "SYN"``; it never enters the study's tables):
Poisson with mean ``a * exp(-l / 30 mi) * peak(t)``, morning and evening peaks; price a
two-level time-of-use curve ($0.25 off-peak, $0.45 from 16:00 to 21:00).

Each case runs in a fresh process (peak memory = that process' max RSS). For each case
the energy model is exact when the energy-state graph is small enough (<= --max-arcs
arcs), else discretised with step D kWh: the conservative model (flight energies rounded
up) gives a plan whose replayed profit is a true lower bound, the optimistic model
(rounded down) an upper bound on the true optimum; the table reports both and the
resulting bracket width (the discretisation error bound actually achieved).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import math
import multiprocessing as mp
import resource
import sys
import time

import numpy as np

STUDY = ["KRHV", "KHAF", "KOAK", "KTCY", "KC83"]
EXTRA = ["KHWD", "KSFO", "KSQL", "KPAO", "KCCR", "KLVK", "KNUQ", "KSJC", "KAPC", "KDVO",
         "K0Q3", "K0Q9", "KO69", "KO88", "KVCB"]  # nearest public airports to KOAK, by distance


def scale_instance_dict(M: int, N: int, T: int = 48, seed: int = 0, demand_scale: float = 6.0) -> dict:
    """A SPEC-8 instance dict on real airports with synthetic demand (see module doc)."""
    import airportsdata
    import pyproj

    icaos = (STUDY + EXTRA)[:M]
    if len(icaos) < M:
        raise ValueError(f"at most {len(STUDY + EXTRA)} vertiports available, asked for {M}")
    db = airportsdata.load("ICAO")
    geod = pyproj.Geod(ellps="WGS84")
    rng = np.random.default_rng(seed)
    pads = math.ceil(N / 2)
    vps = [{"id": i + 1, "icao": c, "name": db[c]["name"], "lat": db[c]["lat"],
            "lon": db[c]["lon"], "pads": pads} for i, c in enumerate(icaos)]
    routes = []
    for a in vps:
        for b in vps:
            if a is b:
                continue
            _, _, m = geod.inv(a["lon"], a["lat"], b["lon"], b["lat"])
            miles = m / 1609.344
            if miles <= 60.0:
                routes.append({"origin": a["id"], "destination": b["id"], "miles": miles})
    steps = []
    for t in range(T):
        hour = t / 2.0
        peak = 0.2 + math.exp(-((hour - 8) ** 2) / 2) + math.exp(-((hour - 17.5) ** 2) / 2)
        lam = [demand_scale * math.exp(-r["miles"] / 30.0) * peak for r in routes]
        dem = rng.poisson(lam)
        steps.append({
            "t": t, "start": f"{t // 2:02d}:{30 * (t % 2):02d}",
            "price_per_kwh": 0.45 if 16 <= hour < 21 else 0.25,
            "demand": [{"origin": r["origin"], "destination": r["destination"], "passengers": int(d)}
                       for r, d in zip(routes, dem, strict=True)],
        })
    return {
        "case": f"SCALE_M{M}_N{N}_T{T}", "M": M, "N": N, "block": "SYN", "step_minutes": 30,
        "vertiports": vps, "routes": routes,
        "aircraft": {"count": N, "capacity": 4, "seats": 5, "battery_kwh": 140.0,
                     "range_miles": 60.0, "cruise_mph": 150.0},
        "economics": {"fare_per_passenger_mile": 4.0, "cost_per_seat_mile": 1.0},
        "steps": steps,
    }


def _peak_mib() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    return r / 1024.0


def run_case(M: int, N: int, T: int, step_kwh: float | None, rounding: str, time_limit: float,
             max_arcs: int, lp_solver: str = "choose") -> dict:
    """One solve in this (fresh) process; returns a table row."""
    from deepdispatch.instance import Instance
    from deepdispatch.optimize.flow import build_graph, solve_flow
    from deepdispatch.optimize.result import OptimizeError

    inst = Instance.from_dict(scale_instance_dict(M, N, T), source=f"scale M{M} N{N} T{T}")
    row = {"M": M, "N": N, "T": T, "routes": len(inst.routes), "energy_step_kwh": step_kwh,
           "rounding": rounding if step_kwh else "exact"}
    t0 = time.perf_counter()
    try:
        g = build_graph(inst, step_kwh, rounding, max_arcs=max_arcs)
    except OptimizeError as exc:
        row.update(status="too_large", note=str(exc).split(": ", 1)[-1][:80],
                   graph_seconds=time.perf_counter() - t0, peak_mib=_peak_mib())
        return row
    row.update(nodes=g.n_nodes, arcs=g.n_arcs, energy_states=g.energy_states())
    del g
    res = solve_flow(inst, time_limit_s=time_limit, energy_step_kwh=step_kwh, rounding=rounding,
                     max_arcs=max_arcs, highs_options={"mip_lp_solver": lp_solver})
    row.update(
        status=res.status, objective=res.objective, bound=res.bound, gap=res.gap,
        replay_profit=res.replay_profit, build_seconds=res.build_seconds,
        solve_seconds=res.solve_seconds, peak_mib=_peak_mib(),
    )
    return row


def run_isolated(*args) -> dict:
    ctx = mp.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=1, mp_context=ctx) as ex:
        return ex.submit(run_case, *args).result()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--time-limit", type=float, default=60.0, help="solver seconds per solve")
    p.add_argument("--max-arcs", type=int, default=300_000,
                   help="largest graph attempted; larger exact graphs fall back to discretisation")
    p.add_argument("--steps", default="5", help="comma-separated energy steps (kWh) to try")
    p.add_argument("--lp-solver", default="ipm", help="HiGHS mip_lp_solver (ipm: fast root LP "
                   "on these degenerate time-space LPs; choose: HiGHS default, dual simplex)")
    p.add_argument("--quick", action="store_true", help="only the two smaller sizes")
    p.add_argument("--out", help="CSV to write the table to")
    a = p.parse_args(argv)
    import pandas as pd

    sizes = [(5, 20, 48), (5, 100, 48), (10, 50, 48), (20, 100, 48)]
    if a.quick:
        sizes = sizes[:2]
    rows = []
    for M, N, T in sizes:
        exact = run_isolated(M, N, T, None, "up", a.time_limit, a.max_arcs, a.lp_solver)
        rows.append(exact)
        print(exact, flush=True)
        if exact["status"] in ("optimal",):
            continue
        for step in (float(v) for v in a.steps.split(",")):
            pair = []
            for rounding in ("up", "down"):
                r = run_isolated(M, N, T, step, rounding, a.time_limit, a.max_arcs, a.lp_solver)
                rows.append(r)
                pair.append(r)
                print(r, flush=True)
            # true optimum in [conservative plan's replayed profit, optimistic model's bound]
            lo = pair[0].get("replay_profit")
            hi = pair[1].get("bound")
            if lo is not None and hi is not None and np.isfinite(hi):
                pair[0]["bracket"] = f"[{lo:.0f}, {hi:.0f}] rel width {(hi - lo) / max(abs(hi), 1e-9):.2%}"
    df = pd.DataFrame(rows)
    cols = [c for c in ["M", "N", "T", "routes", "rounding", "energy_step_kwh", "nodes", "arcs",
                        "energy_states", "status", "objective", "bound", "gap", "replay_profit",
                        "build_seconds", "solve_seconds", "peak_mib", "bracket", "note"] if c in df]
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        print(df[cols].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    if a.out:
        df[cols].to_csv(a.out, index=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
