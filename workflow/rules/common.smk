# Shared helpers of the workflow: config validation, the case grid, path builders.
# Scripts never read the global config; rules hand them what they need in params:.

import math
from pathlib import Path

from deepdispatch.agents.profiles import trained_method
from deepdispatch.config import cases, parse_case, validate_config
from deepdispatch.snakemake_compat import single_reevaluation_timer

validate_config(config, source="workflow config")

# Snakemake's scheduler starts one more 1-s wake-up timer chain per finished job while
# jobs wait (snakemake/snakemake#3804): in a full run its process took ~20% of a core
# from the training jobs. Keep one pending wake-up per scheduler (see the module).
single_reevaluation_timer()

# Shipped inputs (curated tables with their sources) live beside the Snakefile, so the
# workflow can run with --directory elsewhere.
RESOURCES = Path(workflow.basedir) / "resources"

CASES = cases(config)
CASE_IDS = [c.id for c in CASES]
SEEDS = list(config["run"]["seeds"])

# Methods whose runs depend on a seed get a seed{seed}/ level in their paths.
SEEDED_METHODS = {"random", "ma_dqn", "sa_dqn", "ma_dqn_rollout", "sa_dqn_rollout", "ma_dqn_paper",
                  "sa_dqn_paper"}
# Seeds of the study's recipe (*_paper methods); every other seeded method runs SEEDS.
PAPER_SEEDS = list(config["train"]["paper_seeds"])
# Trained methods whose plans are also improved by rollout (method {m}_rollout).
ROLLOUT_METHODS = [m for m in config["train"]["rollout"]["methods"] if m in config["train"]["methods"]]


def method_seeds(method):
    """The seeds a seeded method runs."""
    return PAPER_SEEDS if method.endswith("_paper") else SEEDS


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
        if trained_method(m)[0] == "sa_dqn" and case_id not in config["train"]["sa_dqn_cases"]:
            continue
        methods.append(m)
        if m in ROLLOUT_METHODS:
            methods.append(f"{m}_rollout")
    return methods


def run_paths(kind, method, case_id):
    """Paths of one method on one case (kind: 'plans' or 'rows'), one per seed."""
    if method in SEEDED_METHODS:
        return [f"results/{kind}/{method}/seed{s}/{case_id}.csv" for s in method_seeds(method)]
    return [f"results/{kind}/{method}/{case_id}.csv"]


def all_paths(kind, methods=None):
    out = []
    for c in CASE_IDS:
        for m in case_methods(c):
            if methods is None or m in methods:
                out += run_paths(kind, m, c)
    return out


# --- helpers of inputs.smk (functions live here, rules in inputs.smk) ---

def _flows_inputs(wildcards):
    out = {"acs": RESOURCES / "acs_2009_2013_county_flows.csv"}
    if config["demand"]["flows"]["source"] == "lodes2019":
        out["lodes"] = DOWNLOADS / "ca_od_main_JT00_2019.csv.gz"
    return out


def _departures_inputs(wildcards):
    out = {"census": RESOURCES / "census2000_time_leaving_home.csv"}
    if config["demand"]["departures"]["source"] == "nhts2017":
        out["nhts"] = DOWNLOADS / "nhts2017_csv.zip"
    return out


def _case_params(wildcards):
    c = parse_case(wildcards.case)
    return {
        "case": wildcards.case,
        "M": c.M,
        "N": c.N,
        "block": c.block,
        "block_start": config["episode"]["blocks"][c.block],
        "steps": config["episode"]["steps"],
        "step_minutes": config["episode"]["step_minutes"],
        "pads": pads_for(c.N),
    }


# --- helpers of evaluate.smk (functions live here, rules in evaluate.smk) ---

def replay_runs():
    """One record per configured run: case, method, seed, plan, row and instance paths."""
    runs = []
    for c in CASE_IDS:
        for m in case_methods(c):
            for plan, row in zip(run_paths("plans", m, c), run_paths("rows", m, c)):
                seed = re.search(r"/seed(\d+)/", plan)
                runs.append(
                    {
                        "case": c,
                        "method": m,
                        "seed": int(seed.group(1)) if seed else None,
                        "plan": plan,
                        "row": row,
                        "instance": f"results/instances/{c}.json",
                    }
                )
    return runs


# --- helpers of report.smk (functions live here, rules in report.smk) ---

def caption(name):
    return str(CAPTIONS / f"{name}.rst")


def table_files(name, formats=("csv", "md", "tex", "html")):
    return {ext: f"{TABLES}/{name}.{ext}" for ext in formats}


def tagged_table(name, cap, category, subcategory=None, formats=("csv", "md", "tex", "html")):
    """Output files of one table; its HTML rendering is the one shown in the report."""
    files = table_files(name, formats)
    out = {}
    for ext, path in files.items():
        key = f"{name}_{ext}"
        if ext == "html":
            out[key] = report(path, caption=caption(cap), category=category, subcategory=subcategory)
        else:
            out[key] = path
    return out


def train_runs(methods):
    """(method, hyperparameters.json) of every configured training run."""
    out = []
    for c in CASE_IDS:
        for m in case_methods(c):
            if m in methods:
                out += [(m, f"results/train/{m}/seed{s}/{c}/hyperparameters.json") for s in method_seeds(m)]
    return out


def first_run(kind, method, case_id):
    return run_paths(kind, method, case_id)[0]


def _curve_inputs(wildcards):
    out = {
        "instance": f"results/instances/{REPORT_CASE}.json",
        "opt_plan": first_run("plans", "opt", REPORT_CASE),
        "study": STUDY_FILES,
    }
    if CURVE_METHOD:
        out["curves"] = [f"results/train/{CURVE_METHOD}/seed{s}/{REPORT_CASE}/curve.csv" for s in SEEDS]
        out["hyper"] = [f"results/train/{CURVE_METHOD}/seed{s}/{REPORT_CASE}/hyperparameters.json" for s in SEEDS]
    return out
