# Shared helpers of the workflow: config validation, the case grid, path builders.
# Scripts never read the global config; rules hand them what they need in params:.

import math
from pathlib import Path

from deepdispatch.config import cases, parse_case, validate_config

validate_config(config, source="workflow config")

# Shipped inputs (curated tables with their sources) live beside the Snakefile, so the
# workflow can run with --directory elsewhere.
RESOURCES = Path(workflow.basedir) / "resources"

CASES = cases(config)
CASE_IDS = [c.id for c in CASES]
SEEDS = list(config["run"]["seeds"])

# Methods whose runs depend on a seed get a seed{seed}/ level in their paths.
SEEDED_METHODS = {"random", "ma_dqn", "sa_dqn"}


wildcard_constraints:
    case=r"M\d+_N\d+_[A-Z]+",
    method=r"[a-z_]+",
    seed=r"\d+",


def pads_for(n):
    """Pads per vertiport for a fleet of n (SPEC section 1; config may override)."""
    p = config["network"]["pads"]
    return math.ceil(n / 2) if p is None else int(p)


def case_methods(case_id):
    """Methods evaluated on one case, as configured."""
    methods = ["opt"] + list(config["baselines"]["methods"])
    for m in config["train"]["methods"]:
        if m == "sa_dqn" and case_id not in config["train"]["sa_dqn_cases"]:
            continue
        methods.append(m)
    return methods


def run_paths(kind, method, case_id):
    """Paths of one method on one case (kind: 'plans' or 'rows'), one per seed."""
    if method in SEEDED_METHODS:
        return [f"results/{kind}/{method}/seed{s}/{case_id}.csv" for s in SEEDS]
    return [f"results/{kind}/{method}/{case_id}.csv"]


def all_paths(kind, methods=None):
    out = []
    for c in CASE_IDS:
        for m in case_methods(c):
            if methods is None or m in methods:
                out += run_paths(kind, m, c)
    return out
