"""Profit vs fleet size for all methods, and computational cost vs problem size."""

from pathlib import Path

import pandas as pd

from deepdispatch.evaluate import load_study
from deepdispatch.logs import script_logging
from deepdispatch.report.figures import cost_figure, profit_vs_n_figure
from deepdispatch.style import save_figure

with script_logging(snakemake):
    stats = pd.read_csv(snakemake.input.stats)
    study = load_study(Path(snakemake.input.study[0]).parent)
    o, dpi = snakemake.output, snakemake.params.dpi
    save_figure(profit_vs_n_figure(stats, study=study), o.profit_png, o.profit_pdf, dpi=dpi)
    save_figure(cost_figure(stats, study=study), o.cost_png, o.cost_pdf, dpi=dpi)
