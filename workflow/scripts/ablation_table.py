"""The recipe ablation's tables: every run's two networks, each variant's mean gap.

params: runs (variant, regime, case, seed of every run, in the order of the inputs).
input: hyper, plans, final_plans, evaluations (every run's files), instances, opt_rows
(the optimum's row of each run's case), study (the study's published figures).
output: rows (results/tables/recipe_ablation.csv), summary (csv), md, tex, html (the
summary's table), readme (the README's block), progress_runs (every run's gaps along its
training), progress and progress_md (their means per variant and regime).
"""

from pathlib import Path

from deepdispatch.evaluate import load_study
from deepdispatch.logs import script_logging
from deepdispatch.report.ablation import (
    ablation_rows,
    ablation_summary,
    ablation_table,
    progress_summary,
    progress_table,
    readme_block,
    training_progress,
)
from deepdispatch.report.render import write_table

with script_logging(snakemake) as log:
    inp, out = snakemake.input, snakemake.output
    runs = [{**r, "run_dir": Path(h).parent, "instance": i, "opt_row": o}
            for r, h, i, o in zip(snakemake.params.runs, inp.hyper, inp.instances,
                                  inp.opt_rows, strict=True)]
    changes = {v["name"]: v["changes"] for v in snakemake.config["recipe_ablation"]["variants"]}
    rows = ablation_rows(runs, changes)
    rows.to_csv(out.rows, index=False)
    log.info("%d runs, %d rows (both plans of every run replayed) -> %s", len(runs), len(rows),
             out.rows)
    summary = ablation_summary(rows, load_study(Path(inp.study[0]).parent))
    summary.to_csv(out.summary, index=False)
    table = ablation_table(summary)
    write_table(table, Path(out.md).parent, formats=("md", "tex", "html"))
    Path(out.readme).write_text(readme_block(summary, table))
    for r in summary.itertuples():
        log.info("%s (%s network), %s: mean gap %.2f%% [%.2f, %.2f] over %d runs; study %.2f%%",
                 r.variant, r.selection, r.regime, r.gap_percent_mean, r.gap_percent_low,
                 r.gap_percent_high, r.runs, r.study_gap_percent_mean)
    progress = training_progress(runs)
    progress.to_csv(out.progress_runs, index=False)
    progress_means = progress_summary(progress)
    write_table(progress_table(progress_means), Path(out.progress).parent, formats=("csv", "md"))
    for r in progress_means.itertuples():
        log.info("%s, %s: greedy gap %.2f%% in the middle tenth, %.2f%% in the last "
                 "(change %+.2f [%+.2f, %+.2f] points, %d of %d runs improving)", r.variant,
                 r.regime, r.greedy_gap_middle, r.greedy_gap_last, r.change, r.change_low,
                 r.change_high, r.runs_improving, r.runs)
