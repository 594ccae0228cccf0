"""Collect every run's one-row profit CSV into results/tables/profit.csv (SPEC section 8)."""

from deepdispatch.logs import script_logging
from deepdispatch.results import collect_rows

with script_logging(snakemake) as log:
    df = collect_rows(list(snakemake.input.rows))
    df.to_csv(snakemake.output[0], index=False)
    log.info("profit table: %d rows, methods %s -> %s", len(df), sorted(set(df["method"])),
             snakemake.output[0])
