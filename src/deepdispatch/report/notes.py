"""The reproduction-notes page: every deviation from the study, from config and run metadata.

Sources, all produced by the pipeline (never typed here):

- the configuration (as the report rule hands it over), compared key by key with the
  study's setup in ``resources/study/study.yaml`` (``setup``);
- each agent's ``hyperparameters.json`` (RL library, reward, every hyperparameter as
  used), compared with the study's recipe: the study's published hyperparameters
  (``hyperparameters`` and ``setup.reward`` in ``study.yaml``) and, where it publishes
  none, the values this project chose for it (profile ``paper`` of
  :mod:`deepdispatch.agents.profiles`);
- the inputs stage's metadata file (data sources, tariff values and which are missing,
  the stage's own list of deviations);
- the profit rows (solver name, status, bound and gap of the optimiser; run status).

The page is reStructuredText, rendered from the template ``reproduction_notes.rst.j2``
(:func:`deepdispatch.report.rst.render`), which holds its wording; the functions here
compute each section's values. The settings that differ from the study, the data sources
and the tariffs are ``list-table`` tables with one row per setting, input or tariff;
it is converted to a self-contained HTML page with docutils
(:func:`deepdispatch.report.rst.rst_to_html`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import pandas as pd

from deepdispatch import registry
from deepdispatch.agents.profiles import HYPER_CLASSES, PROFILES
from deepdispatch.evaluate import StudyFigures
from deepdispatch.report import rst
from deepdispatch.report.setup_tables import HYPERPARAMETER_ROWS
from deepdispatch.results import study_method

__all__ = ["reproduction_notes", "find_missing"]

TEMPLATE = "reproduction_notes.rst.j2"  # of deepdispatch/report/templates: the page's wording

OK_STATUSES = {"ok", "optimal"}

# The study's inputs (keys of ``setup.data_sources`` in study.yaml) and the names under
# which the inputs stage records the input it built in their place (``data_sources`` of
# results/inputs/metadata.json; the electricity price is its ``tariffs``).
STUDY_INPUTS = {
    "commute_flows": "commute flows",
    "departure_times": "departure curves",
    "mode_choice": "mode choice coefficients",
    "electricity": "electricity price",
}
ELECTRICITY = STUDY_INPUTS["electricity"]
# Keys of the inputs metadata that the tables show (``missing`` restates the tariffs'
# status, ``suppliers_with_price_per_step`` the electricity price's deviation,
# ``extrapolations`` are among the deviations, ``network`` names the file's network); any
# other key is listed by its path.
RENDERED_METADATA = {"data_sources", "tariffs", "missing", "suppliers_with_price_per_step",
                     "deviations", "extrapolations", "network"}

# hyperparameters.json key -> key of the study's published table (study.yaml
# ``hyperparameters``), from the report's hyperparameter table. The study's exploration
# row ("linear annealed") gives the schedule's shape, not the fraction of training it
# lasts, so ``exploration_fraction`` counts as not published.
PUBLISHED_HYPERPARAMETERS = {
    k: study_key for _, study_key, keys in HYPERPARAMETER_ROWS
    if study_key != "exploration" for k in keys
}


def _value_text(v: Any) -> str:
    """A recorded value as the notes' text shows it: true/false, a float with ``%g``, a
    list or tuple as its items joined by ``, ``, None as null."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list | tuple):
        return ", ".join(_value_text(x) for x in v)
    if v is None:
        return "null"
    return str(v)


def _diff(study: Any, ours: Any, key: str, out: list[tuple[str, Any, Any]]) -> None:
    if isinstance(study, dict) and isinstance(ours, dict):
        for k, v in study.items():
            _diff(v, ours.get(k, "<not set>"), f"{key}.{k}" if key else k, out)
        return
    if not _same(study, ours):
        out.append((key, study, ours))


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    if isinstance(a, int | float) and isinstance(b, int | float):
        return abs(float(a) - float(b)) < 1e-12
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def find_missing(obj: Any, path: str = "") -> list[str]:
    """Paths of values that are None, or listed under a key named ``missing``.

    An item listed under ``missing`` has the path of the dict holding it, or ``missing`` at
    the top; a ``status`` string that says "missing" or "not found" is listed too.

    Parameters
    ----------
    obj : Any
        Nested dicts and lists (a config section, the inputs stage's metadata).
    path : str, default ""
        The dotted path of ``obj`` itself ("" at the top).

    Returns
    -------
    list[str]
        One ``"path: state"`` per missing value (``no value`` for a None).
    """
    out: list[str] = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            p = f"{path}.{k}" if path else str(k)
            if k == "status" and isinstance(v, str) and ("missing" in v or "not found" in v):
                out.append(f"{p}: {v}")
            elif k == "missing" and v:
                items = v if isinstance(v, list) else [v]
                out += [f"{path or k}: {_value_text(x)}" for x in items]
            else:
                out += find_missing(v, p)
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += find_missing(v, f"{path}[{i}]")
    elif obj is None:
        out.append(f"{path}: no value")
    return out


def _hyperparameter_deviations(
    hyperparameters: dict[str, list[dict[str, Any]]], study: StudyFigures
) -> list[tuple[str, str, str]]:
    """(``method.key``, study, here) for every hyperparameter of every trained method
    whose value as used (in any run) differs from the study's recipe."""
    published = study.meta.get("hyperparameters", {}) or {}
    setup = study.meta.get("setup", {})
    out = []
    for method, runs in hyperparameters.items():
        algo = study_method(method)
        if algo not in HYPER_CLASSES:
            continue
        recipe = dataclasses.asdict(PROFILES["paper"][algo])
        pub = published.get(algo, {})
        for f in dataclasses.fields(HYPER_CLASSES[algo]):
            values = [r[f.name] for r in runs if f.name in r]
            if not values or all(_same(v, recipe[f.name]) for v in values):
                continue
            here = list(dict.fromkeys(_value_text(v) for v in values))
            if f.name == "reward" and setup.get("reward"):
                shown = setup["reward"]
            elif PUBLISHED_HYPERPARAMETERS.get(f.name) in pub:
                shown = _value_text(pub[PUBLISHED_HYPERPARAMETERS[f.name]])
            else:
                shown = f"not published (recipe: {_value_text(recipe[f.name])})"
            out.append((f"{method}.{f.name}", shown,
                        here[0] if len(here) == 1 else "varies: " + "; ".join(here)))
    return out


def _source_rows(study_sources: dict[str, Any], meta: dict[str, Any]) -> list[list[str]]:
    """One row per input: input | the study's source | this run's source | note."""
    run_sources = dict(meta.get("data_sources") or {})
    tariffs = meta.get("tariffs") or {}
    if tariffs:
        with_prices = [t for t in tariffs.values()
                       if isinstance(t, dict) and t.get("prices_present")]
        run_sources.setdefault(ELECTRICITY, {"used": [
            f"tariff sheets of {len(tariffs)} supplier(s), {len(with_prices)} with prices "
            "(see Tariffs)"]})
    devs = meta.get("deviations") or []
    devs = devs if isinstance(devs, list) else [devs]
    notes: dict[str, list[str]] = {}
    for d in map(str, devs):
        name = next((n for n in run_sources if d.startswith(f"{n}: ")), None)
        notes.setdefault(name or "", []).append(d[len(name) + 2:] if name else d)
    names = [STUDY_INPUTS.get(k, k.replace("_", " ")) for k in study_sources]
    names += [n for n in run_sources if n not in names]
    study_of = {STUDY_INPUTS.get(k, k.replace("_", " ")): v for k, v in study_sources.items()}
    rows = []
    for name in names:
        rec = run_sources.get(name)
        note = list(notes.get(name, []))
        if isinstance(rec, dict):
            used = rec.get("used")
            here = ("; ".join(map(str, used)) if isinstance(used, list)
                    else _value_text(used) if used else "not recorded")
            if not note and rec.get("message"):
                note.append(str(rec["message"]))
            note = [n for n in note if n != here]  # already in the source column
            if rec.get("requested"):
                note.insert(0, f"requested {rec['requested']}")
        else:
            here = "not recorded" if rec is None else _value_text(rec)
        rows.append([rst.cell(name), rst.cell(study_of.get(name, "not listed by the study")),
                     rst.cell(here), rst.cell("; ".join(note))])
    for d in notes.get("", []):
        rows.append([rst.cell("(other)"), "", "", rst.cell(d)])
    return rows


def _flat(obj: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """(dotted path, value) of every leaf; lists of scalars are one leaf."""
    if isinstance(obj, dict):
        return [kv for k, v in obj.items()
                for kv in _flat(v, f"{prefix}.{k}" if prefix else str(k))]
    if isinstance(obj, list | tuple) and any(isinstance(v, dict | list | tuple) for v in obj):
        return [kv for i, v in enumerate(obj) for kv in _flat(v, f"{prefix}[{i}]")]
    return [(prefix, obj)]


def reproduction_notes(
    config: dict[str, Any],
    profit: pd.DataFrame,
    hyperparameters: dict[str, list[dict[str, Any]]],
    inputs_metadata: dict[str, Any] | None,
    study: StudyFigures,
) -> str:
    """The notes page as reStructuredText (see the module docstring for the sources).

    Parameters
    ----------
    config : dict[str, Any]
        The configuration, as the report rule hands it over.
    profit : pandas.DataFrame
        The profit rows (results/tables/profit.csv).
    hyperparameters : dict[str, list[dict[str, Any]]]
        Trained method -> the ``hyperparameters.json`` dicts of its runs.
    inputs_metadata : dict[str, Any] or None
        The inputs stage's metadata file; None: not recorded.
    study : StudyFigures
        The study's figures (setup, hyperparameters, citation).

    Returns
    -------
    str
        The page, rendered from ``reproduction_notes.rst.j2``.
    """
    setup = study.meta.get("setup", {})
    return rst.render(
        TEMPLATE,
        heading=_heading(config, study),
        settings=_settings(config, hyperparameters, study),
        sources=_data_sources(setup.get("data_sources", {}), inputs_metadata),
        missing=_missing_values(config, inputs_metadata or {}),
        optimiser=_optimiser(setup, profit),
        agents=_agents(setup, hyperparameters),
        unfinished=_unfinished_runs(profit),
    )


def _heading(config: dict[str, Any], study: StudyFigures) -> dict[str, str]:
    """The run's name, the study's citation, the grid and the seeds."""
    grid = config.get("grid", {})
    run = config.get("run", {})
    return {
        "run_name": run.get("name", "?"),
        "citation": rst.escape(study.citation),
        **{k: rst.escape(_value_text(grid.get(k))) for k in ("M", "N", "blocks")},
        "seeds": rst.escape(_value_text(run.get("seeds"))),
    }


def _settings(
    config: dict[str, Any], hyperparameters: dict[str, list[dict[str, Any]]], study: StudyFigures
) -> dict[str, list]:
    """The settings section: the rows (setting | study | here) of the configured values and
    hyperparameters that differ from the study's, the runs read, and the methods configured
    beyond or short of the study's."""
    setup = study.meta.get("setup", {})
    rows = _config_deviations(config, setup) + _hyperparameter_deviations(hyperparameters, study)
    methods = ["opt", *config.get("baselines", {}).get("methods", []),
               *config.get("train", {}).get("methods", [])]
    return {
        "rows": [[rst.literal(k), rst.cell(s), rst.cell(o)] for k, s, o in rows],
        "runs": [f"{rst.escape(m)} {len(r)}" for m, r in hyperparameters.items()],
        "extra_baselines": [m for m in methods if m in registry.names(family="baseline")],
        "unconfigured": [m for m in registry.names("grid", in_study=True) if m not in methods],
    }


def _config_deviations(config: dict[str, Any], setup: dict[str, Any]) -> list[tuple[str, str, str]]:
    """(key, study, here) for every configured value that differs from the study's setup."""
    diffs: list[tuple[str, Any, Any]] = []
    for section in ("aircraft", "economics", "episode", "grid", "network"):
        if section in setup:
            _diff(setup[section], config.get(section, {}), section, diffs)
    train = config.get("train", {})
    sa_cases = train.get("sa_dqn_cases")
    if ("sa_dqn" in train.get("methods", []) and "sa_dqn_cases" in setup
            and sa_cases != setup["sa_dqn_cases"]):
        diffs.append(("train.sa_dqn_cases", setup["sa_dqn_cases"], sa_cases))
    return [(k, _value_text(s), _value_text(o)) for k, s, o in diffs]


def _data_sources(study_sources: dict[str, Any], meta: dict[str, Any] | None) -> dict[str, Any]:
    """The data-sources section: with the inputs stage's metadata, its rows (input | the
    study's source | this run's source | note), the tariffs' rows (None without tariffs) and
    the metadata's other values; without, the study's sources (input | the study's source)."""
    if not meta:
        return {"recorded": False, "study": [[rst.cell(STUDY_INPUTS.get(k, k)), rst.cell(v)]
                                             for k, v in study_sources.items()]}
    tariffs = meta.get("tariffs") or {}
    other = _flat({k: v for k, v in meta.items() if k not in RENDERED_METADATA})
    return {
        "recorded": True,
        "rows": _source_rows(study_sources, meta),
        "tariffs": _tariff_rows(tariffs) if tariffs else None,
        "other": [(rst.literal(k), rst.cell(_value_text(v))) for k, v in other],
    }


def _tariff_rows(tariffs: dict[str, Any]) -> list[list[str]]:
    """One row per tariff: tariff | supplier | status | effective date | prices present."""
    return [
        [rst.literal(k), rst.cell(t.get("supplier", "")), rst.cell(_value_text(t.get("status"))),
         rst.cell(_value_text(t.get("effective_date")) if t.get("effective_date")
                  else "not recorded"),
         "yes" if t.get("prices_present") else "no"]
        for k, t in tariffs.items() if isinstance(t, dict)
    ]


def _missing_values(config: dict[str, Any], meta: dict[str, Any]) -> list[list[str]]:
    """One row (value | state) per missing value of the configured prices and the inputs
    stage's metadata."""
    # the metadata's tariffs and missing restate config prices.suppliers: count them once
    found = [f"prices.{m}" for m in find_missing(config.get("prices", {}))]
    found += find_missing({k: v for k, v in meta.items() if k not in ("tariffs", "missing")})
    rows = [m.split(": ", 1) if ": " in m else [m, ""] for m in dict.fromkeys(found)]
    return [[rst.literal(k), rst.cell(v)] for k, v in rows]


def _optimiser(setup: dict[str, Any], profit: pd.DataFrame) -> dict[str, Any]:
    """The optimiser section: the study's solver and, over the profit rows of ``opt``, the
    solvers, the number of cases, the count of each status and the largest MIP gap (None
    where none is reported)."""
    opt = profit[profit["method"] == "opt"] if len(profit) else profit
    out: dict[str, Any] = {"study": rst.escape(setup.get("solver", "?")), "cases": len(opt)}
    if not len(opt):
        return out
    solvers = sorted(set(map(str, opt["solver"].dropna()))) if "solver" in opt.columns else []
    status = opt["status"].astype(str).value_counts().to_dict()
    gap = pd.to_numeric(opt["gap"], errors="coerce") if "gap" in opt.columns else None
    return {
        **out,
        "solvers": [rst.escape(s) for s in solvers],
        "statuses": [f"{rst.escape(k)} {v}" for k, v in status.items()],
        "gap": f"{gap.max():.3g}" if gap is not None and gap.notna().any() else None,
    }


def _run_values(runs: list[dict[str, Any]], keys: tuple[str, ...]) -> list[str]:
    """The distinct values (escaped, in order of appearance) of ``keys`` over the runs."""
    seen: list[str] = []
    for r in runs:
        for k in keys:
            if k in r and _value_text(r[k]) not in seen:
                seen.append(_value_text(r[k]))
    return [rst.escape(v) for v in seen]


def _agents(
    setup: dict[str, Any], hyperparameters: dict[str, list[dict[str, Any]]]
) -> list[dict[str, Any]]:
    """Per trained method: its runs, and the library, reward and training steps of its runs
    beside the study's library and reward."""
    libs = setup.get("rl_library", {})
    return [
        {
            "method": rst.escape(m),
            "runs": len(runs),
            "library": _run_values(runs, ("library", "rl_library")),
            "study_library": rst.escape(libs.get(study_method(m), "?")),
            "reward": _run_values(runs, ("reward",)),
            "study_reward": rst.escape(setup.get("reward", "?")),
            "steps": _run_values(runs, ("total_timesteps", "timesteps")),
        }
        for m, runs in hyperparameters.items()
    ]


def _unfinished_runs(profit: pd.DataFrame) -> list[str] | None:
    """One item per profit row whose status is not ok (None without rows)."""
    if not len(profit):
        return None
    bad = profit[~profit["status"].astype(str).str.lower().isin(OK_STATUSES)]
    return [f"{r.case} {r.method} seed {_value_text(r.seed)}: {rst.escape(r.status)}"
            for r in bad.itertuples()]
