"""The scale stage's table: every run's row, its plan replayed again, scored against the bound.

params: methods (scale.methods, their order). input: instances (the scale cases' JSON),
rows (every run's profit row), plans (the same runs' plans, in the same order),
metadata (the scale network's inputs metadata: its extrapolations).
output: table (results/tables/scale.csv: case, M, N, T, method, seed, profit, bound,
compute_seconds, status), summary (the bracket per case), markdown (the stage's page),
readme (README's scale block, scripts/update_readme_status.py).
Library: deepdispatch.report.scale.
"""

import json
from pathlib import Path

import pandas as pd

from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.plans import MONEY_TOL, read_plan, replay_plan
from deepdispatch.report.scale import scale_markdown, scale_readme_block, scale_summary, scale_table

with script_logging(snakemake) as log:
    insts = {Path(p).stem: load_instance(p) for p in snakemake.input.instances}
    rows = []
    for row_path, plan_path in zip(snakemake.input.rows, snakemake.input.plans, strict=True):
        row = pd.read_csv(row_path)
        case = row["case"].iloc[0]
        report = replay_plan(insts[case], read_plan(plan_path, insts[case]))
        if not report.ok or abs(report.profit - float(row["profit"].iloc[0])) > MONEY_TOL:
            raise RuntimeError(f"{plan_path}: replays to ${report.profit:.2f}, its row {row_path} "
                               f"says ${float(row['profit'].iloc[0]):.2f}\n{report.summary()}")
        rows.append(row)
    table = scale_table(pd.concat(rows, ignore_index=True), {c: i.T for c, i in insts.items()},
                        list(snakemake.params.methods))
    table.to_csv(snakemake.output.table, index=False)
    summary = scale_summary(table)
    summary.to_csv(snakemake.output.summary, index=False)
    Path(snakemake.output.readme).write_text(scale_readme_block(table))
    meta = json.loads(Path(snakemake.input.metadata).read_text())
    Path(snakemake.output.markdown).write_text(scale_markdown(table, meta["extrapolations"]))
    for e in meta["extrapolations"]:
        log.warning("EXTRAPOLATION %s of %s: %s", e["input"], ", ".join(e["counties"]), e["method"])
    for _, s in summary.iterrows():
        log.info("%s: bound $%.2f, best plan $%.2f (%s), bracket %.4f%%", s["case"], s["bound"],
                 s["best_profit"], s["best_method"], s["bracket_pct"])
    log.info("%d runs on %d scale cases, every plan replayed", len(table), len(insts))
