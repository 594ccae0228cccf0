# Helpers of the recipe-ablation stage (workflow/rules/recipe_ablation.smk): its variants'
# hyperparameters, its runs, and the files of every run.

from dataclasses import asdict

from deepdispatch.agents.ablation import variant_table

ABLATION = config["recipe_ablation"]
ABLATION_HYPER = variant_table(config["train"], ABLATION["variants"])
ABLATION_DIR = "results/recipe_ablation"


def _ablation_case(case, regime):
    """The case wildcard of a grid case in a regime (the study regime's folder prefixed)."""
    return case if regime == "default" else f"{REGIME}/{case}"


ABLATION_RUNS = [
    (v, r, c, s)
    for v in ABLATION_HYPER
    for r in ABLATION["regimes"]
    for c in ABLATION["cases"]
    for s in ABLATION["seeds"]
]


def ablation_run_files(name):
    """One file of every run of the ablation, in the order of ABLATION_RUNS."""
    return [f"{ABLATION_DIR}/{v}/seed{s}/{_ablation_case(c, r)}/{name}"
            for v, r, c, s in ABLATION_RUNS]
