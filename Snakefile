# deepdispatch: public data -> instances -> optimum, agents, baselines -> tables, figures.
# Usage: `snakemake --cores 2` (full study) or a named target:
#   snakemake --cores 2 instances | opt | baselines | train | evaluate | report | stochastic
#   (not in the default run: scale_instances | scale | study_regime | recipe_ablation | release)
import os


configfile: os.path.join(workflow.basedir, "config/config.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/inputs.smk"
include: "workflow/rules/optimize.smk"
include: "workflow/rules/baselines.smk"
include: "workflow/rules/custom.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/stochastic.smk"
include: "workflow/rules/study_regime.smk"
include: "workflow/rules/recipe_ablation.smk"
include: "workflow/rules/scale.smk"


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


# Online dispatch on sampled days of uncertain demand (SPEC section 9), part of `all`.
rule stochastic:
    input:
        rules.stochastic_tables.output,
        rules.stochastic_sweep_table.output,
        rules.stochastic_figures.output,
        rules.report_stochastic.output,


# The full study (the default target): the study's tables and figures, and the stochastic stage.
rule all:
    default_target: True
    input:
        rules.evaluate.input,
        rules.report.input,
        rules.stochastic.input,


# The scale grid's instances: a full day on the study's network and on the larger
# scale network (config scale:); not in `all`.
rule scale_instances:
    input:
        expand("results/instances/{case}.json", case=SCALE_CASE_IDS),


# The scale stage: every method of scale.methods on every scale case, as % of the
# optimiser's certified bound: results/tables/scale.{csv,md}, results/figures/scale_*; not in
# `all`.
rule scale:
    input:
        rules.scale_table.output,
        rules.scale_figures.output,


# The study regime: the inputs implied by the study's published OPT profits, the
# study's methods on them, and the two-regime gap table; not in `all` (it retrains every
# case on the implied instances).
rule study_regime:
    input:
        rules.report_study_regime.output,
        rules.replay_check_study_regime.output,


# The publication bundle of the finished default run (results/release/); not in `all`.
include: "workflow/rules/release.smk"
