"""The dispersion sweep's table: summary per (demand model, case, method).

params: cases (the sweep's), demands (labels of its demand models), reference (mpc).
input: poisson (results/tables/stochastic.csv, the main run), rows (the sweep's per-day
row files). output: table (results/tables/stochastic_sweep.csv). Fails, like the main
table, if any method beats hindsight on a day of the sweep.
"""

import pandas as pd

from deepdispatch.logs import script_logging
from deepdispatch.stochastic.summary import check_rows, collect_rows, sweep_frame

with script_logging(snakemake) as log:
    p = snakemake.params
    sweep = collect_rows(list(snakemake.input.rows))
    check_rows(sweep)
    main = pd.read_csv(snakemake.input.poisson)
    rows = pd.concat([main[main["case"].isin(p.cases)], sweep], ignore_index=True)
    frame = sweep_frame(rows, p.cases, reference=p.reference)
    frame.to_csv(snakemake.output.table, index=False)
    for (demand, method), g in frame.groupby(["demand", "method"], sort=False):
        log.info("%s %s: mean %% of hindsight %.2f over %d cases", demand, method,
                 g["pct_hindsight_mean"].mean(), len(g))
