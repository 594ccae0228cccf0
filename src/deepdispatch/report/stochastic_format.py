"""The uncertain-demand stage's numbers and names in words: percentages, dollars,
milliseconds, counted nouns, ranges and demand models, as the stage's page, its README
block and its targets' sentences write them (a dash for a missing value)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

from deepdispatch.report.render import DASH, fmt_number
from deepdispatch.stochastic.scenarios import DemandModel

__all__ = ["finite", "pct", "money", "ms", "plural", "range_text", "demand_text", "demand_name"]


def finite(x: Any) -> bool:
    """``x`` is a finite number (False for None, NaN and what is not a number).

    Parameters
    ----------
    x : Any
        The value.

    Returns
    -------
    bool
        Whether ``float(x)`` is finite.
    """
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def pct(x: Any) -> str:
    """A percentage with two decimals (no sign), or a dash.

    Parameters
    ----------
    x : Any
        The percentage.

    Returns
    -------
    str
        The text.
    """
    return fmt_number(x, 2)


def money(x: Any, digits: int = 2) -> str:
    """Signed dollars with thousands separators (``+1,234.50``, ``-200.00``), or a dash.

    Parameters
    ----------
    x : Any
        The dollars.
    digits : int, default 2
        Decimals.

    Returns
    -------
    str
        The text.
    """
    return f"{float(x):+,.{digits}f}" if finite(x) else DASH


def ms(x: Any) -> str:
    """Seconds as milliseconds with three decimals, or a dash.

    Parameters
    ----------
    x : Any
        The seconds.

    Returns
    -------
    str
        The text.
    """
    return fmt_number(1000 * float(x), 3) if finite(x) else DASH


def plural(n: int, word: str) -> str:
    """``1 case``, ``3 cases``.

    Parameters
    ----------
    n : int
        The count.
    word : str
        The noun in the singular.

    Returns
    -------
    str
        The count and the noun (an ``s`` added unless ``n`` is 1).
    """
    return f"{n} {word}" + ("" if n == 1 else "s")


def range_text(values: Iterable[Any], unit: str = "") -> str:
    """``100`` when every value is the same, ``30 to 100`` otherwise.

    Parameters
    ----------
    values : Iterable[Any]
        The values (as integers; those not finite are left out).
    unit : str, default ""
        Appended to the last number.

    Returns
    -------
    str
        The range; a dash without a finite value.
    """
    v = sorted({int(x) for x in values if finite(x)})
    if not v:
        return DASH
    return f"{v[0]}{unit}" if len(v) == 1 else f"{v[0]} to {v[-1]}{unit}"


def demand_text(demand: Mapping[str, Any] | DemandModel | None = None) -> str:
    """The main run's demand model in words.

    Parameters
    ----------
    demand : Mapping[str, Any] or DemandModel, optional
        ``stochastic.demand`` of the configuration; None: the stage's default, Poisson.

    Returns
    -------
    str
        E.g. "Poisson demand around each instance's mean demand".
    """
    model = demand if isinstance(demand, DemandModel) else DemandModel.from_dict(dict(demand or {}))
    if model.distribution == "poisson":
        text = "Poisson demand"
    else:
        text = f"negative binomial demand (dispersion k = {model.dispersion:g})"
    if model.sigma > 0:
        text += f" with a lognormal shock per day (sd of its log {model.sigma:g})"
    return text + " around each instance's mean demand"


def demand_name(label: str) -> str:
    """A sweep label in words: ``poisson`` -> Poisson, ``nb_k2_sigma0.2`` -> NB k = 2, sigma 0.2.

    Parameters
    ----------
    label : str
        The sweep's label of a demand model.

    Returns
    -------
    str
        The name; a label of another form as it is (its ``_sigma`` part still read).
    """
    parts = str(label).split("_sigma")
    base = parts[0]
    name = (
        "Poisson"
        if base == "poisson"
        else (f"NB k = {base[4:]}" if base.startswith("nb_k") else base)
    )
    return name + (f", sigma {parts[1]}" if len(parts) > 1 else "")
