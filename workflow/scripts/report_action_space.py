"""The single-agent action space for small M, N (the study's Table 1), from the env's decoder."""

from pathlib import Path

from deepdispatch.envs.joint import decode_joint_action
from deepdispatch.evaluate import load_study
from deepdispatch.logs import script_logging
from deepdispatch.report.render import write_table
from deepdispatch.report.setup_tables import action_space_table

with script_logging(snakemake):
    study = load_study(Path(snakemake.input.study[0]).parent)
    t = action_space_table(decode_joint_action, snakemake.params.M, snakemake.params.N, study)
    write_table(t, Path(snakemake.output[0]).parent)
