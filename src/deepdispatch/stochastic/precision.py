"""Test days for a target precision: Stein's two-stage procedure per case.

The stage's intervals must be narrow enough to rank the methods: every method's 95%
interval of its mean % of hindsight within +-``halfwidth`` points on every case. How many
days that takes depends on the case's day-to-day spread, which is only known once the
methods have run, so each case is sampled in two stages (Stein, 1945):

1. a pilot of ``n0 = stochastic.test_days`` days (``results/scenarios/pilot/{case}.csv``)
   on which every method runs;
2. from the pilot, :func:`stein_days` sets the case's days
   ``n = max(n0, max over methods of ceil((t(0.975, n0 - 1) s / halfwidth)^2))``, with
   ``s`` the method's standard deviation of 100 x profit / hindsight profit over the
   pilot days, capped at ``max_days``; equivalently ``ceil(n0 (h0 / halfwidth)^2)`` with
   ``h0`` the pilot's half-width (the summary's Student-t interval);
3. the test days are days ``0..n-1`` of the test stream
   (``results/scenarios/test/{case}.csv``; the pilot's are its first ``n0``), and every
   method runs on days ``n0..n-1`` only (:func:`extend_run`); its plans and rows are the
   pilot's followed by those.

Stein's rule fixes ``n`` from the pilot's ``s``: the interval over all ``n`` days that
the summary reports has a half-width near ``halfwidth``, a little above or below it as
the spread of the later days differs from the pilot's (at 100 pilot days and Stein's
``s`` as is, 5 of 183 (case, method) pairs ended up to 0.07 points over +-1, measured on
17 December 2026 before ``assurance``).
With ``assurance`` (stochastic.precision.assurance) ``s`` is replaced by its one-sided
upper confidence limit at that level, ``s sqrt((n0 - 1) / chi2(1 - assurance, n0 - 1))``
(Browne, 1995, Statistics in Medicine 14:1933-1940: the pilot's ``s`` underestimates
the spread about half the time, and then the final interval is wider than planned), so
that each method's final interval is within the target with about that probability
when ``n`` is large. The reports say how many (case, method) pairs meet the target.

Training days (ma_dqn_stoch's episodes, mpc_saa's futures) are checked against the first
``max_days`` days of the test stream
(:func:`~deepdispatch.stochastic.scenarios.possible_test_days`), every day that could be
a test day, so no method's setting depends on how many days the pilot asked for.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from deepdispatch.instance import Instance
from deepdispatch.stochastic.day_plans import replay_day_plans
from deepdispatch.stochastic.methods import score_method
from deepdispatch.stochastic.scenario_files import Scenarios, scenario_instance
from deepdispatch.stochastic.summary import summary_frame

__all__ = ["stein_days", "sd_inflation", "extend_run"]


def sd_inflation(days: int, assurance: float | None) -> float:
    """The factor on the days Stein's rule asks for when the pilot's standard deviation
    is replaced by its one-sided ``assurance`` upper confidence limit.

    Parameters
    ----------
    days : int
        The pilot's days the standard deviation is over.
    assurance : float or None
        The confidence level of the upper limit, in (0, 1); None: the pilot's standard
        deviation as is.

    Returns
    -------
    float
        ``(days - 1) / chi2.ppf(1 - assurance, days - 1)`` (1 for ``assurance`` None).

    Raises
    ------
    ValueError
        When ``assurance`` is neither None nor in (0, 1).
    """
    if _check_assurance(assurance) is None:
        return 1.0
    return float((days - 1) / stats.chi2.ppf(1.0 - assurance, days - 1))


def _check_assurance(assurance: float | None) -> float | None:
    if assurance is not None and not 0 < assurance < 1:
        raise ValueError(f"stein_days: assurance must be in (0, 1) or None, got {assurance}")
    return assurance


def stein_days(pilot: pd.DataFrame, halfwidth: float | None, max_days: int,
               assurance: float | None) -> dict[str, Any]:
    """A case's test days from its pilot rows (module docstring).

    Parameters
    ----------
    pilot : pandas.DataFrame
        The per-day rows of every method on the pilot's days, one case (hindsight's
        included).
    halfwidth : float or None
        The 95% CI half-width wanted, in points of % of hindsight (> 0); None: the pilot's
        days.
    max_days : int
        The most days a case can have (at least the pilot's).
    assurance : float or None
        The confidence level of the upper limit on the pilot's ``s``
        (:func:`sd_inflation`); None: Stein's rule with the pilot's ``s`` as is.

    Returns
    -------
    dict[str, Any]
        ``{case, pilot_days, days, halfwidth, assurance, max_days, capped, methods}``;
        ``methods`` maps each method but hindsight to ``{pilot_halfwidth, days_needed}``
        (NaN half-width, fewer than two days with a positive hindsight profit:
        ``max_days`` needed).

    Raises
    ------
    ValueError
        For no rows, rows of several cases, no hindsight rows, a ``halfwidth`` not > 0,
        a ``max_days`` below the pilot's days, or an ``assurance`` outside (0, 1).
    """
    if pilot.empty:
        raise ValueError("stein_days: no pilot rows")
    cases = pilot["case"].unique()
    if cases.size != 1:
        raise ValueError(f"stein_days: rows of one case expected, got {list(cases)}")
    frame = summary_frame(pilot)
    frame = frame[frame["case"] != "all"]
    hind = frame[frame["method"] == "hindsight"]
    if hind.empty:
        raise ValueError(f"stein_days: {cases[0]}: no hindsight rows in the pilot")
    n0 = int(hind["days"].iloc[0])
    if halfwidth is not None and not halfwidth > 0:
        raise ValueError(f"stein_days: halfwidth must be > 0 points or None, got {halfwidth}")
    if int(max_days) < n0:
        raise ValueError(f"stein_days: max_days {max_days} is below the pilot's {n0} days")
    _check_assurance(assurance)
    methods: dict[str, dict[str, float | int]] = {}
    for _, r in frame[frame["method"] != "hindsight"].iterrows():
        h0 = float(r["pct_hindsight_ci95"])
        valid = n0 - int(r["days_hindsight_zero"])
        if halfwidth is None:
            need = n0
        elif not math.isfinite(h0):
            need = int(max_days)
        else:  # Stein: (t s / d)^2 days with a positive hindsight, scaled to all days
            need_valid = math.ceil(valid * (h0 / halfwidth) ** 2 * sd_inflation(valid, assurance)
                                   - 1e-9)
            need = math.ceil(need_valid * n0 / valid - 1e-9)
        methods[str(r["method"])] = {"pilot_halfwidth": h0, "days_needed": int(need)}
    wanted = max([n0, *(m["days_needed"] for m in methods.values())])
    return {"case": str(cases[0]), "pilot_days": n0, "days": int(min(wanted, int(max_days))),
            "halfwidth": halfwidth, "assurance": assurance, "max_days": int(max_days),
            "capped": bool(wanted > int(max_days)), "methods": methods}


def extend_run(method: str, mean: Instance, test: Scenarios, pilot: Scenarios, *,
               pilot_plan: str | Path, pilot_rows: pd.DataFrame, placement: np.ndarray,
               out_plan: str | Path, **score: Any) -> pd.DataFrame:
    """One method's plans and rows on all test days: the pilot's, then the method run on
    the days after the pilot's.

    The written file is replayed day by day and must reproduce every row's profit.

    Parameters
    ----------
    method : str
        The method.
    mean : Instance
        The case's mean instance.
    test : Scenarios
        All test days; the pilot's days must be its first days.
    pilot : Scenarios
        The pilot's days.
    pilot_plan : str or Path
        The method's plan file on the pilot's days.
    pilot_rows : pandas.DataFrame
        The method's rows on the pilot's days (scenarios 0..pilot's count - 1).
    placement : numpy.ndarray
        (N,) vertiport ids every day starts from.
    out_plan : str or Path
        Where the plan file of all test days is written; parent folders are created.
    **score : Any
        :func:`~deepdispatch.stochastic.methods.score_method`'s settings for the days after
        the pilot's (numbered from the pilot's count).

    Returns
    -------
    pandas.DataFrame
        The rows of every day.

    Raises
    ------
    ValueError
        When the pilot's days are not the first of ``test`` or its rows do not cover its
        days.
    RuntimeError
        When the written file does not replay to the rows' profits.
    """
    n0, n = len(pilot), len(test)
    if n < n0 or not np.array_equal(test.demand[:n0], pilot.demand):
        raise ValueError(f"{test.source}: its first {n0} days are not the pilot's ({pilot.source})")
    if sorted(pilot_rows["scenario"].tolist()) != list(range(n0)):
        raise ValueError(f"{method} on {mean.case}: pilot rows cover scenarios "
                         f"{sorted(set(pilot_rows['scenario']))[:10]}..., expected 0..{n0 - 1}")
    out_plan = Path(out_plan)
    out_plan.parent.mkdir(parents=True, exist_ok=True)
    if n == n0:
        shutil.copyfile(pilot_plan, out_plan)
        out = pilot_rows.reset_index(drop=True)
        out["seed"] = out["seed"].astype("Int64")
        return out
    more = Scenarios(demand=test.demand[n0:], source=f"{test.source} (days {n0}..{n - 1})")
    part = out_plan.with_name(out_plan.stem + ".more.csv")
    rows = score_method(method, mean, more, placement, part, first=n0, **score)
    body = part.read_text().split("\n", 1)[1]
    out_plan.write_text(Path(pilot_plan).read_text() + body)
    part.unlink()
    allrows = pd.concat([pilot_rows[rows.columns], rows], ignore_index=True)
    allrows["seed"] = allrows["seed"].astype("Int64")
    days = [scenario_instance(mean, test.demand[s], s) for s in range(n)]
    reports = replay_day_plans(out_plan, days)
    profit = allrows.set_index("scenario")["profit"]
    bad = [s for s, r in reports.items() if not r.ok or abs(r.profit - profit.loc[s]) >= 0.005]
    if bad or len(reports) != n:
        raise RuntimeError(f"{out_plan}: {method} plans do not replay on scenario(s) {bad[:5]} "
                           f"({len(reports)} of {n} days)")
    return allrows
