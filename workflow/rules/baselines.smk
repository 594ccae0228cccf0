# rules: baselines stage
# Greedy (deterministic) and random (seeded) dispatch from the optimiser's initial
# placement (the t=0 `location` column of results/plans/opt/{case}.csv).
# Library: deepdispatch.baselines, deepdispatch.plans; script: workflow/scripts/baseline.py


rule baseline_greedy:
    input:
        instance="results/instances/{case}.json",
        placement="results/plans/opt/{case}.csv",
    output:
        plan="results/plans/greedy/{case}.csv",
        row="results/rows/greedy/{case}.csv",
    log:
        "results/logs/baseline_greedy/{case}.log",
    benchmark:
        "results/benchmarks/baseline_greedy/{case}.tsv"
    params:
        method="greedy",
        case=bare_case,
        seed=None,
        code=code_param(SCRIPTS / "baseline.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/baseline.py"


rule baseline_random:
    input:
        instance="results/instances/{case}.json",
        placement="results/plans/opt/{case}.csv",
    output:
        plan="results/plans/random/seed{seed}/{case}.csv",
        row="results/rows/random/seed{seed}/{case}.csv",
    log:
        "results/logs/baseline_random/seed{seed}/{case}.log",
    benchmark:
        "results/benchmarks/baseline_random/seed{seed}/{case}.tsv"
    params:
        method="random",
        case=bare_case,
        seed=lambda wc: int(wc.seed),
        code=code_param(SCRIPTS / "baseline.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/baseline.py"
