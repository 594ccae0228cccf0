# rules: optimize stage
# The benchmark optimiser (SPEC section 6, OPT): exact optimum of every case, proven (a
# scale case: time-limited from a rolling-horizon start, with its certified bound), with
# its plan (which fixes every method's initial placement) and profit row.
# Library: deepdispatch.optimize (flow model, linopy + HiGHS); script: workflow/scripts/solve_opt.py

import math

from deepdispatch.config import optimizer_options, optimizer_seconds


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
        # the study's options; a scale case (DAY) gets scale.optimize's limit and the rolling
        # horizon of scale.rolling as its MIP start (deepdispatch.config.optimizer_options)
        options=lambda wc: optimizer_options(config, bare_case(wc)),
        code=code_param(SCRIPTS / "solve_opt.py"),
    # before any training (a case's agents start from its optimal placement): see train.smk
    priority: 100
    threads: config["optimize"]["threads"]
    resources:
        mem_mb=2000,
        runtime=lambda wc: 5 + math.ceil(optimizer_seconds(optimizer_options(config, bare_case(wc))) / 60),
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/solve_opt.py"
