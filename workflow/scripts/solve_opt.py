"""Solve one case exactly: optimal plan CSV + profit row (method ``opt``).

params: case (grid id), time_limit_s (s), mip_rel_gap, seed; threads: snakemake.threads.
input: instance (JSON). output: plan (CSV, SPEC section 8), row (one-row profit CSV with
bound, gap, build_seconds, solver). log: python (this script), solver (HiGHS log).
The written plan is replayed through the dynamics; the script fails if it does not
replay or if its profit differs from the model objective by a cent or more.
"""

from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.optimize import ABS_GAP_TOL, solve
from deepdispatch.plans import read_plan, replay_plan, write_plan
from deepdispatch.results import profit_row, write_row

with script_logging(snakemake) as log:
    p = snakemake.params
    inst = load_instance(snakemake.input.instance)
    res = solve(
        inst, time_limit_s=float(p.time_limit_s), mip_rel_gap=float(p.mip_rel_gap),
        threads=int(snakemake.threads), seed=int(p.seed), log_file=snakemake.log.solver,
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
            p.case, "opt", report.profit, seed=None, solve_seconds=round(res.solve_seconds, 6),
            status=res.status, objective=round(res.objective, 6), bound=round(res.bound, 6),
            gap=res.gap, build_seconds=round(res.build_seconds, 6), solver=res.solver_version,
            solver_seed=res.seed, threads=res.threads,
        ),
    )
