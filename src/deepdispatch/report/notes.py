"""The reproduction-notes page: every deviation from the study, from config and run metadata.

Sources, all produced by the pipeline (never typed here):

- the configuration (as the report rule hands it over), compared key by key with the
  study's setup in ``resources/study/study.yaml`` (``setup``);
- the inputs stage's metadata file (data sources, tariff values and which are missing,
  the stage's own list of deviations), rendered generically so new keys show up;
- the profit rows (solver name, status, bound and gap of the optimiser; run status);
- each agent's ``hyperparameters.json`` (RL library, reward, training budget).

The page is reStructuredText, converted to a self-contained HTML page with docutils.
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from deepdispatch.evaluate import StudyFigures

__all__ = ["reproduction_notes", "rst_to_html", "find_missing"]

OK_STATUSES = {"ok", "optimal"}


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if v is None:
        return "null"
    return str(v)


def _rst(text: Any) -> str:
    """Escape the characters rst would read as markup inside running text."""
    s = str(text)
    for ch in ("\\", "*", "`", "|", "_"):
        s = s.replace(ch, "\\" + ch)
    return s


def _diff(study: Any, ours: Any, key: str, out: list[tuple[str, Any, Any]]) -> None:
    if isinstance(study, dict) and isinstance(ours, dict):
        for k, v in study.items():
            _diff(v, ours.get(k, "<not set>"), f"{key}.{k}" if key else k, out)
        return
    same = study == ours
    if isinstance(study, int | float) and isinstance(ours, int | float):
        same = abs(float(study) - float(ours)) < 1e-12
    if not same:
        out.append((key, study, ours))


def find_missing(obj: Any, path: str = "") -> list[str]:
    """Paths of values that are None, or listed under a key named ``missing``."""
    out: list[str] = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            p = f"{path}.{k}" if path else str(k)
            if k == "status" and isinstance(v, str) and ("missing" in v or "not found" in v):
                out.append(f"{p}: {v}")
            elif k == "missing" and v:
                items = v if isinstance(v, list) else [v]
                out += [f"{path}: {_fmt(x)}" for x in items]
            else:
                out += find_missing(v, p)
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += find_missing(v, f"{path}[{i}]")
    elif obj is None:
        out.append(f"{path}: no value")
    return out


def _bullets(items: list[str]) -> list[str]:
    return [f"- {x}" for x in items] if items else ["- (none)"]


def _render_metadata(obj: Any, depth: int = 0) -> list[str]:
    pad = "  " * depth
    lines: list[str] = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            if isinstance(v, dict | list) and v and not all(isinstance(x, str | int | float) for x in (v if isinstance(v, list) else [0])):
                lines.append(f"{pad}- **{_rst(k)}**:")
                lines.append("")
                lines += _render_metadata(v, depth + 1)
                lines.append("")
            else:
                lines.append(f"{pad}- **{_rst(k)}**: {_rst(_fmt(v))}")
    elif isinstance(obj, list):
        for v in obj:
            if isinstance(v, dict):
                inner = _render_metadata(v, depth + 1)
                if inner:
                    lines.append(f"{pad}- item:")
                    lines.append("")
                    lines += inner
                    lines.append("")
            else:
                lines.append(f"{pad}- {_rst(_fmt(v))}")
    else:
        lines.append(f"{pad}- {_rst(_fmt(obj))}")
    return lines


def _section(title: str, char: str = "-") -> list[str]:
    return ["", title, char * len(title), ""]


def reproduction_notes(
    config: dict[str, Any],
    profit: pd.DataFrame,
    hyperparameters: dict[str, list[dict[str, Any]]],
    inputs_metadata: dict[str, Any] | None,
    study: StudyFigures,
) -> str:
    """The notes page as reStructuredText (see the module docstring for the sources)."""
    setup = study.meta.get("setup", {})
    name = config.get("run", {}).get("name", "?")
    L = ["Reproduction notes", "==================", ""]
    L.append(
        f"Generated from the configuration ``run.name = {name}`` and the run's own metadata. "
        f"It lists where this reproduction departs from {_rst(study.citation)}."
    )
    grid = config.get("grid", {})
    L.append("")
    L.append(
        f"Grid: M = {_fmt(grid.get('M'))}, N = {_fmt(grid.get('N'))}, blocks = {_fmt(grid.get('blocks'))}; "
        f"seeds = {_fmt(config.get('run', {}).get('seeds'))}."
    )

    # 1. configuration vs the study's setup
    L += _section("Configuration values that differ from the study")
    diffs: list[tuple[str, Any, Any]] = []
    for section in ("aircraft", "economics", "episode", "grid", "network"):
        if section in setup:
            _diff(setup[section], config.get(section, {}), section, diffs)
    sa_cases = config.get("train", {}).get("sa_dqn_cases")
    if "sa_dqn" in config.get("train", {}).get("methods", []) and "sa_dqn_cases" in setup and sa_cases != setup["sa_dqn_cases"]:
        diffs.append(("train.sa_dqn_cases", setup["sa_dqn_cases"], sa_cases))
    L += _bullets([f"``{k}``: study {_rst(_fmt(s))}, here {_rst(_fmt(o))}" for k, s, o in diffs])
    methods = ["opt", *config.get("baselines", {}).get("methods", []), *config.get("train", {}).get("methods", [])]
    extra = [m for m in methods if m in ("greedy", "random")]
    missing = [m for m in ("ma_dqn", "sa_dqn") if m not in methods]
    notes = []
    if extra:
        notes.append(f"Baselines beyond the study: {', '.join(extra)}.")
    if missing:
        notes.append(f"Methods of the study not configured: {', '.join(missing)}.")
    if notes:
        L.append("")
        L += _bullets(notes)

    # 2. data sources
    L += _section("Data sources")
    src = setup.get("data_sources", {})
    if src:
        L.append("The study's inputs:")
        L.append("")
        L += _bullets([f"**{_rst(k)}**: {_rst(v)}" for k, v in src.items()])
        L.append("")
    if inputs_metadata:
        L.append("This run's inputs (from the inputs stage's metadata):")
        L.append("")
        body = {k: v for k, v in inputs_metadata.items() if k != "deviations"}
        L += _render_metadata(body) or ["- (empty)"]
        L.append("")
        devs = inputs_metadata.get("deviations") or []
        L.append("Deviations reported by the inputs stage:")
        L.append("")
        L += _bullets([_rst(d) for d in (devs if isinstance(devs, list) else [devs])])
    else:
        L.append("- The inputs stage wrote no metadata: data sources used are not recorded.")
        body = {}
    L += _section("Missing input values (e.g. tariff values)")
    missing_values = [f"prices.{m}" for m in find_missing(config.get("prices", {}))] + find_missing(body)
    L += _bullets([_rst(m) for m in dict.fromkeys(missing_values)])

    # 3. solver
    L += _section("Optimiser")
    L.append(f"- Study: {_rst(setup.get('solver', '?'))}.")
    opt = profit[profit["method"] == "opt"] if len(profit) else profit
    if len(opt):
        solvers = sorted(set(map(str, opt["solver"].dropna()))) if "solver" in opt.columns else []
        L.append(f"- Here: {_rst(', '.join(solvers) or 'solver not recorded')} on {len(opt)} case(s).")
        status = opt["status"].astype(str).value_counts().to_dict()
        L.append("- Status: " + ", ".join(f"{_rst(k)} {v}" for k, v in status.items()) + ".")
        if "gap" in opt.columns:
            g = pd.to_numeric(opt["gap"], errors="coerce")
            if g.notna().any():
                L.append(f"- Largest relative MIP gap reported: {g.max():.3g}.")
    else:
        L.append("- No optimiser rows.")

    # 4. reinforcement learning
    L += _section("Reinforcement learning")
    libs = setup.get("rl_library", {})
    for m, runs in hyperparameters.items():
        def vals(keys, runs=runs):
            seen = []
            for r in runs:
                for k in keys:
                    if k in r and _fmt(r[k]) not in seen:
                        seen.append(_fmt(r[k]))
            return ", ".join(seen) if seen else "not recorded"

        L.append(
            f"- **{_rst(m)}** ({len(runs)} run(s)): library {_rst(vals(('library', 'rl_library')))} "
            f"(study: {_rst(libs.get(m, '?'))}); reward {_rst(vals(('reward',)))} "
            f"(study: {_rst(setup.get('reward', '?'))}); training steps {_rst(vals(('total_timesteps', 'timesteps')))}."
        )
    if not hyperparameters:
        L.append("- No agents trained in this configuration.")

    # 5. runs that did not finish normally
    L += _section("Runs with a status other than ok")
    if len(profit):
        bad = profit[~profit["status"].astype(str).str.lower().isin(OK_STATUSES)]
        L += _bullets([f"{r.case} {r.method} seed {_fmt(r.seed)}: {_rst(r.status)}" for r in bad.itertuples()])
    else:
        L.append("- (no runs)")
    L.append("")
    L.append("Our demand and price inputs differ from the study's, so absolute profits differ; "
             "optimality gaps and run times are the comparable figures.")
    return "\n".join(L) + "\n"


def rst_to_html(rst: str) -> str:
    """A standalone HTML page from reStructuredText (docutils, embedded stylesheet)."""
    from docutils.core import publish_string

    out = publish_string(
        rst,
        writer="html5",
        settings_overrides={"embed_stylesheet": True, "report_level": 3, "halt_level": 4,
                            "output_encoding": "unicode"},
    )
    return out if isinstance(out, str) else out.decode("utf-8")
