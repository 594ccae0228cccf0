"""The methods and the demand blocks of the pipeline, each defined once.

Every table, figure, report page, config schema, workflow rule and command-line choice
takes a method's name, label, colour, marker, family, seeding and display order from
:data:`METHODS`, and the demand blocks and their order from :data:`BLOCKS`. A test fails
when another module spells out a method's label or a list of methods.

A method is one way of dispatching the fleet, reported under its ``name`` (the
``method`` column of every table, the folder of its plans). It takes part in one or more
*stages*:

- ``grid``: the deterministic cases of the study (``results/tables/profit.csv``, the gap
  tables, the study-regime cases);
- ``stochastic``: uncertain demand, every method on the same sampled test days
  (``results/tables/stochastic.csv``);
- ``scale``: the full day on large networks (``results/tables/scale.csv``).

Its *family* says what kind of dispatcher it is (:data:`FAMILIES`). A *seeded* method
depends on a random seed and runs once per seed (``seed{s}/`` in its paths). In the grid
stage a method is switched on by the config list named in its ``config`` (the optimum is
always run).

This module imports nothing heavy: the command line and the workflow read it when they
start.
"""

from __future__ import annotations

from dataclasses import dataclass

from deepdispatch.palette import OKABE_ITO

__all__ = [
    "FAMILIES",
    "STAGES",
    "Method",
    "METHODS",
    "method",
    "names",
    "label",
    "style",
    "rank",
    "seeded",
    "config_methods",
    "Block",
    "BLOCKS",
    "BLOCK_ORDER",
    "block_rank",
    "methods_markdown",
    "USER_STAGES",
    "user_method",
]

FAMILIES = {
    "exact": "exact optimiser: the optimum (or a bound) with the day's demand known",
    "online_optimiser": "re-optimises as the day unfolds, on what is known so far",
    "learned": "a trained network dispatches (alone or improved by search)",
    "baseline": "a simple rule, the floor every other method should clear",
    "user": "a dispatcher a user adds (module:factory)",
}
STAGES = {
    "grid": "the deterministic cases of the study",
    "stochastic": "uncertain demand: every method on the same sampled test days",
    "scale": "the full day on large networks",
}

# Colours from the Okabe-Ito palette; a method's marker tells it apart in greyscale too.
_BLACK, _ORANGE, _SKY_BLUE, _GREEN = (OKABE_ITO[k]
                                      for k in ("black", "orange", "sky_blue", "bluish_green"))
_BLUE, _VERMILLION, _PURPLE = (OKABE_ITO[k] for k in ("blue", "vermillion", "reddish_purple"))
_SPARE = (_PURPLE, _SKY_BLUE, OKABE_ITO["yellow"])  # colours of methods not registered here


@dataclass(frozen=True)
class Method:
    """One dispatching method (see the module docstring)."""

    name: str
    label: str  # in every table, figure and page
    family: str  # a key of FAMILIES
    stages: tuple[str, ...]  # keys of STAGES
    seeded: bool  # one run per seed
    color: str
    marker: str  # a matplotlib marker
    description: str  # one line: what it does
    config: str | None = None  # grid stage: the config list that switches it on (None: always)
    base: str | None = None  # the method it is derived from (its rollout, recipe or training)
    online: bool = True  # decides with only what an operator knows at the time (hindsight: no)
    in_study: bool = False  # the study reports it (its published profits and gaps)
    policy: str | None = None  # MODULE:FACTORY of a user's method (deepdispatch.policy)
    built_by: str = ""  # the module that builds it (a user's method: its policy's module)
    # acts with what a training run of its own learned (a network, a forecast)
    trained: bool = False

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ValueError(f"method {self.name!r}: family {self.family!r} is not one of "
                             f"{sorted(FAMILIES)}")
        unknown = [s for s in self.stages if s not in STAGES]
        if unknown or not self.stages:
            raise ValueError(f"method {self.name!r}: stages {list(self.stages)} must be some of "
                             f"{sorted(STAGES)}")


# In display order: tables, figures and legends list methods in this order.
METHODS: tuple[Method, ...] = (
    Method("opt", "OPT", "exact", ("grid", "scale"), False, _BLACK, "o",
           "the exact optimum of the mixed-integer flow model (HiGHS); at scale, the best plan "
           "within the time limit and its certified bound", in_study=True,
           built_by="deepdispatch.optimize"),
    Method("hindsight", "Hindsight", "exact", ("stochastic",), False, _BLACK, "o",
           "the exact optimum of each sampled day with its demand known in advance: the bound of "
           "every online method", online=False, built_by="deepdispatch.stochastic.methods"),
    Method("opt_plan", "OPT plan", "exact", ("stochastic",), False, _VERMILLION, "<",
           "the deterministic optimum's plan, followed as it is on each sampled day",
           built_by="deepdispatch.stochastic.online"),
    Method("mpc", "MPC", "online_optimiser", ("stochastic",), False, _PURPLE, "h",
           "rolling horizon: at each step, re-solve the rest of the day on the mean forecast",
           built_by="deepdispatch.stochastic.mpc"),
    Method("mpc_saa", "MPC-SAA", "online_optimiser", ("stochastic",), True, _SKY_BLUE, "d",
           "rolling horizon over a sample of K training days (sample-average approximation)",
           built_by="deepdispatch.stochastic.mpc"),
    Method("mpc_tuned", "MPC, learned forecast", "online_optimiser", ("stochastic",), True,
           OKABE_ITO["yellow"], "v",
           "MPC planning against a scaled mean forecast, the scale learned per case from the "
           "profit it realises on training days", base="mpc",
           built_by="deepdispatch.stochastic.tuned", trained=True),
    Method("rolling", "Rolling horizon", "online_optimiser", ("scale",), False, _PURPLE, "P",
           "the full day optimised a window of steps at a time, committing the first steps of each",
           built_by="deepdispatch.optimize.rolling"),
    Method("ma_dqn", "MA-DQN", "learned", ("grid", "stochastic", "scale"), True, _BLUE, "s",
           "multi-agent DQN: one shared Q-network, the aircraft deciding in turn",
           config="train.methods", in_study=True, built_by="deepdispatch.agents.train",
           trained=True),
    Method("ma_dqn_rollout", "MA-DQN + rollout", "learned", ("grid",), True, _SKY_BLUE, "P",
           "MA-DQN's plan improved by a fortified rollout and a local search",
           config="train.rollout.methods", base="ma_dqn", built_by="deepdispatch.agents.rollout",
           trained=True),
    Method("ma_dqn_paper", "MA-DQN, study's recipe", "learned", ("grid",), True, _BLUE, "p",
           "MA-DQN trained with the study's own hyperparameters", config="train.methods",
           base="ma_dqn", built_by="deepdispatch.agents.train", trained=True),
    Method("ma_dqn_stoch", "MA-DQN (stochastic)", "learned", ("stochastic",), True, _ORANGE, "*",
           "MA-DQN trained on sampled training days instead of the mean day", base="ma_dqn",
           built_by="deepdispatch.stochastic.trained", trained=True),
    Method("ma_dagger", "DAgger (hindsight)", "learned", ("stochastic",), True, _VERMILLION, "X",
           "a shared network imitating the hindsight optimum's continuation from the states it "
           "reaches on training days (DAgger)", built_by="deepdispatch.stochastic.imitation",
           trained=True),
    Method("sa_dqn", "SA-DQN", "learned", ("grid",), True, _VERMILLION, "^",
           "single-agent DQN over the fleet's joint action", config="train.methods", in_study=True,
           built_by="deepdispatch.agents.train", trained=True),
    Method("sa_dqn_rollout", "SA-DQN + rollout", "learned", ("grid",), True, _PURPLE, "X",
           "SA-DQN's plan improved by a fortified rollout and a local search",
           config="train.rollout.methods", base="sa_dqn", built_by="deepdispatch.agents.rollout",
           trained=True),
    Method("sa_dqn_paper", "SA-DQN, study's recipe", "learned", ("grid",), True, _VERMILLION, ">",
           "SA-DQN trained with the study's own hyperparameters", config="train.methods",
           base="sa_dqn", built_by="deepdispatch.agents.train", trained=True),
    Method("greedy", "Greedy", "baseline", ("grid", "stochastic", "scale"), False, _GREEN, "D",
           "each aircraft in turn takes its best-scoring action: this step's profit plus a "
           "one-step lookahead, into a free pad",
           config="baselines.methods", built_by="deepdispatch.baselines"),
    Method("random", "Random", "baseline", ("grid", "scale"), True, _ORANGE, "v",
           "each aircraft draws among its valid actions (recharge, wait, a flight its "
           "battery covers)", config="baselines.methods", built_by="deepdispatch.baselines"),
)
_BY_NAME = {m.name: m for m in METHODS}


def method(name: str) -> Method:
    """The registered method ``name``.

    Parameters
    ----------
    name : str
        The method's name.

    Returns
    -------
    Method
        Its entry of :data:`METHODS`.

    Raises
    ------
    ValueError
        Listing the names when there is none.
    """
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ValueError(f"unknown method {name!r}; expected one of {list(_BY_NAME)}") from None


def names(stage: str | None = None, *, family: str | None = None, seeded: bool | None = None,
          config: str | None = None, online: bool | None = None,
          in_study: bool | None = None, trained: bool | None = None) -> tuple[str, ...]:
    """Names of the registered methods, in display order, that join ``stage``, are of
    ``family``, are (not) ``seeded``, are switched on by the config list ``config``, are
    (not) ``online``, are (not) the study's and are (not) ``trained`` (each filter only
    when given).

    Parameters
    ----------
    stage : str, optional
        A key of :data:`STAGES` the methods join.
    family : str, optional
        A key of :data:`FAMILIES`.
    seeded : bool, optional
        Seeded or not.
    config : str, optional
        The config list that switches them on.
    online : bool, optional
        Online or not.
    in_study : bool, optional
        The study's or not.
    trained : bool, optional
        Trained or not.

    Returns
    -------
    tuple[str, ...]
        The names.

    Raises
    ------
    ValueError
        When ``stage`` or ``family`` is unknown.
    """
    if stage is not None and stage not in STAGES:
        raise ValueError(f"unknown stage {stage!r}; expected one of {sorted(STAGES)}")
    if family is not None and family not in FAMILIES:
        raise ValueError(f"unknown family {family!r}; expected one of {sorted(FAMILIES)}")
    return tuple(m.name for m in METHODS
                 if (stage is None or stage in m.stages)
                 and (family is None or m.family == family)
                 and (seeded is None or m.seeded == seeded)
                 and (config is None or m.config == config)
                 and (online is None or m.online == online)
                 and (in_study is None or m.in_study == in_study)
                 and (trained is None or m.trained == trained))


def config_methods(config_list: str) -> tuple[str, ...]:
    """The names a grid-stage config list accepts: ``train.rollout.methods`` lists the
    trained methods whose plans are improved (the rollouts' bases), every other list the
    methods it switches on.

    Parameters
    ----------
    config_list : str
        The list's dotted key, e.g. ``train.methods``.

    Returns
    -------
    tuple[str, ...]
        The names, in display order.

    Raises
    ------
    ValueError
        When no method is switched on by ``config_list``.
    """
    found = names(config=config_list)
    if not found:
        raise ValueError(f"no method is switched on by {config_list!r}")
    if config_list == "train.rollout.methods":
        return tuple(method(m).base for m in found)
    return found


# The stages a user's method joins unless its entry says otherwise (the scale stage's full
# days only when its entry names it: a policy written for the study's cases may not handle
# a day of 36 steps and 100 aircraft).
USER_STAGES = ("grid", "stochastic")


def user_method(name: str, entry: dict) -> Method:
    """The method of a ``custom_methods`` entry of the config: ``{policy: MODULE:FACTORY,
    seeded: false, stages: [grid, stochastic]}`` (``seeded`` and ``stages`` optional, with
    these defaults), labelled by its name.

    Parameters
    ----------
    name : str
        The entry's name, the method's name and label.
    entry : dict
        The entry.

    Returns
    -------
    Method
        The method, of family ``user``.

    Raises
    ------
    ValueError
        If ``name`` is a registered method.
    """
    if name in _BY_NAME:
        raise ValueError(f"{name!r} is a method of the pipeline; choose another name")
    return Method(name, name, "user", tuple(entry.get("stages", USER_STAGES)),
                  bool(entry.get("seeded", False)), style(name)["color"], "x",
                  f"the user's policy {entry['policy']}", policy=entry["policy"],
                  built_by=entry["policy"].split(":")[0])


def label(name: str) -> str:
    """The label of method ``name`` (an unregistered method: its name).

    Parameters
    ----------
    name : str
        The method's name.

    Returns
    -------
    str
        The label.
    """
    m = _BY_NAME.get(name)
    return m.label if m is not None else name


def style(name: str) -> dict[str, str]:
    """colour, marker and label of method ``name`` for matplotlib; an unregistered method
    gets a spare colour (the same in every process) and the marker ``x``.

    Parameters
    ----------
    name : str
        The method's name.

    Returns
    -------
    dict[str, str]
        ``color``, ``marker`` and ``label``.
    """
    m = _BY_NAME.get(name)
    if m is not None:
        return {"color": m.color, "marker": m.marker, "label": m.label}
    return {"color": _SPARE[sum(map(ord, name)) % len(_SPARE)], "marker": "x", "label": name}


def rank(name: str) -> tuple[int, str]:
    """Sort key of a method: its place in :data:`METHODS`, unregistered methods after, by name.

    Parameters
    ----------
    name : str
        The method's name.

    Returns
    -------
    tuple[int, str]
        The key.
    """
    m = _BY_NAME.get(name)
    return (METHODS.index(m), "") if m is not None else (len(METHODS), name)


def seeded(name: str) -> bool:
    """Whether method ``name`` runs once per seed (an unregistered method: no).

    Parameters
    ----------
    name : str
        The method's name.

    Returns
    -------
    bool
        True when it is seeded.
    """
    m = _BY_NAME.get(name)
    return m is not None and m.seeded


@dataclass(frozen=True)
class Block:
    """A demand block of the study: an episode of the day at a time the config sets
    (``episode.blocks``)."""

    name: str
    description: str


# The study's blocks in its order (tables, figures and row files list them so).
BLOCKS: tuple[Block, ...] = (
    Block("HDB", "high-demand block (the evening commute)"),
    Block("MDB", "medium-demand block (the morning)"),
    Block("LDB", "low-demand block (the night)"),
)
BLOCK_ORDER = tuple(b.name for b in BLOCKS)


def block_rank(block: str) -> tuple[int, str]:
    """Sort key of a block: the study's order (:data:`BLOCKS`), any other block after, by name.

    Parameters
    ----------
    block : str
        The block's name.

    Returns
    -------
    tuple[int, str]
        The key.
    """
    return (BLOCK_ORDER.index(block), "") if block in BLOCK_ORDER else (len(BLOCK_ORDER), block)


def methods_markdown() -> str:
    """The Markdown table of every registered method (``docs/spec.md`` section 6 holds it).

    Returns
    -------
    str
        The table, one row per method, ending with a newline.
    """
    lines = ["| method | label | family | stages | seeded | what it does | built by |",
             "|---|---|---|---|---|---|---|"]
    for m in METHODS:
        lines.append(f"| `{m.name}` | {m.label} | {m.family} | {', '.join(m.stages)} | "
                     f"{'yes' if m.seeded else 'no'} | {m.description} | `{m.built_by}` |")
    return "\n".join(lines) + "\n"
