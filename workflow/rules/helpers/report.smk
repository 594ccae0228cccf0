# Helpers of the report stage (workflow/rules/report.smk): its folders and settings, the
# methods and runs it reads, and the files of each table and figure it declares.

from pathlib import Path

REPORT = config["report"]
REPORT_DPI = REPORT["dpi"]
TABLES = "results/tables"
FIGURES = "results/figures"
CAPTIONS = Path(workflow.basedir) / "workflow/report"
# Run metadata of the inputs stage (data sources used, tariff values and which are missing,
# its own deviations). An explicit input of the notes as soon as a rule produces it; until
# then the notes say that the inputs stage wrote no metadata.
INPUTS_METADATA = "results/inputs/metadata.json"
INPUT_FIGURE_NAMES = ["network_map", "demand_by_route", "electricity_price"]
TRAINED = [m for m in config["train"]["methods"]]

# Methods that run on at least one configured case, in study order.
METHODS_RUN = list(dict.fromkeys(m for c in CASE_IDS for m in case_methods(c)))
GAP_METHODS = [m for m in METHODS_RUN if m != "opt"]
# The worked case of the study's Figures 8-11, or the first configured case.
REPORT_CASE = REPORT["case"] if REPORT["case"] in CASE_IDS else CASE_IDS[0]
REPORT_METHOD = REPORT["method"] if REPORT["method"] in case_methods(REPORT_CASE) else "opt"
CURVE_METHOD = "ma_dqn" if "ma_dqn" in case_methods(REPORT_CASE) else None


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
