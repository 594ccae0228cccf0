# rules: stochastic stage (SPEC section 9) - online dispatch on sampled days.
# A pilot of test days per case -> every method on the same days (hindsight, opt_plan,
# mpc, greedy; mpc_saa, seeded, on its cases; ma_dqn with the pipeline's networks of every
# seed; ma_dqn_stoch, mpc_tuned and ma_dagger, trained here on sampled training days) ->
# the case's test days by
# Stein's two-stage rule (every method's interval within stochastic.precision.halfwidth)
# -> every method on the days after the pilot's -> per-day rows ->
# results/tables/stochastic.csv, the hindsight-bound check, the summary table and the
# figures; the dispersion sweep redoes the methods on the sweep's cases under each of its
# demand models (the trained methods with the same networks); report_stochastic states
# from the summary and the sweep where each method stands (the report's page, category
# "7 Uncertain demand", and the README's block).
# Target: `snakemake --cores 2 stochastic`.
# Library: src/deepdispatch/stochastic/, src/deepdispatch/report/stochastic_stats.py (the
# numbers), src/deepdispatch/report/stochastic_page.py (the page and the README block, from
# src/deepdispatch/report/templates/stochastic_*.j2); scripts:
# workflow/scripts/stochastic_*.py, workflow/scripts/report_stochastic.py.
# Uses CASE_IDS and SEEDS of common.smk (included first by the Snakefile) and caption() of
# helpers/report.smk (included by report.smk, before this file).
#
# A run of a method is `{run}` in the paths: the method, or `{method}/seed{seed}` for a
# seeded one, as in results/plans/.

from deepdispatch.config import parse_case
from deepdispatch.stochastic.paths import (
    PILOT_PREFIX,
    STOCH_TRAIN_DIR,
    policy_files,
    run_files,
    run_minutes,
    run_params,
    stage_cases,
    stoch_train_hyper,
    sweep_cases,
    sweep_demands,
    train_dir,
    trained_run_files,
    training_records,
    with_user_methods,
    run_pattern,
)

STOCH = with_user_methods(config["stochastic"], CUSTOM)  # the stage's methods and the user's
RUN_PATTERN = run_pattern(STOCH)
STOCH_CASES = stage_cases(STOCH, CASE_IDS)
STOCH_SWEEP_CASES = sweep_cases(STOCH, STOCH_CASES)
SWEEP_DEMANDS = sweep_demands(STOCH)  # label -> model; Poisson is the main run's
STOCH_FIGURES = ["stochastic_pct_hindsight", "stochastic_compute", "stochastic_sweep"]
STOCH_CATEGORY = "7 Uncertain demand"  # of the report (captions: workflow/report/stochastic_*.rst)


rule stochastic_scenarios:
    input:
        instance="results/instances/{case}.json",
    output:
        "results/scenarios/pilot/{case}.csv",
    log:
        "results/logs/stochastic_scenarios/{case}.log",
    benchmark:
        "results/benchmarks/stochastic_scenarios/{case}.tsv"
    params:
        case="{case}",
        demand=STOCH["demand"],
        days=STOCH["test_days"],
        seed=STOCH["seed"],
        code=code_param(SCRIPTS / "stochastic_scenarios.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_scenarios.py"


# ma_dqn_stoch's training: the pipeline's MA-DQN profile with the stage's overrides, every
# episode on a fresh training day (never a test day), keep-best on held-out training days
# (deepdispatch.stochastic.trained).
rule stochastic_train:
    input:
        instance="results/instances/{case}.json",
        placement="results/plans/opt/{case}.csv",
    output:
        model=f"{STOCH_TRAIN_DIR}/model.zip",
        qnet=f"{STOCH_TRAIN_DIR}/q_network.npz",
        curve=f"{STOCH_TRAIN_DIR}/curve.csv",
        evals=f"{STOCH_TRAIN_DIR}/evaluations.csv",
        hyper=f"{STOCH_TRAIN_DIR}/hyperparameters.json",
        plan=f"{STOCH_TRAIN_DIR}/plan.csv",
    log:
        "results/logs/stochastic_train/seed{seed}/{case}.log",
    benchmark:
        "results/benchmarks/stochastic_train/seed{seed}/{case}.tsv"
    params:
        case="{case}",
        seed=lambda wc: int(wc.seed),
        profile=config["train"]["profile"],
        hyper=stoch_train_hyper(STOCH, config["train"]),
        demand=STOCH["demand"],
        scenario_seed=STOCH["seed"],
        eval_days=STOCH["ma_dqn_stoch"]["eval_days"],
        max_days=STOCH["precision"]["max_days"],
        code=code_param(SCRIPTS / "stochastic_train.py"),
    priority: lambda wc: parse_case(wc.case).N
    threads: config["train"]["threads"]
    resources:
        mem_mb=3000,
        runtime=20,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_train.py"


# mpc_tuned's training: the scale of the mean forecast that earns most on the seed's training
# days, never a test day (deepdispatch.stochastic.tuned).
rule stochastic_tune:
    input:
        instance="results/instances/{case}.json",
        placement="results/plans/opt/{case}.csv",
    output:
        hyper=f"{train_dir('mpc_tuned')}/hyperparameters.json",
    log:
        "results/logs/stochastic_tune/seed{seed}/{case}.log",
    benchmark:
        "results/benchmarks/stochastic_tune/seed{seed}/{case}.tsv"
    params:
        case="{case}",
        seed=lambda wc: int(wc.seed),
        days=STOCH["mpc_tuned"]["days"],
        scales=STOCH["mpc_tuned"]["scales"],
        demand=STOCH["demand"],
        scenario_seed=STOCH["seed"],
        max_days=STOCH["precision"]["max_days"],
        time_limit_s=STOCH["time_limit_s"],
        code=code_param(SCRIPTS / "stochastic_tune.py"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_tune.py"


# ma_dagger's training: imitation of the hindsight optimum's continuation on the seed's
# training days, DAgger rounds on the states the network reaches (deepdispatch.stochastic.imitation).
rule stochastic_imitate:
    input:
        instance="results/instances/{case}.json",
        placement="results/plans/opt/{case}.csv",
    output:
        qnet=f"{train_dir('ma_dagger')}/q_network.npz",
        hyper=f"{train_dir('ma_dagger')}/hyperparameters.json",
    log:
        "results/logs/stochastic_imitate/seed{seed}/{case}.log",
    benchmark:
        "results/benchmarks/stochastic_imitate/seed{seed}/{case}.tsv"
    params:
        case="{case}",
        seed=lambda wc: int(wc.seed),
        settings={k: v for k, v in STOCH["ma_dagger"].items() if k != "cases"},  # cases: which jobs run
        demand=STOCH["demand"],
        scenario_seed=STOCH["seed"],
        max_days=STOCH["precision"]["max_days"],
        time_limit_s=STOCH["time_limit_s"],
        code=code_param(SCRIPTS / "stochastic_imitate.py"),
    priority: lambda wc: parse_case(wc.case).N
    threads: config["train"]["threads"]
    resources:
        mem_mb=2000,
        runtime=20,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_imitate.py"


# Every method on the pilot's days.
rule stochastic_method:
    input:
        instance="results/instances/{case}.json",
        scenarios="results/scenarios/pilot/{case}.csv",
        opt_plan="results/plans/opt/{case}.csv",
        run=lambda wc: trained_run_files(wc.run, wc.case),
        policy=lambda wc: policy_files(STOCH, wc.run),
    output:
        plan=f"{PILOT_PREFIX}/plans/{{run}}/{{case}}.csv",
        rows=f"{PILOT_PREFIX}/rows/{{run}}/{{case}}.csv",
    wildcard_constraints:
        run=RUN_PATTERN,
    log:
        "results/logs/stochastic_method/{run}/{case}.log",
    benchmark:
        "results/benchmarks/stochastic_method/{run}/{case}.tsv"
    params:
        run=lambda wc: run_params(STOCH, wc.run, wc.case),
        code=code_param(SCRIPTS / "stochastic_method.py"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=lambda wc: run_minutes(STOCH, wc.run),
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_method.py"


# The case's test days from the pilot (deepdispatch.stochastic.precision.stein_days).
rule stochastic_test_days:
    input:
        instance="results/instances/{case}.json",
        pilot="results/scenarios/pilot/{case}.csv",
        rows=lambda wc: run_files(STOCH, "rows", [wc.case], SEEDS, PILOT_PREFIX),
    output:
        days="results/stochastic/days/{case}.json",
        scenarios="results/scenarios/test/{case}.csv",
    log:
        "results/logs/stochastic_test_days/{case}.log",
    benchmark:
        "results/benchmarks/stochastic_test_days/{case}.tsv"
    params:
        case="{case}",
        demand=STOCH["demand"],
        seed=STOCH["seed"],
        halfwidth=STOCH["precision"]["halfwidth"],
        assurance=STOCH["precision"]["assurance"],
        max_days=STOCH["precision"]["max_days"],
        code=code_param(SCRIPTS / "stochastic_test_days.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_test_days.py"


# Every method on all the case's test days: the pilot's, then the days after them.
rule stochastic_extend:
    input:
        instance="results/instances/{case}.json",
        days="results/stochastic/days/{case}.json",
        scenarios="results/scenarios/test/{case}.csv",
        pilot="results/scenarios/pilot/{case}.csv",
        pilot_plan=f"{PILOT_PREFIX}/plans/{{run}}/{{case}}.csv",
        pilot_rows=f"{PILOT_PREFIX}/rows/{{run}}/{{case}}.csv",
        opt_plan="results/plans/opt/{case}.csv",
        run=lambda wc: trained_run_files(wc.run, wc.case),
        policy=lambda wc: policy_files(STOCH, wc.run),
    output:
        plan="results/stochastic/plans/{run}/{case}.csv",
        rows="results/stochastic/rows/{run}/{case}.csv",
    wildcard_constraints:
        run=RUN_PATTERN,
    log:
        "results/logs/stochastic_extend/{run}/{case}.log",
    benchmark:
        "results/benchmarks/stochastic_extend/{run}/{case}.tsv"
    params:
        run=lambda wc: run_params(STOCH, wc.run, wc.case),
        code=code_param(SCRIPTS / "stochastic_extend.py"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=lambda wc: run_minutes(STOCH, wc.run, extend=True),
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_extend.py"


rule stochastic_tables:
    input:
        rows=run_files(STOCH, "rows", STOCH_CASES, SEEDS),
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
        code=code_param(SCRIPTS / "stochastic_tables.py"),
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
        code=code_param(SCRIPTS / "stochastic_scenarios.py"),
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
        run=lambda wc: trained_run_files(wc.run, wc.case),
        policy=lambda wc: policy_files(STOCH, wc.run),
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
        code=code_param(SCRIPTS / "stochastic_method.py"),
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
            for f in run_files(STOCH, "rows", STOCH_SWEEP_CASES, SEEDS, f"results/stochastic/sweep/{d}")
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
        code=code_param(SCRIPTS / "stochastic_sweep_table.py"),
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
        png=[
            report(f"results/figures/{name}.png", caption=caption(name), category=STOCH_CATEGORY)
            for name in STOCH_FIGURES
        ],
        pdf=expand("results/figures/{name}.pdf", name=STOCH_FIGURES),
    log:
        "results/logs/stochastic_figures/stochastic_figures.log",
    benchmark:
        "results/benchmarks/stochastic_figures/stochastic_figures.tsv"
    params:
        names=STOCH_FIGURES,
        dpi=config["report"]["dpi"],
        code=code_param(SCRIPTS / "stochastic_figures.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/stochastic_figures.py"


# The stage's page of the report and the README's block (scripts/update_readme_status.py):
# where each method stands, stated from the summary (and the sweep's regret per demand
# model) by deepdispatch.report.stochastic_page, from deepdispatch.report.stochastic_stats.
STOCH_TRAINING = training_records(STOCH, STOCH_CASES, SEEDS)  # (method, seed, case, record)


rule report_stochastic:
    input:
        summary="results/tables/stochastic_summary.csv",
        table="results/tables/stochastic.csv",
        sweep=["results/tables/stochastic_sweep.csv"] if STOCH_SWEEP_CASES else [],
        training=[r[3] for r in STOCH_TRAINING],
    output:
        notes="results/tables/stochastic_notes.rst",
        notes_html=report(
            "results/tables/stochastic_notes.html",
            caption=caption("stochastic_notes"),
            category=STOCH_CATEGORY,
        ),
        readme="results/tables/stochastic_readme_block.md",
    log:
        "results/logs/report_stochastic/report_stochastic.log",
    benchmark:
        "results/benchmarks/report_stochastic/report_stochastic.tsv"
    params:
        days=STOCH["test_days"],
        demand=STOCH["demand"],
        training=[list(r[:3]) for r in STOCH_TRAINING],  # (method, seed, case) of each training input
        code=code_param(SCRIPTS / "report_stochastic.py"),
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_stochastic.py"
