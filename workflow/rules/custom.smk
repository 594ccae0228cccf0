# rules: the user's methods (config custom_methods, docs/extending.md) on the grid and, for
# those whose stages name it, the scale target's cases (M{M}_N{N}_DAY, the same rule).
# Each runs its policy (MODULE:FACTORY, deepdispatch.policy) from the optimiser's initial
# placement (the t=0 `location` of results/plans/opt/{case}.csv), as the baselines do, with
# the case's own requests; its plan is replayed and its row joins profit.csv, the gap tables
# and the replay check like every method's. The module's file is an input, so a change to it
# reruns the method.
# Library: deepdispatch.policy; script: workflow/scripts/custom_method.py

from deepdispatch.policy import policy_source

for _name, _method in CUSTOM.items():
    if "grid" not in _method.stages and "scale" not in _method.stages:
        continue
    _run = f"{_name}/seed{{seed}}" if _method.seeded else _name

    rule:
        name:
            f"custom_{_name}"
        input:
            instance="results/instances/{case}.json",
            placement="results/plans/opt/{case}.csv",
            source=policy_source(_method.policy),
        output:
            plan=f"results/plans/{_run}/{{case}}.csv",
            row=f"results/rows/{_run}/{{case}}.csv",
        log:
            f"results/logs/custom/{_run}/{{case}}.log",
        benchmark:
            f"results/benchmarks/custom/{_run}/{{case}}.tsv"
        params:
            method=_name,
            policy=_method.policy,
            case=bare_case,
            seed=(lambda wc: int(wc.seed)) if _method.seeded else None,
            code=code_param(SCRIPTS / "custom_method.py"),
        threads: 1
        resources:
            mem_mb=1000,
            runtime=10,
        conda:
            "../envs/deepdispatch.yaml"
        script:
            "../scripts/custom_method.py"
