# rules: recipe ablation - the study's recipe (MA-DQN, profile paper) with one unstated
# choice changed at a time (recipe_ablation.variants), on recipe_ablation.cases x seeds, in
# each regime of recipe_ablation.regimes (our instances; the study regime's, whose fit and
# optimum the study_regime rules make). Every run evaluates its greedy plan after every
# episode and reports two networks: the final one (the recipe as published) and the best
# evaluated (keep-best); both plans are replayed by the table's rule.
# Library: deepdispatch.agents.ablation, deepdispatch.report.ablation.
# Target: `snakemake --cores 2 recipe_ablation` (not in the default run).

include: "helpers/recipe_ablation.smk"


rule ablation_train:
    input:
        instance="results/instances/{case}.json",
        placement="results/plans/opt/{case}.csv",
    output:
        qnet=f"{ABLATION_DIR}/{{variant}}/seed{{seed}}/{{case}}/q_network.npz",
        curve=f"{ABLATION_DIR}/{{variant}}/seed{{seed}}/{{case}}/curve.csv",
        evals=f"{ABLATION_DIR}/{{variant}}/seed{{seed}}/{{case}}/evaluations.csv",
        hyper=f"{ABLATION_DIR}/{{variant}}/seed{{seed}}/{{case}}/hyperparameters.json",
        plan=f"{ABLATION_DIR}/{{variant}}/seed{{seed}}/{{case}}/plan.csv",
        final_plan=f"{ABLATION_DIR}/{{variant}}/seed{{seed}}/{{case}}/final_plan.csv",
    log:
        "results/logs/ablation_train/{variant}/seed{seed}/{case}.log",
    benchmark:
        "results/benchmarks/ablation_train/{variant}/seed{seed}/{case}.tsv"
    wildcard_constraints:
        variant="|".join(ABLATION_HYPER),
    params:
        variant=lambda wc: wc.variant,
        seed=lambda wc: int(wc.seed),
        hyper=lambda wc: asdict(ABLATION_HYPER[wc.variant]),
        code=code_param(SCRIPTS / "ablation_train.py"),
    # longest first, as the other training rules (MA runs by fleet size)
    priority: lambda wc: parse_case(bare_case(wc)).N
    threads: 1
    resources:
        mem_mb=3000,
        runtime=60,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/ablation_train.py"


rule ablation_table:
    input:
        hyper=ablation_run_files("hyperparameters.json"),
        plans=ablation_run_files("plan.csv"),
        final_plans=ablation_run_files("final_plan.csv"),
        evaluations=ablation_run_files("evaluations.csv"),
        instances=[f"results/instances/{_ablation_case(c, r)}.json" for _, r, c, _ in ABLATION_RUNS],
        opt_rows=[f"results/rows/opt/{_ablation_case(c, r)}.csv" for _, r, c, _ in ABLATION_RUNS],
        study=STUDY_FILES,
    output:
        rows=f"{TABLES}/recipe_ablation.csv",
        summary=f"{TABLES}/recipe_ablation_summary.csv",
        md=f"{TABLES}/recipe_ablation_summary.md",
        tex=f"{TABLES}/recipe_ablation_summary.tex",
        html=report(f"{TABLES}/recipe_ablation_summary.html",
                    caption=caption("The study's recipe, one unstated choice at a time"),
                    category="7 Recipe ablation"),
        readme=f"{TABLES}/recipe_ablation_readme_block.md",
        progress_runs=f"{TABLES}/recipe_ablation_progress_runs.csv",
        progress=f"{TABLES}/recipe_ablation_progress.csv",
        progress_md=f"{TABLES}/recipe_ablation_progress.md",
    log:
        "results/logs/ablation_table/ablation_table.log",
    benchmark:
        "results/benchmarks/ablation_table/ablation_table.tsv"
    params:
        runs=[{"variant": v, "regime": r, "case": c, "seed": s} for v, r, c, s in ABLATION_RUNS],
        code=code_param(SCRIPTS / "ablation_table.py"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/deepdispatch.yaml"
    script:
        "../scripts/ablation_table.py"


rule recipe_ablation:
    input:
        rules.ablation_table.output,
