"""Dispatch decisions, passengers per route and the financial profile of the worked case."""

import pandas as pd

from deepdispatch.instance import load_instance
from deepdispatch.logs import script_logging
from deepdispatch.registry import label as method_label
from deepdispatch.report.figures import dispatch_figure, financial_figure, passengers_figure
from deepdispatch.style import save_figure

with script_logging(snakemake):
    p = snakemake.params
    inst = load_instance(snakemake.input.instance)
    plan = pd.read_csv(snakemake.input.plan)
    opt = pd.read_csv(snakemake.input.opt_plan)
    label = method_label(p.method)
    o = snakemake.output
    save_figure(dispatch_figure(inst, plan, case=p.case, method_label=label), o.dispatch_png,
                o.dispatch_pdf, dpi=p.dpi)
    save_figure(passengers_figure(inst, plan, case=p.case, method_label=label), o.passengers_png,
                o.passengers_pdf, dpi=p.dpi)
    plans = {p.method: plan} if p.method == "opt" else {p.method: plan, "opt": opt}
    save_figure(financial_figure(plans, case=p.case), o.financial_png, o.financial_pdf, dpi=p.dpi)
