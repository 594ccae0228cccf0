"""The two instance sets side by side: gaps of every method on our instances and
on the study regime's, the fit's residuals and parameters, two figures and a notes page.

input: default_rows (the default run's profit rows of the compared methods), regime_profit
(the study regime's profit table), residuals, parameters
(the calibration's), study (the study's files), vertiports, routes, daily, by_step, prices
(the default inputs tables). params: the calibration's build params (cases, aircraft,
economics, min_daily_demand, suppliers, base_size), methods (the methods compared; each runs
in both sets), dpi. output: gaps_csv, summary, bounds (the most one aircraft can earn per
block, beside the study's best per-aircraft profit), readme (the README's study-regime
block), the tables ``regime_gap_{method}``,
``regime_gap_summary``, ``regime_fit`` and ``regime_parameters`` as ``{table}_{md|tex|html}``
(each in the folder of its output path), notes (reST), notes_html, profit_png/pdf, fit_png/pdf.
"""

import json
from pathlib import Path

import pandas as pd

from deepdispatch.evaluate import load_study
from deepdispatch.inputs.bound import aircraft_bounds
from deepdispatch.inputs.calibrate import RegimeBuilder
from deepdispatch.inputs.regime import load_fit
from deepdispatch.logs import script_logging
from deepdispatch.report.regime_figures import regime_fit_figure, regime_profit_figure
from deepdispatch.report.regime_frames import regime_gap_summary, regime_gaps
from deepdispatch.report.regime_page import regime_notes, regime_readme_markdown
from deepdispatch.report.regime_tables import (
    regime_fit_table,
    regime_gap_summary_table,
    regime_gap_table,
    regime_parameters_table,
)
from deepdispatch.report.render import write_table
from deepdispatch.report.rst import rst_to_html
from deepdispatch.results import collect_rows
from deepdispatch.style import save_figure

with script_logging(snakemake) as log:
    i, o, p = snakemake.input, snakemake.output, snakemake.params
    study = load_study(Path(i.study[0]).parent)
    default = collect_rows(list(i.default_rows))
    regime = pd.read_csv(i.regime_profit)
    residuals = pd.read_csv(i.residuals)
    fit = json.loads(Path(i.parameters).read_text())
    methods = list(p.methods)
    tables_in = {"vertiports": pd.read_csv(i.vertiports, dtype={"county_fips": str}),
                 "routes": pd.read_csv(i.routes), "daily": pd.read_csv(i.daily),
                 "demand": pd.read_csv(i.by_step), "prices": pd.read_csv(i.prices)}  # fmt: skip
    builder = RegimeBuilder(list(p.cases), tables_in, aircraft=p.aircraft, economics=p.economics,
                            min_daily_demand=float(p.min_daily_demand), suppliers=p.suppliers,
                            base_size=int(p.base_size))  # fmt: skip
    params, _, _ = load_fit(i.parameters)
    targets = residuals.set_index("case")["study_opt"].astype(float).to_dict()
    bounds = aircraft_bounds(builder, params, targets)
    bounds.to_csv(o.bounds, index=False)
    for r in bounds.itertuples():
        log.info("%s: study's best $%.2f per aircraft (%s); one aircraft on any network: at most "
                 "$%.2f (configured aircraft and prices), $%.2f (implied)", r.block,
                 r.study_per_aircraft, r.study_case, r.bound_default, r.bound_implied)  # fmt: skip
    summary = regime_gap_summary(default, regime, study, methods)
    tables = [regime_gap_table(default, regime, study, m) for m in methods]
    tables += [regime_gap_summary_table(summary), regime_fit_table(residuals, fit["tolerance"]),
               regime_parameters_table(fit)]  # fmt: skip
    for t in tables:
        folder = Path(getattr(o, f"{t.name}_md")).parent
        write_table(t, folder, formats=("md", "tex", "html"))
        log.info("table %s -> %s", t.name, folder)
    pd.concat([regime_gaps(default, regime, study, m) for m in methods],
              ignore_index=True).to_csv(o.gaps_csv, index=False)
    summary.to_csv(o.summary, index=False)
    Path(o.readme).write_text(regime_readme_markdown(fit, residuals, summary))
    for r in summary.itertuples():
        log.info("%s, %s: %d case(s), mean gap %.3f%% (95%% CI %.3f-%.3f%%), max %.3f%% (%s)",
                 r.method, r.regime, r.cases, r.gap_percent_mean, r.gap_percent_ci_low,
                 r.gap_percent_ci_high, r.gap_percent_max, r.case_max)  # fmt: skip
    rst = regime_notes(fit, residuals, bounds)
    Path(o.notes).write_text(rst)
    Path(o.notes_html).write_text(rst_to_html(rst))
    save_figure(regime_profit_figure(default, regime, study), o.profit_png, o.profit_pdf, dpi=p.dpi)
    save_figure(regime_fit_figure(residuals, fit), o.fit_png, o.fit_pdf, dpi=p.dpi)
