# rules: evaluate stage - profit rows -> profit table, gaps, plan replay check.
# Library: src/deepdispatch/evaluate.py. Inputs come from common.smk's all_paths, so only
# the configured methods and cases are read (sa_dqn only where configured).


include: "helpers/evaluate.smk"



rule profit_table:
    input:
        rows=all_paths("rows"),
    output:
        "results/tables/profit.csv",
    log:
        "results/logs/profit_table/profit_table.log",
    benchmark:
        "results/benchmarks/profit_table/profit_table.tsv"
    params:
        code=code_param(SCRIPTS / "report_profit_table.py"),
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_profit_table.py"


rule gaps:
    input:
        profit="results/tables/profit.csv",
        study=STUDY_FILES,
    output:
        stats="results/tables/run_stats.csv",
        gaps="results/tables/gaps.csv",
        summary="results/tables/gap_summary.csv",
    log:
        "results/logs/gaps/gaps.log",
    benchmark:
        "results/benchmarks/gaps/gaps.tsv"
    params:
        code=code_param(SCRIPTS / "report_gaps.py"),
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_gaps.py"


rule replay_check:
    input:
        plans=all_paths("plans"),
        rows=all_paths("rows"),
        instances=expand("results/instances/{case}.json", case=CASE_IDS),
    output:
        "results/tables/replay_check.csv",
    log:
        "results/logs/replay_check/replay_check.log",
    benchmark:
        "results/benchmarks/replay_check/replay_check.tsv"
    params:
        runs=replay_runs(),
        code=code_param(SCRIPTS / "report_replay_check.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_replay_check.py"


rule evaluate:
    input:
        "results/tables/profit.csv",
        rules.gaps.output,
        "results/tables/replay_check.csv",
