"""The study's recipe with one unstated choice changed at a time (``recipe_ablation``).

A variant is a set of MA-DQN hyperparameters changed from the ``paper`` profile as the
config resolves it (the study's Table 7 and our choices where it is silent,
:mod:`deepdispatch.agents.profiles`; what ``ma_dqn_paper`` trains with).
Every run of the ablation evaluates its greedy plan after every episode and keeps the best
network besides the final one (:data:`EVALUATION`): the greedy evaluations never change
training, so one run gives both the recipe as published (the final network,
``final_plan.csv``) and the recipe with keep-best (``plan.csv``), and a variant never
sets those two keys itself.
"""

from __future__ import annotations

from typing import Any

from deepdispatch.agents.profiles import MAHyper, resolve_hyper, with_overrides

__all__ = ["EVALUATION", "SELECTIONS", "REGIMES", "variant_hyper", "variant_table"]

# What every ablation run adds to its variant: evaluate after every episode, keep the best.
EVALUATION: dict[str, Any] = {"keep_best": True, "eval_every_episodes": 1}
# The two networks each run reports: the final one (the recipe's) and the best evaluated.
SELECTIONS = ("final", "best")
# The instance sets an ablation runs on: our inputs', and the study regime's.
REGIMES = ("default", "study_regime")


def variant_hyper(base: MAHyper, changes: dict[str, Any], name: str = "variant") -> MAHyper:
    """The MA-DQN hyperparameters of an ablation run: the recipe + the variant + evaluation.

    Parameters
    ----------
    base : MAHyper
        The recipe: ``ma_dqn`` under the ``paper`` profile as the config resolves it (the
        hyperparameters ``ma_dqn_paper`` trains with).
    changes : dict[str, Any]
        The variant: MA-DQN hyperparameters changed from ``base``.
    name : str, default "variant"
        The variant's name, for the errors.

    Returns
    -------
    MAHyper
        The hyperparameters the run trains with (:data:`EVALUATION` included).

    Raises
    ------
    ValueError
        When a key is not an MA-DQN hyperparameter, a value breaks its schema, or the
        variant sets a key of :data:`EVALUATION` (every run sets those).
    """
    fixed = sorted(set(changes) & set(EVALUATION))
    if fixed:
        raise ValueError(f"recipe_ablation.variants {name!r}: {fixed} are set by every "
                         "ablation run (the final and the best network are both reported)")
    return with_overrides(base, {**changes, **EVALUATION},
                          where=f"recipe_ablation.variants {name!r}")


def variant_table(train_cfg: dict[str, Any], variants: list[dict[str, Any]]) -> dict[str, MAHyper]:
    """Every variant's hyperparameters, by name, in the config's order.

    Parameters
    ----------
    train_cfg : dict[str, Any]
        The config's ``train`` section (its ``paper`` profile is the recipe).
    variants : list[dict[str, Any]]
        ``recipe_ablation.variants``: entries ``{name, changes}``.

    Returns
    -------
    dict[str, MAHyper]
        Name -> the hyperparameters of :func:`variant_hyper`.

    Raises
    ------
    ValueError
        When two variants share a name or one does not resolve.
    """
    base = resolve_hyper(train_cfg, "ma_dqn", "paper")
    out: dict[str, MAHyper] = {}
    for v in variants:
        if v["name"] in out:
            raise ValueError(f"recipe_ablation.variants: the name {v['name']!r} is used twice")
        out[v["name"]] = variant_hyper(base, v["changes"], v["name"])
    return out
