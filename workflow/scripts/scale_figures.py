"""The scale stage's figures (PNG at params.dpi and PDF): % of the certified bound per method
and case, and compute against size.

params: dpi. input: table (results/tables/scale.csv). output: bound, compute ([png, pdf]).
Library: deepdispatch.report.scale.
"""

import pandas as pd

from deepdispatch.logs import script_logging
from deepdispatch.report.scale import compute_figure, pct_of_bound_figure
from deepdispatch.style import save_figure

with script_logging(snakemake) as log:
    table = pd.read_csv(snakemake.input.table)
    for fig, (png, pdf) in ((pct_of_bound_figure(table), snakemake.output.bound),
                            (compute_figure(table), snakemake.output.compute)):
        save_figure(fig, png, pdf, dpi=int(snakemake.params.dpi))
        log.info("figure -> %s", png)
