"""Mean/std over seeds, optimality gaps per case and method, and the gap summary."""

from pathlib import Path

import pandas as pd

from deepdispatch.evaluate import gap_summary, gap_table, load_study, run_gaps, run_stats
from deepdispatch.logs import script_logging

with script_logging(snakemake) as log:
    profit = pd.read_csv(snakemake.input.profit)
    study = load_study(Path(snakemake.input.study[0]).parent)
    stats = run_stats(profit)
    gaps = gap_table(profit)
    summary = gap_summary(gaps, study, runs=run_gaps(profit))
    stats.to_csv(snakemake.output.stats, index=False)
    gaps.to_csv(snakemake.output.gaps, index=False)
    summary.to_csv(snakemake.output.summary, index=False)
    for r in summary.itertuples():
        log.info("%s: %d case(s), %d run(s), "
                 "mean gap %.3f%% (95%% CI %.3f-%.3f%%), max gap %.3f%% (%s)", r.method, r.cases,
                 r.runs, r.gap_percent_mean, r.gap_percent_ci_low, r.gap_percent_ci_high,
                 r.gap_percent_max, r.case_max)
