"""The stochastic stage's page of the report and the README's block.

input: summary (results/tables/stochastic_summary.csv), table (results/tables/stochastic.csv,
the per-day rows), sweep (results/tables/stochastic_sweep.csv; an empty list when no sweep
case is configured), training (the records of the trained methods' training runs). params:
days (configured test days per case), demand (the main run's demand model, config
``stochastic.demand``), training ((method, seed, case) of each training input, in order).
output: notes (reST, deepdispatch.report.stochastic_page.stochastic_notes), notes_html (the
same page as HTML, the report's item), readme (Markdown, stochastic_readme_markdown;
scripts/update_readme_status.py copies it into README.md).
"""

from pathlib import Path

import pandas as pd

from deepdispatch.logs import script_logging
from deepdispatch.report.learning import learning_frame, training_frame
from deepdispatch.report.rst import rst_to_html
from deepdispatch.report.stochastic_page import stochastic_notes, stochastic_readme_markdown
from deepdispatch.report.stochastic_stats import (
    method_stats,
    read_summary,
    read_sweep,
    target_verdicts,
)

with script_logging(snakemake) as log:
    i, o, p = snakemake.input, snakemake.output, snakemake.params
    summary = read_summary(i.summary)

    def files(name: str) -> list[str]:
        """The input list ``name`` (one file comes as a string, none as an empty list)."""
        got = getattr(i, name, None) or []
        return [got] if isinstance(got, str) else list(got)

    sweep_files = files("sweep")
    sweep = read_sweep(sweep_files[0]) if sweep_files else None
    records = [(*key, path) for key, path in zip(p.training, files("training"), strict=True)]
    learning = learning_frame(pd.read_csv(i.table), training_frame(records))
    rst = stochastic_notes(summary, sweep, learning)
    Path(o.notes).write_text(rst)
    Path(o.notes_html).write_text(rst_to_html(rst))
    Path(o.readme).write_text(stochastic_readme_markdown(summary, days=p.days, demand=p.demand))
    for r in method_stats(summary).itertuples():
        log.info(
            "%s: %.2f%% of hindsight over %d case(s), %+.2f $/day vs mpc "
            "(95%% CI above 0 on %d cases, below on %d)",
            r.method,
            r.pct_mean,
            r.cases,
            r.diff_mean,
            r.above,
            r.below,
        )
    for v in target_verdicts(summary).values():
        log.info("%s", v["text"])
    log.info("notes -> %s, README block -> %s", o.notes, o.readme)
