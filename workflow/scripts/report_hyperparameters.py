"""Hyperparameters of the agents as used (every run's hyperparameters.json), beside the study's."""

import json
from pathlib import Path

from deepdispatch.evaluate import load_study
from deepdispatch.logs import script_logging
from deepdispatch.report.render import write_table
from deepdispatch.report.setup_tables import hyperparameter_table

with script_logging(snakemake):
    study = load_study(Path(snakemake.input.study[0]).parent)
    used = {}
    for method, path in zip(snakemake.params.methods, snakemake.input.hyper, strict=True):
        used.setdefault(method, []).append(json.loads(Path(path).read_text()))
    write_table(hyperparameter_table(used, study), Path(snakemake.output[0]).parent)
