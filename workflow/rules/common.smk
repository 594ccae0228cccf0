# Shared by every stage: config validation, the case grid, the methods and seeds of each
# case and their result paths, and the shipped inputs' folders. Each stage's own helpers
# live beside its rules, in workflow/rules/helpers/<stage>.smk (included by the stage; a
# rule file holds no functions, as `snakemake --lint` asks). Scripts never read the
# global config; rules hand them what they need in params:.

from pathlib import Path

from deepdispatch import registry
from deepdispatch.agents.profiles import trained_method
from deepdispatch.config import cases, scale_cases, validate_config
from deepdispatch.provenance import code_param, workflow_path
from deepdispatch.snakemake_compat import single_reevaluation_timer

validate_config(config, source="workflow config")

# Snakemake's scheduler starts one more 1-s wake-up timer chain per finished job while
# jobs wait (snakemake/snakemake#3804): in a full run its process took ~20% of a core
# from the training jobs. Keep one pending wake-up per scheduler (see the module).
single_reevaluation_timer()

# Shipped inputs (curated tables with their sources) live beside the Snakefile. Run from
# the checkout (the usual way), they are named relative to it, so that a finished run copied
# or moved to another folder has the same inputs and params and plans nothing; run with
# --directory elsewhere, they are named absolutely (the working directory can then move
# while the checkout stays).
RESOURCES = workflow_path(workflow.basedir, "resources")
# Each script's jobs get the param code=code_param(SCRIPTS / "<script>"), a digest of the
# library modules the script imports: a change to one of them reruns the jobs that run it
# and what depends on them, and nothing else (deepdispatch.provenance).
SCRIPTS = Path(workflow.current_basedir).parent / "scripts"  # beside workflow/rules, as script: names them
# The study's published figures (resources/study), read by the evaluate and report stages.
STUDY_DIR = RESOURCES / "study"
STUDY_FILES = [STUDY_DIR / "profits.csv", STUDY_DIR / "gaps.csv", STUDY_DIR / "study.yaml"]

CASES = cases(config)
CASE_IDS = [c.id for c in CASES]
# The scale grid (target scale_instances, not in the default run): M{M}_N{N}_DAY.
SCALE_CASE_IDS = [c.id for c in scale_cases(config)]
SEEDS = list(config["run"]["seeds"])

# The user's methods (config custom_methods, docs/extending.md): name -> registry.Method.
CUSTOM = {name: registry.user_method(name, entry) for name, entry in config["custom_methods"].items()}
# Methods whose runs depend on a seed (deepdispatch.registry, and the user's seeded ones) get a
# seed{seed}/ level in their paths.
SEEDED_METHODS = set(registry.names(seeded=True)) | {n for n, m in CUSTOM.items() if m.seeded}
# Seeds of the study's recipe (*_paper methods); every other seeded method runs SEEDS.
PAPER_SEEDS = list(config["train"]["paper_seeds"])
# Trained methods whose plans are also improved by rollout (method {m}_rollout).
ROLLOUT_METHODS = [m for m in config["train"]["rollout"]["methods"] if m in config["train"]["methods"]]


def method_seeds(method):
    """The seeds a seeded method runs."""
    return PAPER_SEEDS if method.endswith("_paper") else SEEDS


# The study regime's cases (instances implied by the study's published OPT
# profits) are the grid's cases under this folder: results/instances/study_regime/{case}.json,
# results/plans/{method}/[seed{seed}/]study_regime/{case}.csv, ... : the same rules make them.
REGIME = "study_regime"


wildcard_constraints:
    case=r"(study_regime/)?M\d+_N\d+_[A-Z]+",
    method=r"[a-z_]+",
    seed=r"\d+",


def bare_case(wildcards):
    """The grid id of a case wildcard (its study-regime folder, if any, dropped)."""
    return wildcards.case.rsplit("/", 1)[-1]


def case_methods(case_id):
    """Methods evaluated on one case, as configured."""
    methods = ["opt"] + list(config["baselines"]["methods"])
    for m in config["train"]["methods"]:
        if trained_method(m)[0] == "sa_dqn" and case_id not in config["train"]["sa_dqn_cases"]:
            continue
        methods.append(m)
        if m in ROLLOUT_METHODS:
            methods.append(f"{m}_rollout")
    return methods + [n for n, m in CUSTOM.items() if "grid" in m.stages]


def run_paths(kind, method, case_id):
    """Paths of one method on one case (kind: 'plans' or 'rows'), one per seed."""
    if method in SEEDED_METHODS:
        return [f"results/{kind}/{method}/seed{s}/{case_id}.csv" for s in method_seeds(method)]
    return [f"results/{kind}/{method}/{case_id}.csv"]


def all_paths(kind, methods=None, regime=None):
    """Paths of every configured run (kind: 'plans' or 'rows'); regime=REGIME: the study
    regime's runs (its cases, the methods of study_regime.methods)."""
    out = []
    for c in CASE_IDS:
        for m in case_methods(c):
            if regime is not None and m not in config["study_regime"]["methods"]:
                continue
            if methods is None or m in methods:
                out += run_paths(kind, m, c if regime is None else f"{regime}/{c}")
    return out
