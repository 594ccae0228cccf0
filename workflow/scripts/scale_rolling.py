"""The rolling horizon (method ``rolling``) on one scale case: plan CSV + profit row.

params: case (grid id), rolling ({window, commit, time_limit_s}: steps optimised per solve,
steps committed per solve, HiGHS seconds per window), seed (HiGHS random_seed).
input: instance (JSON). output: plan (CSV, SPEC section 8), row (one-row profit CSV; its
solve_seconds is the whole run, model build included).
Library: deepdispatch.optimize.rolling.
"""

from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.optimize.rolling import rolling_horizon
from deepdispatch.plans import read_plan, replay_plan, write_plan
from deepdispatch.results import profit_row, write_row

with script_logging(snakemake) as log:
    p = snakemake.params
    r = p.rolling
    inst = load_instance(snakemake.input.instance)
    res = rolling_horizon(inst, window=int(r["window"]), commit=int(r["commit"]),
                          time_limit_s=float(r["time_limit_s"]), threads=int(snakemake.threads),
                          seed=int(p.seed), log=log)
    write_plan(snakemake.output.plan, inst, res.trajectory)
    report = replay_plan(inst, read_plan(snakemake.output.plan, inst))
    if not report.ok:
        raise RuntimeError(f"{p.case}: rolling-horizon plan does not replay:\n{report.summary()}")
    log.info("%s: rolling horizon (window %s, commit %s): profit $%.2f (%s), %d windows in %.2f s "
             "(model built once in %.2f s; longest window %.2f s)", p.case, r["window"],
             r["commit"], report.profit, res.status, len(res.window_seconds), res.seconds,
             res.build_seconds, max(res.window_seconds))
    write_row(snakemake.output.row, profit_row(
        p.case, "rolling", report.profit, seed=None, solve_seconds=round(res.seconds, 6),
        status=res.status, window=int(r["window"]), commit=int(r["commit"]),
        build_seconds=round(res.build_seconds, 6)))
