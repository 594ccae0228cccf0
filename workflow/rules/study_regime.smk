# rules: study regime - the demand, route lengths and prices implied by the
# study's published OPT profits, and the study's methods run there too.
# 1. calibrate_study_regime fits the parameters (deepdispatch.inputs.calibrate: the exact
#    optimiser inside a least-squares fit to the study's Table 3) or scores the ones given in
#    study_regime.parameters;
# 2. the instances results/instances/study_regime/{case}.json come from build_instance
#    (inputs.smk: a study-regime case also reads the parameters), and every method's rules
#    (optimize, baselines, train) make their plans and rows under study_regime/ folders;
# 3. the profit table and replay check of the regime, then the two-regime comparison.
# Target: `snakemake --cores 2 study_regime` (not in the default run).


include: "helpers/study_regime.smk"


rule calibrate_study_regime:
    input:
        **REGIME_TABLES,
        study=STUDY_DIR / "profits.csv",
    output:
        parameters=f"results/inputs/{REGIME}/parameters.json",
        residuals=f"results/inputs/{REGIME}/residuals.csv",
        trace=f"results/inputs/{REGIME}/fit_trace.csv",
    log:
        "results/logs/calibrate_study_regime/calibrate_study_regime.log",
    benchmark:
        "results/benchmarks/calibrate_study_regime/calibrate_study_regime.tsv"
    params:
        **REGIME_BUILD_PARAMS,
        study_regime=config["study_regime"],
        time_limit_s=config["optimize"]["time_limit_s"],
        code=code_param(SCRIPTS / "inputs_calibrate.py"),
    # before the regime's training jobs wait on it
    priority: 100
    threads: 2
    resources:
        mem_mb=3000,
        runtime=60,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/inputs_calibrate.py"


use rule profit_table as profit_table_study_regime with:
    input:
        rows=all_paths("rows", regime=REGIME),
    output:
        f"results/tables/{REGIME}/profit.csv",
    log:
        "results/logs/profit_table_study_regime/profit_table_study_regime.log",
    benchmark:
        "results/benchmarks/profit_table_study_regime/profit_table_study_regime.tsv"


use rule replay_check as replay_check_study_regime with:
    input:
        plans=all_paths("plans", regime=REGIME),
        rows=all_paths("rows", regime=REGIME),
        instances=REGIME_INSTANCES,
    output:
        f"results/tables/{REGIME}/replay_check.csv",
    log:
        "results/logs/replay_check_study_regime/replay_check_study_regime.log",
    benchmark:
        "results/benchmarks/replay_check_study_regime/replay_check_study_regime.tsv"
    params:
        runs=replay_runs(REGIME),


rule report_study_regime:
    input:
        # the default run's rows of the compared methods only (not its whole profit table:
        # the target then trains nothing the comparison does not show)
        default_rows=all_paths("rows", methods=set(REGIME_METHODS)),
        regime_profit=f"results/tables/{REGIME}/profit.csv",
        residuals=f"results/inputs/{REGIME}/residuals.csv",
        parameters=f"results/inputs/{REGIME}/parameters.json",
        study=STUDY_FILES,
        # the default inputs, for the most one aircraft can earn (deepdispatch.inputs.bound.aircraft_bound)
        **REGIME_TABLES,
    output:
        gaps_csv=f"{TABLES}/regime_gaps.csv",
        summary=f"{TABLES}/{REGIME}/gap_summary.csv",
        bounds=f"{TABLES}/{REGIME}/aircraft_bound.csv",
        readme=f"{TABLES}/{REGIME}/readme_block.md",
        **{k: v for m in REGIME_GAP_METHODS for k, v in regime_table(f"regime_gap_{m}", "regime_gap_table").items()},
        **regime_table("regime_gap_summary", "regime_gap_summary_table"),
        **regime_table("regime_fit", "regime_fit_table"),
        **regime_table("regime_parameters", "regime_parameters_table"),
        notes=f"{TABLES}/{REGIME}/notes.rst",
        notes_html=report(f"{TABLES}/{REGIME}/notes.html", caption=caption("regime_notes"), category="6 Study regime"),
        profit_png=report(f"{FIGURES}/regime_profit_vs_n.png", caption=caption("regime_profit_vs_n"),
                          category="6 Study regime"),  # fmt: skip
        profit_pdf=f"{FIGURES}/regime_profit_vs_n.pdf",
        fit_png=report(f"{FIGURES}/regime_fit.png", caption=caption("regime_fit"), category="6 Study regime"),
        fit_pdf=f"{FIGURES}/regime_fit.pdf",
    log:
        "results/logs/report_study_regime/report_study_regime.log",
    benchmark:
        "results/benchmarks/report_study_regime/report_study_regime.tsv"
    params:
        **REGIME_BUILD_PARAMS,
        methods=REGIME_GAP_METHODS,
        dpi=REPORT_DPI,
        code=code_param(SCRIPTS / "report_study_regime.py"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/report_study_regime.py"
