"""Paths and per-run settings of the stochastic stage's rules (``workflow/rules/stochastic.smk``).

Pure functions of the config's ``stochastic`` section, so the rule file holds rules only
(``snakemake --lint``) and the logic is tested here. A *run* of a method is its name, or
``{method}/seed{seed}`` for a seeded method, as in ``results/plans/``. The trained methods
read a training run: ``ma_dqn`` the pipeline's (``results/train/ma_dqn/seed{seed}/{case}/``),
the others the stage's own (:data:`STAGE_TRAIN_DIR`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

from deepdispatch import registry
from deepdispatch.policy import policy_source
from deepdispatch.stochastic.defaults import SEEDED_METHODS, TRAINED_METHODS
from deepdispatch.stochastic.scenarios import DemandModel

__all__ = ["RUN_PATTERN", "run_pattern", "with_user_methods", "policy_files", "STAGE_TRAIN_DIR",
           "STOCH_TRAIN_DIR", "train_dir", "PILOT_PREFIX", "stage_cases", "saa_cases",
           "stoch_train_cases", "method_cases", "sweep_cases", "sweep_demands", "run_seeds",
           "run_files", "trained_run_files", "training_records", "stoch_train_hyper", "run_params",
           "run_minutes"]

# Methods that solve the flow model on each day (and so run under the stage's time limit):
# the re-optimising methods and the hindsight bound.
_SOLVING = (*registry.names("stochastic", family="online_optimiser"),
            *registry.names("stochastic", online=False))



def _pattern(plain: Sequence[str], seeded: Sequence[str]) -> str:
    """A ``{run}`` pattern: one of the ``plain`` methods, or a ``seeded`` one and its seed."""
    return f"({'|'.join(plain)}|({'|'.join(seeded)})/seed\\d+)"


# the {run} wildcard of the stage's own methods
RUN_PATTERN = _pattern(registry.names("stochastic", seeded=False),
                       registry.names("stochastic", seeded=True))
# the stage's own training runs
STAGE_TRAIN_DIR = "results/stochastic/train/{method}/seed{seed}/{case}"
STOCH_TRAIN_DIR = STAGE_TRAIN_DIR.replace("{method}", "ma_dqn_stoch")  # ma_dqn_stoch's runs
# every run on the pilot's days (deepdispatch.stochastic.precision)
PILOT_PREFIX = "results/stochastic/pilot"


def with_user_methods(stoch: dict[str, Any], custom: dict[str, Any]) -> dict[str, Any]:
    """The stage's settings with the user's methods that join it.

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section.
    custom : dict[str, Any]
        Name -> :class:`deepdispatch.registry.Method`, from config ``custom_methods``.

    Returns
    -------
    dict[str, Any]
        ``stoch`` with the user's methods of the stage added to its ``methods`` and
        described under ``custom`` (name -> {policy, seeded}).
    """
    users = {n: m for n, m in custom.items() if "stochastic" in m.stages}
    return {**stoch, "methods": [*stoch["methods"], *users],
            "custom": {n: {"policy": m.policy, "seeded": m.seeded} for n, m in users.items()}}


def run_pattern(stoch: dict[str, Any]) -> str:
    """The ``{run}`` wildcard's pattern.

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section (with the user's methods, :func:`with_user_methods`).

    Returns
    -------
    str
        :data:`RUN_PATTERN` and the stage's user methods, each as its name or, seeded,
        ``name/seed{s}``.
    """
    users = stoch.get("custom") or {}
    plain = [*registry.names("stochastic", seeded=False),
             *(n for n, u in users.items() if not u["seeded"])]
    seeded = [*registry.names("stochastic", seeded=True),
              *(n for n, u in users.items() if u["seeded"])]
    return _pattern(plain, seeded)


def _user(stoch: dict[str, Any], method: str) -> dict[str, Any] | None:
    """The user's method ``method`` of the stage ({policy, seeded}), or None."""
    return (stoch.get("custom") or {}).get(method)


def policy_files(stoch: dict[str, Any], run: str) -> list[str]:
    """The module file of a user method's policy: an input of its runs, so that a change to
    it reruns them.

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section (with the user's methods, :func:`with_user_methods`).
    run : str
        The run: a method's name, or ``{method}/seed{seed}``.

    Returns
    -------
    list[str]
        The file (:func:`deepdispatch.policy.policy_source`); [] for the pipeline's methods.
    """
    user = _user(stoch, _split_run(run)[0])
    return [] if user is None else [policy_source(user["policy"])]


def _seeded(stoch: dict[str, Any], method: str) -> bool:
    user = _user(stoch, method)
    return bool(user["seeded"]) if user is not None else method in SEEDED_METHODS


def stage_cases(stoch: dict[str, Any], case_ids: Sequence[str]) -> list[str]:
    """The stage's cases (``stochastic.cases``, null = the grid).

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section.
    case_ids : Sequence[str]
        The grid's cases.

    Returns
    -------
    list[str]
        The stage's cases.

    Raises
    ------
    ValueError
        For a case that is not of the grid, naming its config key.
    """
    cases = list(stoch["cases"] or case_ids)
    for i, c in enumerate(cases):
        if c not in case_ids:
            raise ValueError(f"config key 'stochastic.cases[{i}]': '{c}' is not a case of the grid")
    return cases


def saa_cases(stoch: dict[str, Any], cases: Sequence[str]) -> list[str]:
    """mpc_saa's cases among the stage's ``cases``.

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section.
    cases : Sequence[str]
        The stage's cases.

    Returns
    -------
    list[str]
        ``stochastic.mpc_saa.cases`` (null = all of them) that are in ``cases`` (others are
        skipped, as for a grid without them, e.g. config/test.yaml's).
    """
    return _among(stoch["mpc_saa"]["cases"], cases)


def _among(wanted: Sequence[str] | None, cases: Sequence[str]) -> list[str]:
    """A method's configured ``wanted`` cases that are among the stage's ``cases``, in
    their configured order (None: all of ``cases``)."""
    return list(cases) if wanted is None else [c for c in wanted if c in cases]


def stoch_train_cases(stoch: dict[str, Any], cases: Sequence[str]) -> list[str]:
    """ma_dqn_stoch's cases among the stage's ``cases``.

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section.
    cases : Sequence[str]
        The stage's cases.

    Returns
    -------
    list[str]
        ``stochastic.ma_dqn_stoch.cases`` (null = all of them) that are in ``cases``
        (others are skipped).
    """
    return _among(stoch["ma_dqn_stoch"]["cases"], cases)


def method_cases(stoch: dict[str, Any], method: str, cases: Sequence[str]) -> list[str]:
    """The cases ``method`` runs on among the stage's ``cases``.

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section.
    method : str
        The method.
    cases : Sequence[str]
        The stage's cases.

    Returns
    -------
    list[str]
        mpc_saa's, ma_dqn_stoch's and ma_dagger's configured cases among ``cases`` (null:
        all of them); all of ``cases`` for the other methods.
    """
    if method == "mpc_saa":
        return saa_cases(stoch, cases)
    if method == "ma_dqn_stoch":
        return stoch_train_cases(stoch, cases)
    if method == "ma_dagger":
        return _among(stoch["ma_dagger"]["cases"], cases)
    return list(cases)


def sweep_cases(stoch: dict[str, Any], cases: Sequence[str]) -> list[str]:
    """The sweep's cases among the stage's ``cases``.

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section.
    cases : Sequence[str]
        The stage's cases.

    Returns
    -------
    list[str]
        ``stochastic.sweep.cases`` that are in ``cases`` (others are skipped).
    """
    return [c for c in stoch["sweep"]["cases"] if c in cases]


def sweep_demands(stoch: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The sweep's demand models by label.

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section.

    Returns
    -------
    dict[str, dict[str, Any]]
        Each model of ``stochastic.sweep.demands`` keyed by its label (``nb_k10``, ...).
    """
    return {DemandModel.from_dict(d).label(): d for d in stoch["sweep"]["demands"]}


def run_seeds(stoch: dict[str, Any], method: str, trained_seeds: Sequence[int]) -> list[int]:
    """Run seeds of a seeded ``method``.

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section.
    method : str
        A seeded method.
    trained_seeds : Sequence[int]
        The pipeline's training seeds (run.seeds).

    Returns
    -------
    list[int]
        ``trained_seeds`` for ``ma_dqn`` (it acts with the pipeline's networks), else
        ``stochastic.seeds`` (the stage's own seeded methods).
    """
    return list(trained_seeds) if method == "ma_dqn" else list(stoch["seeds"])


def run_files(stoch: dict[str, Any], kind: str, cases: Sequence[str], trained_seeds: Sequence[int],
              prefix: str = "results/stochastic") -> list[str]:
    """The files of one kind of every configured method's runs.

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section (with the user's methods, :func:`with_user_methods`).
    kind : str
        The files' folder under ``prefix`` (e.g. ``plans``).
    cases : Sequence[str]
        The stage's cases; each method's are :func:`method_cases`.
    trained_seeds : Sequence[int]
        The pipeline's training seeds (:func:`run_seeds`).
    prefix : str
        The files' root.

    Returns
    -------
    list[str]
        ``{prefix}/{kind}/{run}/{case}.csv`` of every configured method on its cases
        (seeded methods once per seed of :func:`run_seeds`).
    """
    out = []
    for m in stoch["methods"]:
        for c in method_cases(stoch, m, cases):
            runs = ([f"{m}/seed{s}" for s in run_seeds(stoch, m, trained_seeds)]
                    if _seeded(stoch, m) else [m])
            out += [f"{prefix}/{kind}/{r}/{c}.csv" for r in runs]
    return out


def train_dir(method: str) -> str:
    """The folder pattern of the training runs of a trained method the stage trains itself.

    Parameters
    ----------
    method : str
        A trained method but ``ma_dqn`` (whose networks are the pipeline's).

    Returns
    -------
    str
        :data:`STAGE_TRAIN_DIR` for ``method``, with ``{seed}`` and ``{case}`` to fill.

    Raises
    ------
    ValueError
        When the stage does not train ``method``.
    """
    if method not in TRAINED_METHODS or method == "ma_dqn":
        raise ValueError(f"{method} is not trained by the stochastic stage")
    return STAGE_TRAIN_DIR.replace("{method}", method)


def trained_run_files(run: str, case: str) -> list[str]:
    """The training run files a run of a trained method acts with.

    Parameters
    ----------
    run : str
        The run, ``{method}/seed{seed}``.
    case : str
        The case.

    Returns
    -------
    list[str]
        Its network, ``q_network.npz``, where it has one, and ``hyperparameters.json``,
        the run's record (always last); [] for the other methods.
    """
    method, seed = _split_run(run)
    if method not in TRAINED_METHODS:
        return []
    d = (f"results/train/ma_dqn/seed{seed}/{case}" if method == "ma_dqn"
         else train_dir(method).format(seed=seed, case=case))
    files = [f"{d}/hyperparameters.json"]
    return files if method == "mpc_tuned" else [f"{d}/q_network.npz", *files]


def training_records(stoch: dict[str, Any], cases: Sequence[str], trained_seeds: Sequence[int]
                     ) -> list[tuple[str, int, str, str]]:
    """Every training run the stage's trained methods act with on their cases.

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section.
    cases : Sequence[str]
        The stage's cases; each method's are :func:`method_cases`.
    trained_seeds : Sequence[int]
        The pipeline's training seeds (:func:`run_seeds`).

    Returns
    -------
    list[tuple[str, int, str, str]]
        ``(method, seed, case, record file)``, the record ``hyperparameters.json``.
    """
    out = []
    for m in stoch["methods"]:
        if m not in TRAINED_METHODS:
            continue
        for c in method_cases(stoch, m, cases):
            out += [(m, s, c, trained_run_files(f"{m}/seed{s}", c)[-1])
                    for s in run_seeds(stoch, m, trained_seeds)]
    return out


def stoch_train_hyper(stoch: dict[str, Any], train_cfg: dict[str, Any]) -> dict[str, Any]:
    """ma_dqn_stoch's hyperparameters as a dict.

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section.
    train_cfg : dict[str, Any]
        The config's ``train`` section.

    Returns
    -------
    dict[str, Any]
        ma_dqn's hyperparameters under ``train.profile`` (with its overrides), with
        ``stochastic.ma_dqn_stoch.overrides``.

    Raises
    ------
    ValueError
        Naming an unknown or SA-only key of the overrides.
    """
    # local: agents.profiles validates its profiles with jsonschema on import, about 0.15 s,
    # and only this function needs it
    from deepdispatch.agents.profiles import resolve_hyper, with_overrides

    hyper = with_overrides(resolve_hyper(train_cfg, "ma_dqn"),
                           dict(stoch["ma_dqn_stoch"]["overrides"]),
                           where="stochastic.ma_dqn_stoch.overrides")
    return dataclasses.asdict(hyper)


def _split_run(run: str) -> tuple[str, int | None]:
    method, *rest = run.split("/")
    return method, (int(rest[0][len("seed"):]) if rest else None)


def run_params(stoch: dict[str, Any], run: str, case: str,
               demand: str | None = None) -> dict[str, Any]:
    """The ``stochastic_method`` script's settings of one run.

    Only what the method uses, so that a rule reruns when, and only when, its own settings
    change (mpc_saa's K does not rerun mpc).

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section (with the user's methods, :func:`with_user_methods`).
    run : str
        The run: a method's name, or ``{method}/seed{seed}``.
    case : str
        The case.
    demand : str, optional
        A sweep label (None: the main run's model).

    Returns
    -------
    dict[str, Any]
        method, case, seed and demand; a user's ``policy``; the solving methods'
        ``time_limit_s``; mpc_saa's ``scenario_seed``, ``futures`` and, on the main run,
        ``exclude_test_days`` (its futures avoid every day that can be a test day).
    """
    method, seed = _split_run(run)
    out = {
        "method": method,
        "case": case,
        "seed": seed,
        "demand": stoch["demand"] if demand is None else sweep_demands(stoch)[demand],
    }
    user = _user(stoch, method)
    if user is not None:
        out["policy"] = user["policy"]
    if method in _SOLVING:
        out["time_limit_s"] = stoch["time_limit_s"]
    if method == "mpc_saa":
        out["scenario_seed"] = stoch["seed"]
        out["futures"] = stoch["mpc_saa"]["futures"]
        if demand is None:  # its futures avoid every day that can be a test day, pilot or not
            out["exclude_test_days"] = stoch["precision"]["max_days"]
    return out


def run_minutes(stoch: dict[str, Any], run: str, sweep: bool = False, extend: bool = False) -> int:
    """Runtime request of a run, in minutes.

    About K / 6 s per day for mpc_saa, 0.5 s for the others (the trained methods take a
    few milliseconds per day), plus 5 minutes.

    Parameters
    ----------
    stoch : dict[str, Any]
        The config's ``stochastic`` section.
    run : str
        The run.
    sweep : bool
        A run of the sweep (on ``sweep.test_days`` days).
    extend : bool
        A run on up to ``precision.max_days`` days (:mod:`deepdispatch.stochastic.precision`).

    Returns
    -------
    int
        Minutes.
    """
    days = (stoch["sweep"]["test_days"] if sweep else
            stoch["precision"]["max_days"] if extend else stoch["test_days"])
    per_day = stoch["mpc_saa"]["futures"] / 6 if run.startswith("mpc_saa") else 0.5
    return 5 + math.ceil(days * per_day / 60)
