"""Optimality-gap heat map of one method over the cases."""

from pathlib import Path

import pandas as pd

from deepdispatch.evaluate import load_study
from deepdispatch.logs import script_logging
from deepdispatch.report.figures import gap_heatmap_figure
from deepdispatch.style import save_figure

with script_logging(snakemake):
    gaps = pd.read_csv(snakemake.input.gaps)
    fig = gap_heatmap_figure(gaps, snakemake.wildcards.method,
                             study=load_study(Path(snakemake.input.study[0]).parent))
    save_figure(fig, snakemake.output.png, snakemake.output.pdf, dpi=snakemake.params.dpi)
