# rules: stochastic stage (issue 16, SPEC section 9) - online dispatch on sampled days.
# Test days per case -> every method on the same days (hindsight, opt_plan, mpc, greedy;
# mpc_saa, seeded, on its cases) -> per-day rows -> results/tables/stochastic.csv, the
# hindsight-bound check, the summary table and the figures; the dispersion sweep redoes
# the methods on the sweep's cases under each of its demand models.
# Target: `snakemake --cores 2 stochastic`.
# Library: src/deepdispatch/stochastic/; scripts: workflow/scripts/stochastic_*.py.
# Uses CASE_IDS and SEEDS of common.smk (included first by the Snakefile).
#
# A run of a method is `{run}` in the paths: the method, or `{method}/seed{seed}` for a
# seeded one (mpc_saa), as in results/plans/.

from deepdispatch.stochastic.paths import (
    RUN_PATTERN,
    run_files,
    run_minutes,
    run_params,
    saa_cases,
    stage_cases,
    sweep_cases,
    sweep_demands,
)

STOCH = config["stochastic"]
STOCH_CASES = stage_cases(STOCH, CASE_IDS)
STOCH_SAA_CASES = saa_cases(STOCH, STOCH_CASES)
STOCH_SWEEP_CASES = sweep_cases(STOCH, STOCH_CASES)
SWEEP_DEMANDS = sweep_demands(STOCH)  # label -> model; Poisson is the main run's
STOCH_FIGURES = ["stochastic_pct_hindsight", "stochastic_compute", "stochastic_sweep"]


rule stochastic_scenarios:
    input:
        instance="results/instances/{case}.json",
    output:
        "results/scenarios/test/{case}.csv",
    log:
        "results/logs/stochastic_scenarios/{case}.log",
    benchmark:
        "results/benchmarks/stochastic_scenarios/{case}.tsv"
    params:
        case="{case}",
        demand=STOCH["demand"],
        days=STOCH["test_days"],
        seed=STOCH["seed"],
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_scenarios.py"


rule stochastic_method:
    input:
        instance="results/instances/{case}.json",
        scenarios="results/scenarios/test/{case}.csv",
        opt_plan="results/plans/opt/{case}.csv",
    output:
        plan="results/stochastic/plans/{run}/{case}.csv",
        rows="results/stochastic/rows/{run}/{case}.csv",
    wildcard_constraints:
        run=RUN_PATTERN,
    log:
        "results/logs/stochastic_method/{run}/{case}.log",
    benchmark:
        "results/benchmarks/stochastic_method/{run}/{case}.tsv"
    params:
        run=lambda wc: run_params(STOCH, wc.run, wc.case),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=lambda wc: run_minutes(STOCH, wc.run),
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_method.py"


rule stochastic_tables:
    input:
        rows=run_files(STOCH, "rows", STOCH_CASES, STOCH_SAA_CASES, SEEDS),
    output:
        table="results/tables/stochastic.csv",
        summary_csv="results/tables/stochastic_summary.csv",
        summary_md="results/tables/stochastic_summary.md",
        summary_tex="results/tables/stochastic_summary.tex",
    log:
        "results/logs/stochastic_tables/stochastic_tables.log",
    benchmark:
        "results/benchmarks/stochastic_tables/stochastic_tables.tsv"
    params:
        reference="mpc",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_tables.py"


# --- dispersion sweep: the same methods on the sweep's cases under other demand models ---


rule stochastic_sweep_scenarios:
    input:
        instance="results/instances/{case}.json",
    output:
        "results/scenarios/sweep/{demand}/{case}.csv",
    log:
        "results/logs/stochastic_sweep_scenarios/{demand}/{case}.log",
    benchmark:
        "results/benchmarks/stochastic_sweep_scenarios/{demand}/{case}.tsv"
    params:
        case="{case}",
        demand=lambda wc: SWEEP_DEMANDS[wc.demand],
        days=STOCH["sweep"]["test_days"],
        seed=STOCH["seed"],
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_scenarios.py"


rule stochastic_sweep_method:
    input:
        instance="results/instances/{case}.json",
        scenarios="results/scenarios/sweep/{demand}/{case}.csv",
        opt_plan="results/plans/opt/{case}.csv",
    output:
        plan="results/stochastic/sweep/{demand}/plans/{run}/{case}.csv",
        rows="results/stochastic/sweep/{demand}/rows/{run}/{case}.csv",
    wildcard_constraints:
        run=RUN_PATTERN,
        demand=r"[a-z0-9_.]+",
    log:
        "results/logs/stochastic_sweep_method/{demand}/{run}/{case}.log",
    benchmark:
        "results/benchmarks/stochastic_sweep_method/{demand}/{run}/{case}.tsv"
    params:
        run=lambda wc: run_params(STOCH, wc.run, wc.case, wc.demand),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=lambda wc: run_minutes(STOCH, wc.run, sweep=True),
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_method.py"


rule stochastic_sweep_table:
    input:
        poisson="results/tables/stochastic.csv",
        rows=[
            f
            for d in SWEEP_DEMANDS
            for f in run_files(
                STOCH, "rows", STOCH_SWEEP_CASES, STOCH_SAA_CASES, SEEDS, f"results/stochastic/sweep/{d}"
            )
        ],
    output:
        table="results/tables/stochastic_sweep.csv",
    log:
        "results/logs/stochastic_sweep_table/stochastic_sweep_table.log",
    benchmark:
        "results/benchmarks/stochastic_sweep_table/stochastic_sweep_table.tsv"
    params:
        cases=STOCH_SWEEP_CASES,
        demands=list(SWEEP_DEMANDS),
        reference="mpc",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_sweep_table.py"


rule stochastic_figures:
    input:
        table="results/tables/stochastic.csv",
        sweep="results/tables/stochastic_sweep.csv",
    output:
        png=expand("results/figures/{name}.png", name=STOCH_FIGURES),
        pdf=expand("results/figures/{name}.pdf", name=STOCH_FIGURES),
    log:
        "results/logs/stochastic_figures/stochastic_figures.log",
    benchmark:
        "results/benchmarks/stochastic_figures/stochastic_figures.tsv"
    params:
        names=STOCH_FIGURES,
        dpi=config["report"]["dpi"],
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_figures.py"
