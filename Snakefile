# deepdispatch: public data -> instances -> optimum, agents, baselines -> tables, figures.
# Usage: `snakemake --cores 2` (full study) or a named target:
#   snakemake --cores 2 instances | opt | baselines | train | evaluate | report
import os


configfile: os.path.join(workflow.basedir, "config/config.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/inputs.smk"
include: "workflow/rules/optimize.smk"
include: "workflow/rules/baselines.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/stochastic.smk"
include: "workflow/rules/study_regime.smk"


rule all:
    default_target: True
    input:
        rules.evaluate.input,
        rules.report.input,


rule instances:
    input:
        expand("results/instances/{case}.json", case=CASE_IDS),


rule opt:
    input:
        all_paths("plans", methods={"opt"}),
        all_paths("rows", methods={"opt"}),


rule baselines:
    input:
        all_paths("plans", methods=set(config["baselines"]["methods"])),
        all_paths("rows", methods=set(config["baselines"]["methods"])),


rule train:
    input:
        all_paths("plans", methods=set(config["train"]["methods"]) | {f"{m}_rollout" for m in ROLLOUT_METHODS}),
        all_paths("rows", methods=set(config["train"]["methods"]) | {f"{m}_rollout" for m in ROLLOUT_METHODS}),


# Online dispatch on sampled days (issue 16); not in `all`: on all 36 cases it adds about
# 27 minutes on 2 cores (half of it training ma_dqn_stoch), beyond its 20-minute budget.
rule stochastic:
    input:
        rules.stochastic_tables.output,
        rules.stochastic_sweep_table.output,
        rules.stochastic_figures.output,
        rules.report_stochastic.output,


# The study regime (issue 18): the inputs implied by the study's published OPT profits, the
# study's methods on them, and the two-regime gap table; not in `all` (it retrains every
# case on the implied instances).
rule study_regime:
    input:
        rules.report_study_regime.output,
        rules.replay_check_study_regime.output,
