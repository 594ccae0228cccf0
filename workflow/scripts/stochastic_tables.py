"""Collect the stochastic stage's rows, check the hindsight bound, write the summary.

params: reference (method of the paired differences, mpc). input: rows (per-day row
files). output: table (results/tables/stochastic.csv), summary_csv/md/tex. Fails if a
case lacks a proven hindsight optimum on a day, a method misses a day, or any method
earns more than hindsight on any day.
"""

from pathlib import Path

from deepdispatch.logs import script_logging
from deepdispatch.stochastic.summary import check_rows, collect_rows, summary_frame, summary_table

with script_logging(snakemake) as log:
    out = snakemake.output
    df = collect_rows(list(snakemake.input.rows))
    check_rows(df)
    df.to_csv(out.table, index=False)
    frame = summary_frame(df, reference=snakemake.params.reference)
    table = summary_table(frame, reference=snakemake.params.reference)
    table.to_csv(out.summary_csv)
    Path(out.summary_md).write_text(table.to_markdown())
    Path(out.summary_tex).write_text(table.to_latex())
    allrows = frame[frame["case"] == "all"]
    for _, r in allrows.iterrows():
        log.info("%s: mean %% of hindsight %.2f over %d cases", r["method"],
                 r["pct_hindsight_mean"], r["cases"])
    log.info("%d rows, %d cases: no method beats hindsight on any day", len(df),
             df["case"].nunique())
