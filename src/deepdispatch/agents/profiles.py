"""Hyperparameters of the DQN dispatchers: their one definition, and what derives from it.

Each method has its own frozen dataclass, :class:`MAHyper` (``ma_dqn``) and
:class:`SAHyper` (``sa_dqn``), over the keys they share (:class:`DQNHyper`). Every field
carries its documentation and its JSON-Schema constraint in its metadata, and every
field is required: a profile spells out each value. The profiles are in
:data:`PROFILES`:

- ``paper``: the study's hyperparameter table (SPEC section 6). The study gives no
  training length, replay warm-up, update frequency or annealing length: those are our
  choices, the same for both methods where possible.
- ``improved``: ``paper`` with the changes measured in ``docs/dqn.md`` (each change is
  listed there with what it bought).

Derived from these definitions, never written by hand elsewhere:

- the config schema of ``train.profiles`` (:func:`profiles_schema`, inserted into the
  schema of the ``train`` section by :func:`deepdispatch.config.config_schema`);
- the key list of ``config/README.md`` (:func:`hyperparameter_markdown`; a test checks
  that the file holds exactly it, ``scripts/update_docs.py`` rewrites it);
- each training run's ``hyperparameters.json`` (:func:`dataclasses.asdict` of the
  hyperparameters used, plus what describes the run).

A config names the profile (``train.profile``) and carries only overrides
(``train.profiles``, see :func:`resolve_hyper`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields
from typing import Any

from deepdispatch import registry

__all__ = [
    "DQNHyper",
    "MAHyper",
    "SAHyper",
    "HYPER_CLASSES",
    "PROFILES",
    "DEFAULT_TRAIN",
    "resolve_hyper",
    "hyper_from_dict",
    "with_overrides",
    "hyper_schema",
    "profiles_schema",
    "hyperparameter_markdown",
    "key_hint",
    "PAPER_SUFFIX",
    "TRAINED_METHODS",
    "trained_method",
]

_UNIT = {"type": "number", "minimum": 0, "maximum": 1}


def _documented(doc: str, **schema: Any):
    """A required dataclass field with its documentation (``doc``) and JSON-Schema
    constraint (``schema``) as metadata, read by :func:`hyper_schema` and
    :func:`hyperparameter_markdown`."""
    return field(metadata={"doc": doc, "schema": schema})


def _field_names(cls: type[DQNHyper]) -> list[str]:
    return [f.name for f in fields(cls)]


def hyper_schema(cls: type[DQNHyper], required: bool = True) -> dict[str, Any]:
    """JSON Schema of one method's hyperparameters (every field required unless not
    ``required``).

    Parameters
    ----------
    cls : type[DQNHyper]
        The method's hyperparameter class.
    required : bool, default True
        Require every field.

    Returns
    -------
    dict[str, Any]
        The schema of an object of those keys, no others allowed.
    """
    out: dict[str, Any] = {
        "type": "object",
        "additionalProperties": False,
        "properties": {f.name: dict(f.metadata["schema"]) for f in fields(cls)},
    }
    if required:
        out["required"] = _field_names(cls)
    return out



@dataclass(frozen=True)
class DQNHyper:
    """Hyperparameters that both DQN dispatchers have (see the module docstring)."""

    reward: str = _documented(
        "`paper` (study Eq. 7, 10) or `dollar` (profit / (C l_max): recharges "
        "weighted like any dollar)", type="string", enum=["paper", "dollar"])
    learning_rate: float = _documented("Adam step size", type="number", exclusiveMinimum=0)
    gamma: float = _documented(
        "discount per env decision (MA: N decisions per step; 1 = the finite-horizon "
        "objective itself)", **_UNIT)
    exploration_initial_eps: float = _documented("epsilon-greedy: initial epsilon", **_UNIT)
    exploration_final_eps: float = _documented("epsilon-greedy: final epsilon", **_UNIT)
    exploration_fraction: float = _documented(
        "fraction of training over which epsilon falls linearly",
        type="number", exclusiveMinimum=0, maximum=1)
    buffer_size: int = _documented("replay memory (transitions)", type="integer", minimum=1)
    batch_size: int = _documented("minibatch of each gradient step", type="integer", minimum=1)
    target_update_interval: int = _documented(
        "env decisions between target-network copies", type="integer", minimum=1)
    net_arch: tuple[int, ...] = _documented(
        "hidden layer sizes (ReLU MLP)", type="array", minItems=1,
        items={"type": "integer", "minimum": 1})
    learning_starts: int = _documented(
        "env decisions before the first gradient step", type="integer", minimum=0)
    train_freq: int = _documented("env decisions between gradient steps", type="integer", minimum=1)
    gradient_steps: int = _documented("gradient steps each time", type="integer", minimum=1)
    n_steps: int = _documented(
        "n-step returns (1 = plain DQN); in decisions, or in the aircraft's own steps "
        "with `transitions: aircraft`", type="integer", minimum=1)
    masking: bool = _documented(
        "action mask in the observation; masked Q-values in acting and in the "
        "bootstrap target; exploration among valid actions", type="boolean")
    mask_features: bool = _documented(
        "(with masking) the mask entries are inputs of the network too; false: "
        "they only mask its output", type="boolean")
    double_q: bool = _documented(
        "double-DQN target (online network picks, target network evaluates)", type="boolean")
    dueling: bool = _documented(
        "dueling Q head (value and advantage streams over the same hidden layers)", type="boolean")
    keep_best: bool = _documented(
        "keep the network whose greedy plan earned most in the greedy "
        "evaluations (else the final network)", type="boolean")
    eval_every_episodes: int = _documented(
        "greedy evaluation period in episodes (keep_best and the log; "
        "evaluation never changes training)", type="integer", minimum=1)
    early_stop_patience: int = _documented(
        "greedy evaluations in a row without a better plan after which "
        "training ends (0 = never; keep-best keeps the best network either "
        "way; `docs/benchmarks/early_stop.md`)", type="integer", minimum=0)
    early_stop_start: float = _documented(
        "fraction of the planned timesteps before which training never ends "
        "early (the schedules of exploration and team spirit stay fractions "
        "of the planned timesteps)", **_UNIT)
    episodes: int = _documented(
        "training episodes (timesteps = episodes x decisions per episode)",
        type="integer", minimum=1)
    max_timesteps: int = _documented(
        "cap on the timesteps (0 = none): bounds the large cases' time", type="integer", minimum=0)
    demo_search_evals: int = _documented(
        "search-guided demonstrations: plans scored by each local search "
        "(`deepdispatch.localsearch`) of the best plan so far; 0 = none",
        type="integer", minimum=0)
    demo_searches: int = _documented(
        "how many searches, at fractions demo_start + k (1 - demo_start) / K "
        "of training", type="integer", minimum=0)
    demo_start: float = _documented("fraction of training of the first search", **_UNIT)
    demo_every: int = _documented(
        "the best plan found (the demonstration) is replayed into the buffer "
        "after every demo_every-th training episode", type="integer", minimum=1)
    demo_kick: int = _documented(
        "cells changed at random per kick of an iterated local search that spends "
        "what is left of demo_search_evals after each search's first local optimum "
        "(0: one descent per search)", type="integer", minimum=0)
    demo_rollout: int = _documented(
        "passes of a rollout of the current network (`deepdispatch.agents."
        "rollout`) that start each search (0: none); the search starts from the "
        "best of its plan, the best greedy plan and the demonstration",
        type="integer", minimum=0)

    def __post_init__(self) -> None:
        if isinstance(self.net_arch, list):
            object.__setattr__(self, "net_arch", tuple(self.net_arch))
        import jsonschema  # a quarter of a second to import: only where values are validated

        data = dataclasses.asdict(self)
        data["net_arch"] = list(data["net_arch"])
        err = jsonschema.exceptions.best_match(
            jsonschema.Draft202012Validator(hyper_schema(type(self))).iter_errors(data))
        if err is not None:
            key = ".".join(str(p) for p in err.absolute_path) or "<hyperparameters>"
            raise ValueError(f"{self.method} hyperparameter {key!r}: {err.message}")
        if self.early_stop_patience > 0 and not self.keep_best:
            raise ValueError(f"{self.method}: early_stop_patience = {self.early_stop_patience} "
                             "needs keep_best (a stopped run reports the best network it "
                             "evaluated)")
        if self.demo_search_evals > 0 and self.demo_searches < 1:
            raise ValueError(f"{self.method}: demo_search_evals = {self.demo_search_evals} needs "
                             "demo_searches >= 1")

    method = "dqn"  # class attribute (not a field): the method these hyperparameters are for


@dataclass(frozen=True)
class MAHyper(DQNHyper):
    """Hyperparameters of the multi-agent DQN (``ma_dqn``): one shared Q-network on
    :class:`~deepdispatch.envs.SequentialDispatchEnv`."""

    obs_extra: bool = _documented(
        "extra observation features: free pads per vertiport, route demand, "
        "lengths and battery after each flight, next step's demand and price",
        type="boolean")
    transitions: str = _documented(
        "`decision` (each decision -> the next one, whoever makes it; the team's "
        "rewards) or `aircraft` (each aircraft's decision -> its own next one, "
        "n steps later, with its own real rewards; `deepdispatch.agents.dqn`)",
        type="string", enum=["decision", "aircraft"])
    team_spirit: float = _documented(
        "tau (`transitions: aircraft`): an aircraft's reward of a step is "
        "(1 - tau) x its own + tau x the fleet's over its window / N", **_UNIT)
    team_spirit_start: float = _documented("fraction of training before which tau = 0", **_UNIT)
    team_spirit_fraction: float = _documented(
        "fraction of training (after team_spirit_start) over which tau "
        "rises linearly to team_spirit (0 = a step)", **_UNIT)

    method = "ma_dqn"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.transitions == "aircraft" and self.n_steps > 1 and self.gamma != 1.0:
            raise ValueError("ma_dqn: aircraft n-step returns (transitions: aircraft, n_steps > 1) "
                             f"need gamma = 1, got {self.gamma}")


@dataclass(frozen=True)
class SAHyper(DQNHyper):
    """Hyperparameters of the single-agent DQN (``sa_dqn``): one Q-network over the joint
    action on :class:`~deepdispatch.envs.JointDispatchEnv`."""

    method = "sa_dqn"


HYPER_CLASSES: dict[str, type[DQNHyper]] = {"ma_dqn": MAHyper, "sa_dqn": SAHyper}

# Trained methods as the pipeline reports them: `ma_dqn` / `sa_dqn` train with the
# configured profile (train.profile); `ma_dqn_paper` / `sa_dqn_paper` are the study's own
# recipe (profile `paper`), reported beside them.
PAPER_SUFFIX = "_paper"
TRAINED_METHODS = (*HYPER_CLASSES, *(f"{m}{PAPER_SUFFIX}" for m in HYPER_CLASSES))


def trained_method(name: str, train_cfg: dict[str, Any] | None = None) -> tuple[str, str]:
    """(algorithm, profile) of a trained method: ``ma_dqn`` -> (ma_dqn, train.profile),
    ``ma_dqn_paper`` -> (ma_dqn, paper); the same for ``sa_dqn``.

    Parameters
    ----------
    name : str
        One of :data:`TRAINED_METHODS`.
    train_cfg : dict[str, Any], optional
        The config's ``train`` section (default: :data:`DEFAULT_TRAIN`).

    Returns
    -------
    tuple[str, str]
        (algorithm, profile).

    Raises
    ------
    ValueError
        When ``name`` is not a trained method.
    """
    if name not in TRAINED_METHODS:
        raise ValueError(f"unknown trained method {name!r}; expected one of "
                         f"{list(TRAINED_METHODS)}")
    if name.endswith(PAPER_SUFFIX):
        return name[: -len(PAPER_SUFFIX)], "paper"
    cfg = DEFAULT_TRAIN if train_cfg is None else train_cfg
    return name, cfg.get("profile", DEFAULT_TRAIN["profile"])

_PAPER_COMMON = dict(
    reward="paper", gamma=0.99, exploration_initial_eps=1.0, exploration_final_eps=0.02,
    exploration_fraction=0.5, buffer_size=50000, batch_size=32, target_update_interval=500,
    learning_starts=1000, train_freq=4, gradient_steps=1, n_steps=1, masking=False,
    mask_features=True, double_q=False, dueling=False, keep_best=False, eval_every_episodes=100,
    early_stop_patience=0, early_stop_start=0.0,
    max_timesteps=150000, demo_search_evals=0, demo_searches=0, demo_start=0.0, demo_every=1,
    demo_kick=0, demo_rollout=0,
)
_PAPER_MA = MAHyper(**_PAPER_COMMON, learning_rate=5e-4, net_arch=(256,), episodes=2000,
                    obs_extra=False, transitions="decision", team_spirit=0.0,
                    team_spirit_start=0.0, team_spirit_fraction=0.0)
_PAPER_SA = SAHyper(**_PAPER_COMMON, learning_rate=1e-5, net_arch=(128, 128, 128), episodes=5000)
_IMPROVED_COMMON = dict(reward="dollar", learning_rate=1e-3, gamma=1.0, batch_size=128,
                        masking=True, double_q=True, keep_best=True, eval_every_episodes=1)

PROFILES: dict[str, dict[str, DQNHyper]] = {
    "paper": {"ma_dqn": _PAPER_MA, "sa_dqn": _PAPER_SA},
    "improved": {
        # train_freq 16: a quarter of the gradient steps at the same gaps (docs/dqn.md);
        # stop once 80% is done and 400 evaluations have not improved: 84% of the CPU, the
        # mean gap 0.57 -> 0.59% and the worst case unchanged over 108 runs
        # (docs/benchmarks/early_stop.md, "MA-DQN over the whole default run")
        "ma_dqn": dataclasses.replace(
            _PAPER_MA, **_IMPROVED_COMMON, obs_extra=True, transitions="aircraft", team_spirit=1.0,
            team_spirit_start=0.3, team_spirit_fraction=0.3, train_freq=16,
            early_stop_start=0.8, early_stop_patience=400),
        "sa_dqn": dataclasses.replace(
            _PAPER_SA, **_IMPROVED_COMMON, n_steps=3, mask_features=False, dueling=True,
            episodes=15000, demo_search_evals=30000, demo_searches=3, demo_start=0.5, demo_every=5,
            demo_kick=2, demo_rollout=1,
            # stop once 70% is done and 1,000 evaluations have not improved: the same gaps at
            # about 70% of the CPU (docs/benchmarks/early_stop.md)
            early_stop_start=0.7, early_stop_patience=1000),
    },
}

# The train section's other keys as the package uses them outside the pipeline
# (`deepdispatch train` without --config); config/config.yaml holds the same (tested).
DEFAULT_TRAIN: dict[str, Any] = {
    "methods": list(registry.config_methods("train.methods")),
    "paper_seeds": [0],
    "sa_dqn_cases": ["M3_N5_HDB", "M3_N5_MDB", "M3_N5_LDB"],
    "sa_max_actions": 5000,
    "threads": 1,
    "rollout": {"methods": list(registry.config_methods("train.rollout.methods")), "passes": 3,
                "beam": 1, "local_search_evals": 60000, "local_search_kick": 0},
    "profile": "improved",
    "profiles": {},
}


def key_hint(method: str, key: str) -> str:
    """' (an MA-DQN-only hyperparameter)' when ``key`` belongs to another method, else ''.

    Parameters
    ----------
    method : str
        The method the key was given for.
    key : str
        The hyperparameter's name.

    Returns
    -------
    str
        The hint, to append to an error message.
    """
    for other, cls in HYPER_CLASSES.items():
        if (other != method and key in _field_names(cls)
                and key not in _field_names(HYPER_CLASSES[method])):
            return f" ({key!r} is a hyperparameter of {other} only)"
    return ""


def with_overrides(base: DQNHyper, overrides: dict[str, Any], where: str = "overrides") -> DQNHyper:
    """``base`` with the values of ``overrides``.

    Parameters
    ----------
    base : DQNHyper
        The hyperparameters overridden.
    overrides : dict[str, Any]
        New values by key.
    where : str, default "overrides"
        Where the overrides come from, for the error messages.

    Returns
    -------
    DQNHyper
        A new object of ``base``'s class.

    Raises
    ------
    ValueError
        Naming ``where`` and the key, for an unknown key (or another method's) or a value
        the schema refuses.
    """
    names = _field_names(type(base))
    unknown = [k for k in overrides if k not in names]
    if unknown:
        hints = "".join(key_hint(base.method, k) for k in unknown)
        raise ValueError(f"{where}: unknown {base.method} hyperparameter(s) {unknown}{hints}; "
                         f"expected some of {names}")
    try:
        return dataclasses.replace(base, **overrides)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def hyper_from_dict(method: str, data: dict[str, Any], source: str = "hyperparameters") -> DQNHyper:
    """The hyperparameters of ``method`` from a dict holding every field.

    Parameters
    ----------
    method : str
        ``ma_dqn`` or ``sa_dqn``.
    data : dict[str, Any]
        Every field of the method's hyperparameters (e.g. a run's
        ``hyperparameters.json``, whose other keys describe the run and are ignored).
    source : str, default "hyperparameters"
        Where ``data`` comes from, for the error messages.

    Returns
    -------
    DQNHyper
        The method's :class:`MAHyper` or :class:`SAHyper`.

    Raises
    ------
    ValueError
        When the method is unknown, a field is missing or a value is refused.
    """
    if method not in HYPER_CLASSES:
        raise ValueError(f"unknown method {method!r}; expected one of {sorted(HYPER_CLASSES)}")
    cls = HYPER_CLASSES[method]
    missing = [n for n in _field_names(cls) if n not in data]
    if missing:
        raise ValueError(f"{source}: {method} hyperparameter(s) {missing} missing")
    return cls(**{n: data[n] for n in _field_names(cls)})


def resolve_hyper(train_cfg: dict[str, Any] | None, method: str,
                  profile: str | None = None) -> DQNHyper:
    """The hyperparameters of ``method`` under ``profile`` (default: ``train.profile``).

    A package profile (:data:`PROFILES`) is used as defined, with the overrides of
    ``train.profiles[profile][method]`` if the config has any. A config may also define
    a new profile, ``train.profiles[name] = {base: <package profile>, ma_dqn: {...},
    sa_dqn: {...}}``: the base profile with those overrides.

    Parameters
    ----------
    train_cfg : dict[str, Any], optional
        The config's ``train`` section (default: :data:`DEFAULT_TRAIN`).
    method : str
        ``ma_dqn`` or ``sa_dqn``.
    profile : str, optional
        The profile's name (default: ``train.profile``).

    Returns
    -------
    DQNHyper
        The method's hyperparameters.

    Raises
    ------
    ValueError
        When the method or the profile is unknown, a package profile names a base, a new
        profile names no package profile as base, or an override is refused.
    """
    cfg = DEFAULT_TRAIN if train_cfg is None else train_cfg
    profile = profile or cfg.get("profile", DEFAULT_TRAIN["profile"])
    if method not in HYPER_CLASSES:
        raise ValueError(f"unknown method {method!r}; expected one of {sorted(HYPER_CLASSES)}")
    custom = cfg.get("profiles") or {}
    spec = custom.get(profile) or {}
    if profile in PROFILES:
        if spec.get("base", profile) != profile:
            raise ValueError(f"train.profiles.{profile}.base: {profile!r} is a package profile; "
                             "only a new profile names a base")
        base = profile
    elif profile in custom:
        base = spec.get("base")
        if base not in PROFILES:
            raise ValueError(f"train.profiles.{profile}.base = {base!r}: a new profile needs a "
                             f"base, one of {sorted(PROFILES)}")
    else:
        raise ValueError(f"unknown training profile {profile!r}; expected one of "
                         f"{sorted(set(PROFILES) | set(custom))}")
    return with_overrides(PROFILES[base][method], spec.get(method) or {},
                          where=f"train.profiles.{profile}.{method}")


def profiles_schema() -> dict[str, Any]:
    """JSON Schema of ``train.profiles``: per profile an optional ``base`` and per method
    the overrides (any subset of that method's keys).

    Returns
    -------
    dict[str, Any]
        The schema.
    """
    body = {"base": {"type": "string", "enum": sorted(PROFILES)}}
    body.update({m: hyper_schema(cls, required=False) for m, cls in HYPER_CLASSES.items()})
    return {
        "type": "object",
        "propertyNames": {"pattern": "^[a-z_][a-z0-9_]*$"},
        "additionalProperties": {"type": "object", "additionalProperties": False,
                                 "properties": body},
    }


def _yaml_cell(v: Any) -> str:
    """A hyperparameter value as the Markdown table shows it, spelled as in YAML: true/false,
    a tuple as ``[a, b]``, a float with ``%g``."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, tuple):
        return "[" + ", ".join(map(str, v)) + "]"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def hyperparameter_markdown() -> str:
    """The Markdown table of every hyperparameter: methods, meaning, and each profile's value.

    Returns
    -------
    str
        The table, one row per key, ending with a newline.
    """
    names = list(dict.fromkeys(n for cls in HYPER_CLASSES.values() for n in _field_names(cls)))
    docs = {f.name: f.metadata["doc"] for cls in HYPER_CLASSES.values() for f in fields(cls)}
    cols = [(p, m) for p in PROFILES for m in HYPER_CLASSES]
    head = "| key | methods | meaning | " + " | ".join(f"{p} {m}" for p, m in cols) + " |"
    lines = [head, "|" + "---|" * (3 + len(cols))]
    for n in names:
        methods = [m for m, cls in HYPER_CLASSES.items() if n in _field_names(cls)]
        vals = [_yaml_cell(getattr(PROFILES[p][m], n)) if m in methods else "–" for p, m in cols]
        lines.append(f"| `{n}` | {', '.join(methods)} | {docs[n]} | " + " | ".join(vals) + " |")
    return "\n".join(lines) + "\n"
