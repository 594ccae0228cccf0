"""The study's result tables (and ours) in its layout, beside its published numbers."""

from pathlib import Path

import pandas as pd

from deepdispatch.evaluate import load_study
from deepdispatch.logs import script_logging
from deepdispatch.report.render import write_table
from deepdispatch.report.tables import (
    cost_table,
    gap_layout_table,
    gap_summary_table,
    m3n5_table,
    profit_layout_table,
    recipe_gap_table,
    replay_table,
)

with script_logging(snakemake) as log:
    study = load_study(Path(snakemake.input.study[0]).parent)
    stats = pd.read_csv(snakemake.input.stats)
    gaps = pd.read_csv(snakemake.input.gaps)
    summary = pd.read_csv(snakemake.input.summary)
    replay = pd.read_csv(snakemake.input.replay)
    folder = Path(snakemake.output[0]).parent
    tables = [profit_layout_table(stats, m, study) for m in snakemake.params.methods]
    tables += [gap_layout_table(gaps, m, study) for m in snakemake.params.methods if m != "opt"]
    tables += [recipe_gap_table(gaps, m, study) for m in snakemake.params.recipe_methods]
    tables += [m3n5_table(stats, gaps, study), cost_table(stats, study)]
    for t in tables:
        write_table(t, folder)
        log.info("table %s", t.name)
    # their CSVs are the evaluate stage's (gap_summary.csv, replay_check.csv)
    write_table(gap_summary_table(summary, study), folder, formats=("md", "tex", "html"))
    write_table(replay_table(replay), folder, formats=("md", "tex", "html"))
