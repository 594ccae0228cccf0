"""The reproduction-notes page: deviations from the study, from config and run metadata."""

import json
from pathlib import Path

import pandas as pd

from deepdispatch.evaluate import load_study
from deepdispatch.logs import script_logging
from deepdispatch.report.notes import reproduction_notes
from deepdispatch.report.rst import rst_to_html

with script_logging(snakemake):
    p = snakemake.params
    profit = pd.read_csv(snakemake.input.profit)
    hyper = {}
    for method, path in zip(p.hyper_methods, snakemake.input.hyper, strict=True):
        hyper.setdefault(method, []).append(json.loads(Path(path).read_text()))
    meta = json.loads(Path(snakemake.input.inputs_metadata).read_text())
    rst = reproduction_notes(p.config, profit, hyper, meta,
                             load_study(Path(snakemake.input.study[0]).parent))
    Path(snakemake.output.rst).write_text(rst)
    Path(snakemake.output.html).write_text(rst_to_html(rst))
