# rules: report stage - the study's tables and figures, side by side with its
# published numbers, tagged for `snakemake --report report.html`.
# Library: src/deepdispatch/report/. Captions: workflow/report/*.rst (Jinja: they quote the
# config that produced each result). Methods and cases come from the configuration via
# common.smk, so a grid without sa_dqn (or with one case) simply has fewer tables.


from deepdispatch.agents.profiles import HYPER_CLASSES


report: "../report/workflow.rst"


include: "helpers/report.smk"


RESULT_TABLE_OUTPUTS = {}
for _m in METHODS_RUN:
    RESULT_TABLE_OUTPUTS.update(
        tagged_table(f"profit_{_m}", "profit_table", "2 Tables of the study", "Operating profit")
    )
for _m in GAP_METHODS:
    RESULT_TABLE_OUTPUTS.update(
        tagged_table(f"gap_{_m}", "gap_table", "2 Tables of the study", "Optimality gap")
    )
# The study's gap | its recipe run here | our profile, for each trained method run both ways.
RECIPE_METHODS = [m for m in HYPER_CLASSES if m in GAP_METHODS and f"{m}_paper" in GAP_METHODS]
for _m in RECIPE_METHODS:
    RESULT_TABLE_OUTPUTS.update(
        tagged_table(f"gap_recipes_{_m}", "gap_recipes_table", "2 Tables of the study", "Optimality gap")
    )
RESULT_TABLE_OUTPUTS.update(
    tagged_table("m3_n5_methods", "m3_n5_table", "2 Tables of the study", "SA-DQN vs MA-DQN vs OPT")
)
RESULT_TABLE_OUTPUTS.update(
    tagged_table("compute_cost", "compute_cost_table", "2 Tables of the study", "Computational cost")
)
RESULT_TABLE_OUTPUTS.update(
    tagged_table("gap_summary", "gap_summary_table", "4 Beyond the study", "Gap summary", ("md", "tex", "html"))
)
RESULT_TABLE_OUTPUTS.update(
    tagged_table("replay_check", "replay_check_table", "5 Checks", None, ("md", "tex", "html"))
)


rule report_tables:
    input:
        stats="results/tables/run_stats.csv",
        gaps="results/tables/gaps.csv",
        summary="results/tables/gap_summary.csv",
        replay="results/tables/replay_check.csv",
        study=STUDY_FILES,
    output:
        **RESULT_TABLE_OUTPUTS,
    log:
        "results/logs/report_tables/report_tables.log",
    benchmark:
        "results/benchmarks/report_tables/report_tables.tsv"
    params:
        methods=METHODS_RUN,
        recipe_methods=RECIPE_METHODS,
        code=code_param(SCRIPTS / "report_tables.py"),
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_tables.py"


rule report_action_space:
    input:
        study=STUDY_FILES,
    output:
        **tagged_table("action_space", "action_space_table", "2 Tables of the study", "Method"),
    log:
        "results/logs/report_action_space/report_action_space.log",
    benchmark:
        "results/benchmarks/report_action_space/report_action_space.tsv"
    params:
        M=2,
        N=2,
        code=code_param(SCRIPTS / "report_action_space.py"),
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_action_space.py"


rule report_hyperparameters:
    input:
        hyper=[p for _, p in train_runs(TRAINED)],
        study=STUDY_FILES,
    output:
        **tagged_table("hyperparameters", "hyperparameters_table", "2 Tables of the study", "Method"),
    log:
        "results/logs/report_hyperparameters/report_hyperparameters.log",
    benchmark:
        "results/benchmarks/report_hyperparameters/report_hyperparameters.tsv"
    params:
        methods=[m for m, _ in train_runs(TRAINED)],
        code=code_param(SCRIPTS / "report_hyperparameters.py"),
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_hyperparameters.py"


rule report_training_curve:
    input:
        unpack(_curve_inputs),
    output:
        png=report(
            f"{FIGURES}/training_curve_{REPORT_CASE}.png",
            caption=caption("training_curve"),
            category="3 Figures of the study",
            subcategory="Worked case",
        ),
        pdf=f"{FIGURES}/training_curve_{REPORT_CASE}.pdf",
    log:
        "results/logs/report_training_curve/report_training_curve.log",
    benchmark:
        "results/benchmarks/report_training_curve/report_training_curve.tsv"
    params:
        case=REPORT_CASE,
        seeds=SEEDS,
        window=REPORT["curve_window"],
        dpi=REPORT_DPI,
        code=code_param(SCRIPTS / "report_training_curve.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_training_curve.py"


rule report_worked_case:
    input:
        instance=f"results/instances/{REPORT_CASE}.json",
        plan=first_run("plans", REPORT_METHOD, REPORT_CASE),
        opt_plan=first_run("plans", "opt", REPORT_CASE),
    output:
        dispatch_png=report(
            f"{FIGURES}/dispatch_{REPORT_CASE}.png",
            caption=caption("dispatch"),
            category="3 Figures of the study",
            subcategory="Worked case",
        ),
        dispatch_pdf=f"{FIGURES}/dispatch_{REPORT_CASE}.pdf",
        passengers_png=report(
            f"{FIGURES}/passengers_{REPORT_CASE}.png",
            caption=caption("passengers"),
            category="3 Figures of the study",
            subcategory="Worked case",
        ),
        passengers_pdf=f"{FIGURES}/passengers_{REPORT_CASE}.pdf",
        financial_png=report(
            f"{FIGURES}/financial_{REPORT_CASE}.png",
            caption=caption("financial"),
            category="3 Figures of the study",
            subcategory="Worked case",
        ),
        financial_pdf=f"{FIGURES}/financial_{REPORT_CASE}.pdf",
    log:
        "results/logs/report_worked_case/report_worked_case.log",
    benchmark:
        "results/benchmarks/report_worked_case/report_worked_case.tsv"
    params:
        case=REPORT_CASE,
        method=REPORT_METHOD,
        seed=SEEDS[0],
        dpi=REPORT_DPI,
        code=code_param(SCRIPTS / "report_worked_case.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_worked_case.py"


rule report_gap_heatmap:
    input:
        gaps="results/tables/gaps.csv",
        study=STUDY_FILES,
    output:
        png=report(
            "results/figures/gap_heatmap_{method}.png",
            caption=caption("gap_heatmap"),
            category="4 Beyond the study",
            subcategory="Optimality gap heat maps",
        ),
        pdf="results/figures/gap_heatmap_{method}.pdf",
    log:
        "results/logs/report_gap_heatmap/{method}.log",
    benchmark:
        "results/benchmarks/report_gap_heatmap/{method}.tsv"
    params:
        dpi=REPORT_DPI,
        code=code_param(SCRIPTS / "report_gap_heatmap.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_gap_heatmap.py"


rule report_overview_figures:
    input:
        stats="results/tables/run_stats.csv",
        study=STUDY_FILES,
    output:
        profit_png=report(
            f"{FIGURES}/profit_vs_n.png",
            caption=caption("profit_vs_n"),
            category="4 Beyond the study",
            subcategory="Profit and cost",
        ),
        profit_pdf=f"{FIGURES}/profit_vs_n.pdf",
        cost_png=report(
            f"{FIGURES}/compute_cost.png",
            caption=caption("compute_cost"),
            category="4 Beyond the study",
            subcategory="Profit and cost",
        ),
        cost_pdf=f"{FIGURES}/compute_cost.pdf",
    log:
        "results/logs/report_overview_figures/report_overview_figures.log",
    benchmark:
        "results/benchmarks/report_overview_figures/report_overview_figures.tsv"
    params:
        dpi=REPORT_DPI,
        code=code_param(SCRIPTS / "report_overview_figures.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_overview_figures.py"


# The inputs stage's figures (results/figures/{name}.png), copied so that they can carry
# this stage's report() flag and caption without editing the inputs rules.
rule report_input_figure:
    input:
        "results/figures/{name}.png",
    output:
        report(
            "results/report/inputs/{name}.png",
            caption=caption("input_figure"),
            category="1 Inputs",
        ),
    log:
        "results/logs/report_input_figure/{name}.log",
    wildcard_constraints:
        name="|".join(INPUT_FIGURE_NAMES),
    threads: 1
    resources:
        mem_mb=200,
        runtime=2,
    conda:
        "../envs/deepdispatch.yaml"
    shell:
        "cp {input} {output} 2> {log}"


rule report_notes:
    input:
        profit="results/tables/profit.csv",
        hyper=[p for _, p in train_runs(TRAINED)],
        inputs_metadata=INPUTS_METADATA,
        study=STUDY_FILES,
    output:
        rst="results/report/reproduction_notes.rst",
        html=report(
            "results/report/reproduction_notes.html",
            caption=caption("reproduction_notes"),
            category="0 Reproduction notes",
        ),
    log:
        "results/logs/report_notes/report_notes.log",
    benchmark:
        "results/benchmarks/report_notes/report_notes.tsv"
    params:
        config=config,
        hyper_methods=[m for m, _ in train_runs(TRAINED)],
        code=code_param(SCRIPTS / "report_notes.py"),
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_notes.py"


rule readme_status:
    input:
        profit="results/tables/profit.csv",
        summary="results/tables/gap_summary.csv",
        replay="results/tables/replay_check.csv",
    output:
        "results/tables/readme_status.md",
    log:
        "results/logs/readme_status/readme_status.log",
    params:
        run_name=config["run"]["name"],
        code=code_param(SCRIPTS / "report_readme_status.py"),
    threads: 1
    resources:
        mem_mb=500,
        runtime=2,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_readme_status.py"


rule report:
    input:
        rules.report_tables.output,
        rules.report_action_space.output,
        rules.report_hyperparameters.output,
        rules.report_training_curve.output,
        rules.report_worked_case.output,
        expand("results/figures/gap_heatmap_{method}.{ext}", method=GAP_METHODS, ext=["png", "pdf"]),
        rules.report_overview_figures.output,
        expand("results/report/inputs/{name}.png", name=INPUT_FIGURE_NAMES),
        rules.report_notes.output,
        "results/tables/readme_status.md",
