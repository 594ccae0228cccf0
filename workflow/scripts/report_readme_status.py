"""The README status block (Markdown) from the results; scripts/update_readme_status.py
inserts it."""

from pathlib import Path

import pandas as pd

from deepdispatch.logs import script_logging
from deepdispatch.report.readme import status_markdown

with script_logging(snakemake):
    block = status_markdown(pd.read_csv(snakemake.input.profit),
                            pd.read_csv(snakemake.input.summary),
                            pd.read_csv(snakemake.input.replay), run_name=snakemake.params.run_name)
    Path(snakemake.output[0]).write_text(block)
