"""Configuration: schema validation with clear errors, and the experiment grid.

The schema is assembled from one JSON-Schema-in-YAML file per top-level section,
``schemas/config/<section>.yaml``; unknown sections and unknown keys are errors. The
schema of ``train.profiles`` is generated from the hyperparameter definitions
(:func:`deepdispatch.agents.profiles.profiles_schema`), and the methods each method list
accepts from the registry (:data:`METHOD_ENUMS`, :mod:`deepdispatch.registry`).
Cross-field rules that JSON Schema cannot express (grid blocks must be defined, M must
fit the network, ...) are checked in :func:`validate_config`.
"""

from __future__ import annotations

import math
import re
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from deepdispatch import registry
from deepdispatch.agents.ablation import variant_table
from deepdispatch.agents.profiles import key_hint, profiles_schema, resolve_hyper, trained_method
from deepdispatch.inputs.common import InputError
from deepdispatch.inputs.regime import RegimeParameters, demand_groups, implied_periods
from deepdispatch.policy import POLICY_PATTERN

__all__ = ["ConfigError", "METHOD_ENUMS", "config_schema", "validate_config", "load_config",
           "cases", "Case", "parse_case"]

CASE_RE = re.compile(r"^M(?P<M>\d+)_N(?P<N>\d+)_(?P<block>[A-Z]+)$")


class ConfigError(ValueError):
    """The configuration breaks its schema or a cross-field rule."""


# The methods each method list of the config accepts, from the registry: (section, path to
# the list inside the section) -> names.
METHOD_ENUMS: dict[tuple[str, tuple[str, ...]], tuple[str, ...]] = {
    ("baselines", ("methods",)): registry.config_methods("baselines.methods"),
    ("train", ("methods",)): registry.config_methods("train.methods"),
    ("train", ("rollout", "methods")): registry.config_methods("train.rollout.methods"),
    ("stochastic", ("methods",)): registry.names("stochastic"),
    ("scale", ("methods",)): registry.names("scale"),
    ("study_regime", ("methods",)): registry.names("grid"),
    ("report", ("method",)): registry.names("grid"),
}


@cache
def config_schema() -> dict[str, Any]:
    """The full config schema: one sub-schema per section file.

    Returns
    -------
    dict[str, Any]
        The JSON Schema (draft 2020-12), every section required, no others allowed;
        cached.
    """
    folder = resources.files("deepdispatch").joinpath("schemas/config")
    props = {}
    for entry in sorted(folder.iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".yaml"):
            props[entry.name[: -len(".yaml")]] = yaml.safe_load(entry.read_text())
    props["train"]["properties"]["profiles"] = profiles_schema()
    for (section, path), allowed in METHOD_ENUMS.items():
        node = props[section]
        for key in path:
            node = node["properties"][key]
        (node["items"] if "items" in node else node)["enum"] = list(allowed)
    user = props["custom_methods"]["additionalProperties"]["properties"]
    user["policy"]["pattern"] = POLICY_PATTERN
    user["stages"]["items"]["enum"] = list(registry.STAGES)
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "type": "object",
        "additionalProperties": False,
        "required": sorted(props),
        "properties": props,
    }


def _key(path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<top level>"


def _describe(err) -> str:
    if err.validator == "additionalProperties":
        allowed = sorted(err.schema.get("properties", {}))
        extra = sorted(set(err.instance) - set(allowed))
        path = list(err.absolute_path)
        hints = ""
        if len(path) == 4 and path[:2] == ["train", "profiles"]:  # train.profiles.<p>.<method>
            hints = "".join(key_hint(str(path[3]), k) for k in extra)
        return f"unknown key(s) {extra}{hints}; expected one of {allowed}"
    if err.validator == "required":
        return err.message
    expected = {k: err.schema[k] for k in ("type", "minimum", "maximum", "enum", "pattern")
                if k in err.schema}
    return f"{err.message}" + (f" (expected {expected})" if expected else "")


def validate_config(config: dict[str, Any], source: str = "config") -> dict[str, Any]:
    """Validate ``config``: its schema, then the cross-field rules (module docstring).

    Parameters
    ----------
    config : dict[str, Any]
        The merged configuration.
    source : str, default "config"
        Where it comes from, the start of every error message.

    Returns
    -------
    dict[str, Any]
        ``config`` itself.

    Raises
    ------
    ConfigError
        Naming the key and what was expected.
    """
    import jsonschema  # a quarter of a second to import: only where values are validated

    validator = jsonschema.Draft202012Validator(config_schema())
    errors = sorted(validator.iter_errors(config),
                    key=lambda e: (len(e.absolute_path), list(map(str, e.absolute_path))))
    if errors:
        e = errors[0]
        # report the deepest error on the first failing path: the most specific one
        best = jsonschema.exceptions.best_match([e]) or e
        raise ConfigError(f"{source}: key '{_key(best.absolute_path)}': {_describe(best)}")

    n_vertiports = len(config["network"]["vertiports"])
    for i, m in enumerate(config["grid"]["M"]):
        if not 2 <= m <= n_vertiports:
            raise ConfigError(
                f"{source}: key 'grid.M[{i}]': {m} is outside 2..{n_vertiports} "
                f"(the network lists {n_vertiports} vertiports)"
            )
    blocks = config["episode"]["blocks"]
    for i, b in enumerate(config["grid"]["blocks"]):
        if b not in blocks:
            raise ConfigError(
                f"{source}: key 'grid.blocks[{i}]': block '{b}' is not defined; "
                f"expected one of {sorted(blocks)} (episode.blocks)"
            )
    icaos = [v["icao"] for v in config["network"]["vertiports"]]
    if len(set(icaos)) != len(icaos):
        raise ConfigError(f"{source}: key 'network.vertiports': duplicate ICAO codes in {icaos}")
    for c in cases(config):
        check_pads(config, c, source)
    train = config["train"]
    algorithms = sorted({trained_method(m, train)[0] for m in train["methods"]})
    for profile in sorted({train["profile"], *train["profiles"]}):
        for method in algorithms:
            try:
                resolve_hyper(train, method, profile)
            except ValueError as exc:
                raise ConfigError(f"{source}: key 'train.profiles': {exc}") from None
    for name, entry in config["custom_methods"].items():
        try:
            registry.user_method(name, entry)
        except ValueError as exc:
            raise ConfigError(f"{source}: key 'custom_methods.{name}': {exc}") from None
    _validate_study_regime(config, source)
    _validate_recipe_ablation(config, source)
    _validate_scale(config, source)
    stoch = config["stochastic"]
    if stoch["precision"]["max_days"] < stoch["test_days"]:
        raise ConfigError(f"{source}: key 'stochastic.precision.max_days': "
                          f"{stoch['precision']['max_days']} days are fewer than the pilot's "
                          f"stochastic.test_days = {stoch['test_days']}")
    all_cases = {c.id for c in cases(config)}
    for i, c in enumerate(config["train"].get("sa_dqn_cases", [])):
        if c not in all_cases:
            raise ConfigError(f"{source}: key 'train.sa_dqn_cases[{i}]': '{c}' is not a "
                              "case of the grid")
    return config


def _validate_scale(config: dict[str, Any], source: str) -> None:
    """Scale cases fit the scale network and its pads; no block of the grid is the scale's."""
    if DAY_BLOCK in config["episode"]["blocks"] or DAY_BLOCK in config["grid"]["blocks"]:
        raise ConfigError(f"{source}: key 'episode.blocks': '{DAY_BLOCK}' is the scale grid's "
                          "block (scale.day)")
    vps = scale_vertiports(config)
    icaos = [v["icao"] for v in vps]
    dup = sorted({i for i in icaos if icaos.count(i) > 1})
    if dup:
        raise ConfigError(f"{source}: key 'scale.vertiports': {dup} already in the network")
    roll = config["scale"]["rolling"]
    if roll["commit"] > roll["window"]:
        raise ConfigError(f"{source}: key 'scale.rolling.commit': {roll['commit']} steps exceed "
                          f"the window of {roll['window']}")
    for i, c in enumerate(scale_cases(config)):
        if c.M > len(vps):
            raise ConfigError(f"{source}: key 'scale.cases[{i}]': '{c.id}': M = {c.M}, but the "
                              f"scale network has {len(vps)} vertiports")


def _validate_recipe_ablation(config: dict[str, Any], source: str) -> None:
    """The ablation's cases are cases of the grid; every variant resolves."""
    ab = config["recipe_ablation"]
    grid = {c.id for c in cases(config)}
    for i, c in enumerate(ab["cases"]):
        if c not in grid:
            raise ConfigError(f"{source}: key 'recipe_ablation.cases[{i}]': '{c}' is not a case "
                              "of the grid")
    try:
        variant_table(config["train"], ab["variants"])
    except ValueError as exc:
        raise ConfigError(f"{source}: key {exc}") from None


def _validate_study_regime(config: dict[str, Any], source: str) -> None:
    """Given study-regime parameters name every block and demand group of the grid."""
    sr = config["study_regime"]
    suppliers = config["prices"]["suppliers"]
    try:
        implied_periods(suppliers, sr["fit"]["price_supplier"])
        if sr["parameters"] is not None:
            base = min(config["grid"]["M"])
            groups = demand_groups(max(config["grid"]["M"]), base)
            RegimeParameters.from_dict(sr["parameters"], list(config["grid"]["blocks"]), groups,
                                       suppliers)
    except InputError as exc:
        raise ConfigError(f"{source}: key {exc}") from None


def load_config(*paths: str | Path) -> dict[str, Any]:
    """Load and deep-merge YAML files (later ones override), then validate.

    Parameters
    ----------
    *paths : str or Path
        The YAML files, in order.

    Returns
    -------
    dict[str, Any]
        The validated configuration (:func:`validate_config`).
    """
    merged: dict[str, Any] = {}
    for p in paths:
        merged = deep_merge(merged, yaml.safe_load(Path(p).read_text()) or {})
    return validate_config(merged, source=" + ".join(str(p) for p in paths))


def deep_merge(base: dict, override: dict) -> dict:
    """Recursive dict merge (lists and scalars are replaced), as Snakemake merges configs.

    Parameters
    ----------
    base : dict
        The dict merged into.
    override : dict
        Its values win.

    Returns
    -------
    dict
        A new dict; neither input is changed.
    """
    out = dict(base)
    for k, v in override.items():
        out[k] = (deep_merge(out[k], v)
                  if isinstance(v, dict) and isinstance(out.get(k), dict) else v)
    return out


class Case(tuple):
    """(M, N, block) with its id ``M{M}_N{N}_{block}``."""

    __slots__ = ()

    def __new__(cls, M: int, N: int, block: str):
        return super().__new__(cls, (M, N, block))

    M = property(lambda self: self[0])
    N = property(lambda self: self[1])
    block = property(lambda self: self[2])

    @property
    def id(self) -> str:
        """The case id ``M{M}_N{N}_{block}``."""
        return f"M{self.M}_N{self.N}_{self.block}"


def parse_case(case_id: str) -> Case:
    """The case of an id ``M<M>_N<N>_<BLOCK>``.

    Parameters
    ----------
    case_id : str
        The id.

    Returns
    -------
    Case
        (M, N, block).

    Raises
    ------
    ConfigError
        When the id does not match that pattern.
    """
    m = CASE_RE.match(case_id)
    if not m:
        raise ConfigError(f"case id '{case_id}' does not match M<M>_N<N>_<BLOCK>")
    return Case(int(m["M"]), int(m["N"]), m["block"])


def cases(config: dict[str, Any]) -> list[Case]:
    """The experiment grid in a fixed order: M, then N, then block as listed.

    Parameters
    ----------
    config : dict[str, Any]
        The configuration (its ``grid``).

    Returns
    -------
    list[Case]
        The cases.
    """
    g = config["grid"]
    return [Case(m, n, b) for m in g["M"] for n in g["N"] for b in g["blocks"]]


def case_vertiports(config: dict[str, Any], case: Case) -> list[dict]:
    """The vertiports of ``case``, ids 1..M: the first M of the network, or of the scale
    network (:func:`scale_vertiports`) for a case of the scale grid.

    Parameters
    ----------
    config : dict[str, Any]
        The configuration.
    case : Case
        The case.

    Returns
    -------
    list[dict]
        The M vertiports' entries, in id order.
    """
    network = (scale_vertiports(config)
               if case.block == DAY_BLOCK else config["network"]["vertiports"])
    return list(network[:case.M])


def case_pads(config: dict[str, Any], case: Case) -> list[int]:
    """Pads of each vertiport of ``case`` (ids 1..M): the vertiport's own ``pads`` where its
    entry sets it, else ``network.pads``, or ceil(N / 2) when that is null (SPEC section 1).

    Parameters
    ----------
    config : dict[str, Any]
        The configuration.
    case : Case
        The case.

    Returns
    -------
    list[int]
        M pad counts.
    """
    default = config["network"]["pads"]
    rule = math.ceil(case.N / 2) if default is None else int(default)
    return [int(v.get("pads", rule)) for v in case_vertiports(config, case)]


def check_pads(config: dict[str, Any], case: Case, source: str = "config") -> list[int]:
    """:func:`case_pads` of ``case``, checked to hold its fleet (the initial placement needs
    N <= the pads of its M vertiports).

    Parameters
    ----------
    config : dict[str, Any]
        The configuration.
    case : Case
        The case.
    source : str, default "config"
        Where the configuration comes from, for the error message.

    Returns
    -------
    list[int]
        M pad counts.

    Raises
    ------
    ConfigError
        When they cannot hold the case's fleet.
    """
    pads = case_pads(config, case)
    if sum(pads) < case.N:
        where = "scale.cases" if case.block == DAY_BLOCK else "network.pads"
        own = {v["icao"]: v["pads"] for v in case_vertiports(config, case) if "pads" in v}
        detail = f" (vertiports' own: {own})" if own else ""
        raise ConfigError(f"{source}: key '{where}': case '{case.id}': pads {pads} of its {case.M} "
                          f"vertiports{detail} cannot hold N = {case.N} aircraft")
    return pads


# The scale grid's block: a full operating day, case ids M{M}_N{N}_DAY, on the
# scale network (network.vertiports, then scale.vertiports), from scale.day's start and steps.
DAY_BLOCK = "DAY"


def scale_vertiports(config: dict[str, Any]) -> list[dict]:
    """The scale network: the study's vertiports (ids 1..5), then scale.vertiports.

    Parameters
    ----------
    config : dict[str, Any]
        The configuration.

    Returns
    -------
    list[dict]
        The vertiports' entries, in id order.
    """
    return list(config["network"]["vertiports"]) + list(config["scale"]["vertiports"])


def scale_cases(config: dict[str, Any]) -> list[Case]:
    """The scale grid's cases (``scale.cases``), in config order.

    Parameters
    ----------
    config : dict[str, Any]
        The configuration.

    Returns
    -------
    list[Case]
        The cases.
    """
    return [parse_case(c) for c in config["scale"]["cases"]]


def optimizer_options(config: dict[str, Any], case_id: str) -> dict[str, Any]:
    """The optimiser's options for one case: the study's (``optimize``: no MIP start) or, for
    a scale case (block ``DAY``), ``scale.optimize``'s time limit with the rolling horizon
    of ``scale.rolling`` as the MIP start (``rolling_start``; None for the study's cases).

    Parameters
    ----------
    config : dict[str, Any]
        The configuration.
    case_id : str
        The case's id.

    Returns
    -------
    dict[str, Any]
        ``time_limit_s``, ``mip_rel_gap``, ``seed`` and ``rolling_start``.
    """
    opt = config["optimize"]
    out = {"time_limit_s": float(opt["time_limit_s"]), "mip_rel_gap": float(opt["mip_rel_gap"]),
           "seed": int(opt["seed"]), "rolling_start": None}
    if parse_case(case_id).block == DAY_BLOCK:
        out["time_limit_s"] = float(config["scale"]["optimize"]["time_limit_s"])
        out["rolling_start"] = dict(config["scale"]["rolling"])
    return out


def optimizer_seconds(options: dict[str, Any], T: int = 48) -> float:
    """The most HiGHS time :func:`optimizer_options`' solve may take (seconds): the whole
    model's limit plus, with a rolling start, every window's (at most ``T`` steps a day).

    Parameters
    ----------
    options : dict[str, Any]
        The options of :func:`optimizer_options`.
    T : int, default 48
        The most steps of a day.

    Returns
    -------
    float
        Seconds.
    """
    roll = options["rolling_start"]
    windows = 0 if roll is None else -(-T // int(roll["commit"]))
    return float(options["time_limit_s"]) + windows * (0.0 if roll is None
                                                       else float(roll["time_limit_s"]))
