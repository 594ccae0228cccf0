"""Scale study of the benchmark optimiser: a full day (48 steps), up to N = 100 aircraft
and M = 20 vertiports (real Bay Area airports), SYNTHETIC demand and prices.

Usage::

    .venv/bin/python benchmarks/bench_scale.py [--time-limit 60] [--steps 5,10,20] [--quick]
        [--out results/benchmarks/scale.csv]     # also writes scale.md beside it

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
resulting bracket width (the discretisation error bound actually achieved; see
:mod:`deepdispatch.optimize.discretise`).

Every solve gets a MIP start (``--start greedy``): the greedy baseline's plan from
:func:`deepdispatch.plans.default_placement`, run on the model's (rounded) batteries and
mapped onto the graph's arcs (:func:`deepdispatch.optimize.start.start_flow`), so a
time-limited solve is never worse than the greedy plan.

Columns: ``model`` exact or ``D{step} up/down``; ``arcs``/``variables`` of the MILP;
``objective`` the model's value of the returned plan; ``replay_profit`` that plan
replayed through the true dynamics (a true lower bound for exact and ``up``);
``start_profit`` the MIP start's model value; ``bound`` HiGHS' dual bound on the
model; ``gap`` (bound - objective) / |objective|; times in seconds (``build_s``: graph,
model and start; ``solve_s``: HiGHS), ``peak_mib`` the case process' max RSS.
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


def scale_instance_dict(M: int, N: int, T: int = 48, seed: int = 0,
                        demand_scale: float = 6.0) -> dict:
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
            "demand": [{"origin": r["origin"], "destination": r["destination"],
                        "passengers": int(d)}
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
             max_arcs: int, lp_solver: str = "ipm", start: str | None = "greedy") -> dict:
    """One solve in this (fresh) process; returns a table row."""
    from deepdispatch.instance import Instance
    from deepdispatch.optimize.flow import solve_flow
    from deepdispatch.optimize.graph import build_graph
    from deepdispatch.optimize.result import OptimizeError

    inst = Instance.from_dict(scale_instance_dict(M, N, T), source=f"scale M{M} N{N} T{T}")
    model = "exact" if step_kwh is None else f"D{step_kwh:g} {rounding}"
    row = {"M": M, "N": N, "T": T, "routes": len(inst.routes), "model": model}
    t0 = time.perf_counter()
    try:
        g = build_graph(inst, step_kwh, rounding, max_arcs=max_arcs)
    except OptimizeError as exc:
        row.update(status="too_large", note=str(exc).split(": ", 1)[-1][:90],
                   build_s=time.perf_counter() - t0, peak_mib=_peak_mib())
        return row
    row.update(arcs=g.n_arcs, energy_states=g.energy_states())
    del g
    res = solve_flow(inst, time_limit_s=time_limit, energy_step_kwh=step_kwh, rounding=rounding,
                     max_arcs=max_arcs, highs_options={"mip_lp_solver": lp_solver}, start=start)
    row.update(
        variables=res.stats["variables"], status=res.status, objective=res.objective,
        replay_profit=res.replay_profit, start_profit=res.stats["start_objective"],
        bound=res.bound, gap=res.gap, build_s=res.build_seconds, solve_s=res.solve_seconds,
        peak_mib=_peak_mib(),
    )
    return row


def run_isolated(*args) -> dict:
    ctx = mp.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=1, mp_context=ctx) as ex:
        return ex.submit(run_case, *args).result()


COLS = ["M", "N", "T", "routes", "model", "arcs", "variables", "status", "objective",
        "replay_profit", "start_profit", "bound", "gap", "build_s", "solve_s", "peak_mib", "note"]
BRACKET_COLS = ["M", "N", "T", "step_kwh", "lower", "upper", "width", "rel_width"]


def brackets(rows: list[dict]) -> list[dict]:
    """Per discretised (M, N, D): the true optimum lies in [lower, upper], lower = the
    conservative (up) plan's replayed profit, upper = the optimistic (down) model's bound."""
    out = []
    by = {(r["M"], r["N"], r["T"], r["model"]): r for r in rows}
    for (M, N, T, model), up in by.items():
        if not model.endswith(" up"):
            continue
        down = by.get((M, N, T, model[:-3] + " down"), {})
        lo, hi = up.get("replay_profit"), down.get("bound")
        if lo is None or hi is None or not np.isfinite(lo) or not np.isfinite(hi):
            continue
        out.append({"M": M, "N": N, "T": T, "step_kwh": float(model[1:-3]), "lower": lo,
                    "upper": hi, "width": hi - lo, "rel_width": (hi - lo) / max(abs(hi), 1e-9)})
    for (M, N, T), grp in _group(out).items():
        if len(grp) > 1:  # every bracket is valid: intersect them
            lo, hi = max(g["lower"] for g in grp), min(g["upper"] for g in grp)
            out.append({"M": M, "N": N, "T": T, "step_kwh": "all", "lower": lo, "upper": hi,
                        "width": hi - lo, "rel_width": (hi - lo) / max(abs(hi), 1e-9)})
    return out


def _group(rows: list[dict]) -> dict:
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["M"], r["N"], r["T"]), []).append(r)
    return groups


def _markdown(df, float_cols: dict[str, str]) -> str:
    def fmt(c, v):
        if v is None or (isinstance(v, float) and not np.isfinite(v)):
            return "" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v)
        numeric = isinstance(v, (int, float, np.integer, np.floating))
        return format(v, float_cols[c]) if c in float_cols and numeric else str(v)

    lines = ["| " + " | ".join(df.columns) + " |", "|" + "---|" * len(df.columns)]
    for _, r in df.iterrows():
        lines.append("| " + " | ".join(fmt(c, r[c]) for c in df.columns) + " |")
    return "\n".join(lines) + "\n"


FMT = {"objective": ",.2f", "replay_profit": ",.2f", "start_profit": ",.2f", "bound": ",.2f",
       "gap": ".4f", "build_s": ".2f", "solve_s": ".2f", "peak_mib": ".0f", "lower": ",.2f",
       "upper": ",.2f", "width": ",.2f", "rel_width": ".2%", "step_kwh": "g", "arcs": ".0f",
       "variables": ".0f"}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--time-limit", type=float, default=60.0, help="solver seconds per solve")
    p.add_argument("--max-arcs", type=int, default=300_000,
                   help="largest graph attempted; larger exact graphs fall back to discretisation")
    p.add_argument("--steps", default="5,10,20", help="comma-separated energy steps (kWh) to try")
    p.add_argument("--lp-solver", default="ipm", help="HiGHS mip_lp_solver (ipm: fast root LP "
                   "on these degenerate time-space LPs; choose: HiGHS default, dual simplex)")
    p.add_argument("--start", default="greedy", choices=["greedy", "wait", "none"],
                   help="MIP start (see deepdispatch.optimize.start.start_flow)")
    p.add_argument("--quick", action="store_true", help="only the two smaller sizes")
    p.add_argument("--sizes", help="M:N pairs, e.g. 10:50,20:100 (default: the four sizes)")
    p.add_argument("--out", default="results/benchmarks/scale.csv",
                   help="CSV for the table (a Markdown copy and the brackets go beside it)")
    a = p.parse_args(argv)
    import pandas as pd

    sizes = [(5, 20, 48), (5, 100, 48), (10, 50, 48), (20, 100, 48)]
    if a.sizes:
        sizes = [(int(x.split(":")[0]), int(x.split(":")[1]), 48) for x in a.sizes.split(",")]
    if a.quick:
        sizes = sizes[:2]
    start = None if a.start == "none" else a.start
    rows = []
    for M, N, T in sizes:
        exact = run_isolated(M, N, T, None, "up", a.time_limit, a.max_arcs, a.lp_solver, start)
        rows.append(exact)
        print(exact, flush=True)
        if exact["status"] == "optimal":
            continue
        for step in (float(v) for v in a.steps.split(",")):
            for rounding in ("up", "down"):
                r = run_isolated(M, N, T, step, rounding, a.time_limit, a.max_arcs, a.lp_solver,
                                 start)
                rows.append(r)
                print(r, flush=True)
    df = pd.DataFrame(rows)
    df = df[[c for c in COLS if c in df]]
    br = pd.DataFrame(brackets(rows), columns=BRACKET_COLS)
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        print(df.drop(columns=["note"], errors="ignore").to_string(
            index=False, float_format=lambda v: f"{v:.6g}"))
        if len(br):
            print("\ntrue optimum in [lower, upper]:")
            print(br.to_string(index=False, float_format=lambda v: f"{v:.6g}"))
    if a.out:
        from pathlib import Path

        out = Path(a.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        df.to_csv(out, index=False)
        br.to_csv(out.with_name(out.stem + "_brackets.csv"), index=False)
        md = (f"Scale study (`benchmarks/bench_scale.py --time-limit {a.time_limit:g} "
              f"--steps {a.steps} --start {a.start}`), synthetic demand, T = 48 steps.\n\n")
        md += _markdown(df, FMT)
        if len(br):
            md += "\nTrue optimum in [lower, upper] (lower: conservative plan replayed; upper: "
            md += "optimistic model's bound):\n\n" + _markdown(br, FMT)
        out.with_suffix(".md").write_text(md)
        print(f"wrote {out}, {out.with_suffix('.md')}, {out.with_name(out.stem + '_brackets.csv')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
