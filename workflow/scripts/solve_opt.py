"""Solve one case exactly: optimal plan CSV + profit row (method ``opt``).

params: case (grid id), options (:func:`deepdispatch.config.optimizer_options`:
time_limit_s (s), mip_rel_gap, seed, rolling_start); threads: snakemake.threads.
With a ``rolling_start`` (the scale cases) the rolling horizon's plan
(:func:`deepdispatch.optimize.rolling.rolling_horizon`) is the whole-day model's MIP start
and its time counts in ``solve_seconds``; the row's ``bound`` is HiGHS' bound on the
exact model: a certified upper bound on the case's optimum.
input: instance (JSON). output: plan (CSV, SPEC section 8), row (one-row profit CSV with
bound, gap, build_seconds, solver). log: python (this script), solver (HiGHS log).
The written plan is replayed through the dynamics; the script fails if it does not
replay or if its profit differs from the model objective by a cent or more.
"""

from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.optimize import ABS_GAP_TOL, solve
from deepdispatch.optimize.rolling import rolling_horizon
from deepdispatch.plans import read_plan, replay_plan, write_plan
from deepdispatch.results import profit_row, write_row

with script_logging(snakemake) as log:
    p = snakemake.params
    o = p.options
    inst = load_instance(snakemake.input.instance)
    start, start_seconds = None, 0.0
    if o["rolling_start"] is not None:
        r = o["rolling_start"]
        rh = rolling_horizon(inst, window=int(r["window"]), commit=int(r["commit"]),
                             time_limit_s=float(r["time_limit_s"]), threads=int(snakemake.threads),
                             seed=int(o["seed"]))
        start, start_seconds = rh.flow, rh.seconds
        log.info("%s: MIP start from a rolling horizon (window %s, commit %s): "
                 "$%.2f (%s) in %.2f s", p.case, r["window"], r["commit"], rh.profit, rh.status,
                 rh.seconds)
    res = solve(
        inst, time_limit_s=float(o["time_limit_s"]), mip_rel_gap=float(o["mip_rel_gap"]),
        threads=int(snakemake.threads), seed=int(o["seed"]), log_file=snakemake.log.solver,
        start=start,
    )
    log.info("%s: %s", p.case, res.summary())
    if res.trajectory is None:
        raise RuntimeError(f"{p.case}: no feasible plan found ({res.status})")
    write_plan(snakemake.output.plan, inst, res.trajectory)
    report = replay_plan(inst, read_plan(snakemake.output.plan, inst))
    if not report.ok:
        raise RuntimeError(f"{p.case}: optimal plan does not replay:\n{report.summary()}")
    if abs(report.profit - res.objective) >= ABS_GAP_TOL:
        raise RuntimeError(
            f"{p.case}: replayed profit {report.profit:.6f} differs from the objective "
            f"{res.objective:.6f} by a cent or more"
        )
    if not res.optimal:
        log.warning("%s: NOT proven optimal (status %s, gap %.3g)", p.case, res.status, res.gap)
    write_row(
        snakemake.output.row,
        profit_row(
            p.case, "opt", report.profit, seed=None,
            solve_seconds=round(res.solve_seconds + start_seconds, 6),
            status=res.status, objective=round(res.objective, 6), bound=round(res.bound, 6),
            gap=res.gap, build_seconds=round(res.build_seconds, 6), solver=res.solver_version,
            solver_seed=res.seed, threads=res.threads,
        ),
    )
