"""The stochastic stage's figures (PNG at params.dpi and PDF).

params: names (figure stems, in output order: % of hindsight per case, profit vs
compute, dispersion sweep), dpi. input: table (results/tables/stochastic.csv), sweep
(results/tables/stochastic_sweep.csv). output: png, pdf (lists in the order of names).
"""

import pandas as pd

from deepdispatch.logs import script_logging
from deepdispatch.stochastic.figures import compute_figure, pct_hindsight_figure, sweep_figure
from deepdispatch.stochastic.summary import summary_frame
from deepdispatch.style import save_figure

with script_logging(snakemake) as log:
    summary = summary_frame(pd.read_csv(snakemake.input.table))
    sweep = pd.read_csv(snakemake.input.sweep)  # header only when no sweep is configured
    makers = {
        "stochastic_pct_hindsight": lambda: pct_hindsight_figure(summary),
        "stochastic_compute": lambda: compute_figure(summary),
        "stochastic_sweep": lambda: sweep_figure(sweep),
    }
    for name, png, pdf in zip(snakemake.params.names, snakemake.output.png, snakemake.output.pdf,
                              strict=True):
        save_figure(makers[name](), png, pdf, dpi=int(snakemake.params.dpi))
        log.info("figure %s -> %s", name, png)
