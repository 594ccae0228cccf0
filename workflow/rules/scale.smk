# rules: scale stage - a full operating day and a larger Bay Area network
# The scale grid's cases (scale.cases, M{M}_N{N}_DAY; instances from inputs.smk) run through
# the study's own rules where a method has one: the optimiser (optimize.smk: time-limited,
# from the rolling horizon's plan, with HiGHS' certified bound), greedy and random
# (baselines.smk), MA-DQN (train.smk, the pipeline's profile). The rolling horizon is the
# stage's own method. Every plan is replayed again by scale_table, which scores each run
# as % of its case's certified bound.
# Library: deepdispatch.optimize.rolling, deepdispatch.report.scale;
# scripts: workflow/scripts/scale_rolling.py, scale_table.py, scale_figures.py
# Target: `snakemake --cores 2 scale` (not in the default run).

import math


include: "helpers/scale.smk"


rule scale_rolling:
    input:
        instance="results/instances/{case}.json",
    output:
        plan="results/plans/rolling/{case}.csv",
        row="results/rows/rolling/{case}.csv",
    log:
        "results/logs/scale_rolling/{case}.log",
    benchmark:
        "results/benchmarks/scale_rolling/{case}.tsv"
    params:
        case=bare_case,
        rolling=config["scale"]["rolling"],
        seed=config["optimize"]["seed"],
        code=code_param(SCRIPTS / "scale_rolling.py"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=lambda wc: 5 + math.ceil(48 * config["scale"]["rolling"]["time_limit_s"] / 60),
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/scale_rolling.py"


rule scale_table:
    input:
        instances=expand("results/instances/{case}.json", case=SCALE_CASE_IDS),
        rows=scale_paths("rows"),
        plans=scale_paths("plans"),
        metadata="results/inputs/scale/metadata.json",
    output:
        table="results/tables/scale.csv",
        summary="results/tables/scale_summary.csv",
        markdown="results/tables/scale.md",
        readme="results/tables/scale_readme_block.md",
    log:
        "results/logs/scale_table/scale_table.log",
    params:
        methods=SCALE_METHODS,
        code=code_param(SCRIPTS / "scale_table.py"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/scale_table.py"


rule scale_figures:
    input:
        table=rules.scale_table.output.table,
    output:
        bound=multiext("results/figures/scale_pct_of_bound", ".png", ".pdf"),
        compute=multiext("results/figures/scale_compute", ".png", ".pdf"),
    log:
        "results/logs/scale_figures/scale_figures.log",
    params:
        dpi=config["report"]["dpi"],
        code=code_param(SCRIPTS / "scale_figures.py"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/scale_figures.py"
