# rules: optimize stage
# The benchmark optimiser (SPEC section 6, OPT): exact optimum of every case, proven,
# with its plan (which fixes every method's initial placement) and profit row.
# Library: deepdispatch.optimize (flow model, linopy + HiGHS); script: workflow/scripts/solve_opt.py

import math


rule solve_opt:
    input:
        instance="results/instances/{case}.json",
    output:
        plan="results/plans/opt/{case}.csv",
        row="results/rows/opt/{case}.csv",
    log:
        python="results/logs/solve_opt/{case}.log",
        solver="results/logs/solve_opt/{case}.highs.log",
    benchmark:
        "results/benchmarks/solve_opt/{case}.tsv"
    params:
        case=bare_case,
        time_limit_s=config["optimize"]["time_limit_s"],
        mip_rel_gap=config["optimize"]["mip_rel_gap"],
        seed=config["optimize"]["seed"],
    # before any training (a case's agents start from its optimal placement): see train.smk
    priority: 100
    threads: config["optimize"]["threads"]
    resources:
        mem_mb=2000,
        runtime=lambda wc: 5 + math.ceil(config["optimize"]["time_limit_s"] / 60),
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/solve_opt.py"
