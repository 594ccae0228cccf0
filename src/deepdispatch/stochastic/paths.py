"""Paths and per-run settings of the stochastic stage's rules (``workflow/rules/stochastic.smk``).

Pure functions of the config's ``stochastic`` section, so the rule file holds rules only
(``snakemake --lint``) and the logic is tested here. A *run* of a method is its name, or
``{method}/seed{seed}`` for a seeded method (mpc_saa), as in ``results/plans/``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from deepdispatch.stochastic.defaults import SEEDED_METHODS
from deepdispatch.stochastic.scenarios import DemandModel

__all__ = ["RUN_PATTERN", "stage_cases", "saa_cases", "sweep_cases", "sweep_demands", "run_files", "run_params",
           "run_minutes"]

RUN_PATTERN = r"(hindsight|opt_plan|mpc|greedy|mpc_saa/seed\d+)"  # the {run} wildcard


def stage_cases(stoch: dict[str, Any], case_ids: Sequence[str]) -> list[str]:
    """The stage's cases (``stochastic.cases``, null = the grid); ValueError for an unknown one."""
    cases = list(stoch["cases"] or case_ids)
    for i, c in enumerate(cases):
        if c not in case_ids:
            raise ValueError(f"config key 'stochastic.cases[{i}]': '{c}' is not a case of the grid")
    return cases


def saa_cases(stoch: dict[str, Any], cases: Sequence[str]) -> list[str]:
    """mpc_saa's cases among the stage's ``cases`` (others are skipped, as for a grid
    without them, e.g. config/test.yaml's)."""
    return [c for c in stoch["mpc_saa"]["cases"] if c in cases]


def sweep_cases(stoch: dict[str, Any], cases: Sequence[str]) -> list[str]:
    """The sweep's cases among the stage's ``cases`` (others are skipped)."""
    return [c for c in stoch["sweep"]["cases"] if c in cases]


def sweep_demands(stoch: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The sweep's demand models by label (``nb_k10``, ...)."""
    return {DemandModel.from_dict(d).label(): d for d in stoch["sweep"]["demands"]}


def run_files(stoch: dict[str, Any], kind: str, cases: Sequence[str], saa: Sequence[str], seeds: Sequence[int],
              prefix: str = "results/stochastic") -> list[str]:
    """``{prefix}/{kind}/{run}/{case}.csv`` of every configured method on ``cases``
    (mpc_saa only on ``saa``; seeded methods once per seed)."""
    out = []
    for m in stoch["methods"]:
        for c in cases:
            if m == "mpc_saa" and c not in saa:
                continue
            runs = [f"{m}/seed{s}" for s in seeds] if m in SEEDED_METHODS else [m]
            out += [f"{prefix}/{kind}/{r}/{c}.csv" for r in runs]
    return out


def _split_run(run: str) -> tuple[str, int | None]:
    method, *rest = run.split("/")
    return method, (int(rest[0][len("seed"):]) if rest else None)


def run_params(stoch: dict[str, Any], run: str, case: str, demand: str | None = None) -> dict[str, Any]:
    """The ``stochastic_method`` script's settings of one run; ``demand``: a sweep label
    (None: the main run's model). Only what the method uses, so that a rule reruns when,
    and only when, its own settings change (mpc_saa's K does not rerun mpc)."""
    method, seed = _split_run(run)
    out = {
        "method": method,
        "case": case,
        "seed": seed,
        "demand": stoch["demand"] if demand is None else sweep_demands(stoch)[demand],
    }
    if method in ("hindsight", "mpc", "mpc_saa"):
        out["time_limit_s"] = stoch["time_limit_s"]
    if method == "mpc_saa":
        out["scenario_seed"] = stoch["seed"]
        out["futures"] = stoch["mpc_saa"]["futures"]
    return out


def run_minutes(stoch: dict[str, Any], run: str, sweep: bool = False) -> int:
    """Runtime request (minutes): about K / 6 s per day for mpc_saa, 0.5 s for the others."""
    days = stoch["sweep"]["test_days"] if sweep else stoch["test_days"]
    per_day = stoch["mpc_saa"]["futures"] / 6 if run.startswith("mpc_saa") else 0.5
    return 5 + math.ceil(days * per_day / 60)
