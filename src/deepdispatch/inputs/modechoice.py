"""Mode choice: a conditional (McFadden) logit over car, transit and eVTOL.

Utility of mode m for a one-way commute trip of a worker of income class c::

    V_m = ASC_m + b_cost[c] * cost_m + b_ivt * ivt_m + b_ovt * ovt_m + b_xfer * transfers_m

cost in dollars per trip, ivt / ovt = in-vehicle / out-of-vehicle time in minutes,
transfers per trip. Shares are the logit probabilities exp(V_m) / sum exp(V).

Coefficients (``demand.modechoice.coefficients``):

- ``estimate`` (default): estimated by maximum likelihood (statsmodels
  ``ConditionalLogit``, one group per traveller) on statsmodels' bundled ``modechoice``
  data (Greene & Hensher travel mode choice, 210 travellers choosing air, train, bus or car;
  cost ``invc`` in dollars, in-vehicle time ``invt`` and terminal time ``ttme`` in minutes,
  household income ``hinc``). The cost coefficient is estimated separately for the three
  household-income tertiles of that sample (low, mid, high), which gives values of time
  by income class. Terminal time is the out-of-vehicle time. Standard errors come from the
  inverse Hessian.
- ``config``: the coefficient values written in config, with their citation.

Transfer: the estimation data have no transfers, so a transfer enters as
``transfer_penalty_ovt_minutes`` of out-of-vehicle time, b_xfer = b_ovt * that (assumption
in config). Alternative-specific constants are *not* transferred from the estimation sample
(intercity travel in Australia; its air and rail constants describe that market, not Bay
Area commuting): the applied ASCs are the config values ``applied_asc`` (default 0, i.e.
only level-of-service and income effects transfer). Dollar amounts of the estimation data
are applied at face value. All of this is documented in config/README.md.

County income class: each county's median household income (Census SAIPE 2018, shipped in
``resources/county_context.csv``) is classed low / mid / high by the thresholds in config;
a commuter's class is that of the residence county.
"""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from .common import InputError

__all__ = [
    "MODES",
    "CLASSES",
    "estimate_coefficients",
    "config_coefficients",
    "values_of_time",
    "income_classes",
    "trip_attributes",
    "mode_shares",
]

log = logging.getLogger("deepdispatch.inputs.modechoice")

MODES = ("car", "transit", "evtol")
CLASSES = ("low", "mid", "high")
ESTIMATION_SOURCE = (
    "estimated: statsmodels.datasets.modechoice (Greene & Hensher travel mode choice, "
    "210 travellers x 4 modes), statsmodels ConditionalLogit"
)


def estimate_coefficients() -> pd.DataFrame:
    """Estimate the conditional logit.

    Returns
    -------
    pandas.DataFrame
        One row per term: term, coef, se, z, p, source, note; ``attrs`` holds the
        log-likelihood (``loglik``) and the travellers (``n_obs``). Terms: asc_air,
        asc_train, asc_bus (car is the reference), ivt_per_min, ovt_per_min,
        cost_per_usd_low / _mid / _high (by household-income tertile of the sample).
    """
    # local: statsmodels, about 4 s to import, only the mode-choice fit needs it
    import statsmodels.api as sm
    from statsmodels.discrete.conditional_models import ConditionalLogit

    d = sm.datasets.modechoice.load_pandas().data
    hinc = d.groupby("individual")["hinc"].first()
    q1, q2 = np.quantile(hinc.to_numpy(), [1 / 3, 2 / 3])
    cls = np.where(d["hinc"] < q1, 0, np.where(d["hinc"] < q2, 1, 2))
    X = pd.DataFrame(
        {
            "asc_air": (d["mode"] == 1).astype(float),
            "asc_train": (d["mode"] == 2).astype(float),
            "asc_bus": (d["mode"] == 3).astype(float),
            "ivt_per_min": d["invt"].astype(float),
            "ovt_per_min": d["ttme"].astype(float),
        }
    )
    for i, c in enumerate(CLASSES):
        X[f"cost_per_usd_{c}"] = d["invc"].astype(float) * (cls == i)
    res = ConditionalLogit(d["choice"].astype(float), X,
                           groups=d["individual"]).fit(method="bfgs", maxiter=2000, disp=0)
    notes = {
        "cost_per_usd_low": f"household income < {q1:g} (x $1000, sample tertile)",
        "cost_per_usd_mid": f"{q1:g} <= household income < {q2:g}",
        "cost_per_usd_high": f"household income >= {q2:g}",
        "ovt_per_min": "terminal waiting time (ttme)",
        "ivt_per_min": "in-vehicle time (invt)",
    }
    out = pd.DataFrame(
        {
            "term": X.columns,
            "coef": res.params.to_numpy(),
            "se": res.bse.to_numpy(),
            "z": res.tvalues.to_numpy(),
            "p": res.pvalues.to_numpy(),
        }
    )
    out["source"] = ESTIMATION_SOURCE
    out["note"] = [notes.get(t, "not applied (market-specific constant)") for t in X.columns]
    out.attrs["loglik"] = float(res.llf)
    out.attrs["n_obs"] = int(hinc.size)
    log.info("mode choice estimated on %d travellers, log-likelihood %.2f", hinc.size, res.llf)
    return out


def config_coefficients(cfg: dict) -> pd.DataFrame:
    """Coefficient table from config values.

    Parameters
    ----------
    cfg : dict
        ``demand.modechoice.coefficients``: ``values`` (term -> number) and ``citation``.

    Returns
    -------
    pandas.DataFrame
        The table of :func:`estimate_coefficients` for the applied terms (ivt_per_min,
        ovt_per_min, cost_per_usd of each class), se, z and p NaN, the citation as source.

    Raises
    ------
    InputError
        When a term or the citation is missing.
    """
    vals = cfg.get("values") or {}
    need = ["ivt_per_min", "ovt_per_min"] + [f"cost_per_usd_{c}" for c in CLASSES]
    missing = [t for t in need if t not in vals]
    if missing:
        raise InputError(f"demand.modechoice.coefficients.values: missing term(s) {missing}")
    if not cfg.get("citation"):
        raise InputError("demand.modechoice.coefficients.citation: config coefficients "
                         "need a citation")
    return pd.DataFrame(
        {"term": need, "coef": [float(vals[t]) for t in need], "se": np.nan, "z": np.nan,
         "p": np.nan, "source": cfg["citation"], "note": "config"}
    )  # fmt: skip


def _coef(table: pd.DataFrame) -> dict[str, float]:
    return dict(zip(table["term"], table["coef"], strict=True))


def values_of_time(table: pd.DataFrame) -> pd.DataFrame:
    """Values of time by income class, $/h: 60 * b_time / b_cost[c] for in- and out-of-vehicle.

    Parameters
    ----------
    table : pandas.DataFrame
        A coefficient table (term, coef).

    Returns
    -------
    pandas.DataFrame
        One row per income class: income_class, cost_per_usd, vot_ivt_usd_per_h,
        vot_ovt_usd_per_h.

    Raises
    ------
    InputError
        When a cost coefficient is not negative.
    """
    b = _coef(table)
    rows = []
    for c in CLASSES:
        bc = b[f"cost_per_usd_{c}"]
        if bc >= 0:
            raise InputError(f"mode-choice coefficient cost_per_usd_{c} = {bc:g} must be negative")
        rows.append(
            {
                "income_class": c,
                "cost_per_usd": bc,
                "vot_ivt_usd_per_h": 60 * b["ivt_per_min"] / bc,
                "vot_ovt_usd_per_h": 60 * b["ovt_per_min"] / bc,
            }
        )
    return pd.DataFrame(rows)


def complete_incomes(context: pd.DataFrame, other: pd.DataFrame, counties: list[str], where: str,
                     ) -> tuple[pd.DataFrame, dict | None]:
    """``context`` with a row for every county of ``counties`` it lacks, from ``other``.

    The added incomes are ``other``'s rescaled to ``context``'s level by the mean ratio
    context / other over the counties both have.

    Parameters
    ----------
    context : pandas.DataFrame
        fips, median_household_income_usd: SAIPE 2018.
    other : pandas.DataFrame
        The same columns, another vintage: ACS 2014-2018.
    counties : list of str
        The network's counties.
    where : str
        ``other``'s file, named by the errors and the record.

    Returns
    -------
    pandas.DataFrame
        ``context`` with the added rows.
    dict or None
        The record of the rescaling (counties, source, ratio, matched_on, income); None
        when nothing was missing.

    Raises
    ------
    InputError
        Naming ``where`` when a missing county is not in ``other`` or the two share no
        county.
    """
    have = set(context["fips"].astype(str))
    missing = [c for c in dict.fromkeys(map(str, counties)) if c not in have]
    if not missing:
        return context, None
    o = (other.assign(fips=other["fips"].astype(str))
         .set_index("fips")["median_household_income_usd"])
    absent = [c for c in missing if c not in o.index]
    if absent:
        raise InputError(f"{where}: no row for county {absent[0]} (field "
                         "'median_household_income_usd')")
    c = (context.assign(fips=context["fips"].astype(str))
         .set_index("fips")["median_household_income_usd"])
    both = [f for f in c.index if f in o.index]
    if not both:
        raise InputError(f"{where}: shares no county with the SAIPE table, so its level "
                         "cannot be matched")
    ratio = float((c.loc[both] / o.loc[both]).mean())
    added = pd.DataFrame({
        "fips": missing,
        "median_household_income_usd": (o.loc[missing] * ratio).round().to_numpy(),
    })
    record = {"counties": missing, "source": where, "ratio": round(ratio, 6), "matched_on": both,
              "income": dict(zip(missing, map(float, added["median_household_income_usd"]),
                                 strict=True))}
    return pd.concat([context, added], ignore_index=True), record


def income_classes(context: pd.DataFrame, thresholds: dict, where: str,
                   counties: list[str] | None = None) -> dict[str, str]:
    """County FIPS -> income class from its median household income ($/yr).

    Parameters
    ----------
    context : pandas.DataFrame
        fips, median_household_income_usd.
    thresholds : dict
        ``{low_below: x, high_at_or_above: y}`` in dollars per year.
    where : str
        ``context``'s file, named by the errors.
    counties : list of str, optional
        The network's, each of which must have a row.

    Returns
    -------
    dict[str, str]
        County FIPS -> ``low``, ``mid`` or ``high``.

    Raises
    ------
    InputError
        When low_below > high_at_or_above, an income is missing or <= 0, or a county of
        ``counties`` has no row (naming it).
    """
    lo, hi = float(thresholds["low_below"]), float(thresholds["high_at_or_above"])
    if not lo <= hi:
        raise InputError("demand.modechoice.income_classes: low_below must be <= high_at_or_above")
    out = {}
    for i, r in context.iterrows():
        inc = r["median_household_income_usd"]
        if pd.isna(inc) or inc <= 0:
            raise InputError(f"{where}: field 'median_household_income_usd' on row "
                             f"{i + 1} is '{inc}'")
        out[str(r["fips"])] = "low" if inc < lo else ("high" if inc >= hi else "mid")
    missing = [c for c in (counties or []) if str(c) not in out]
    if missing:
        raise InputError(f"{where}: no row for county {missing[0]} (field "
                         "'median_household_income_usd'); the mode-choice model classes every "
                         "county of the network by its income")
    return out


def trip_attributes(miles: float, att: dict, fare_per_mile: float,
                    cruise_mph: float) -> dict[str, dict[str, float]]:
    """One-way trip attributes per mode for a vertiport-to-vertiport distance ``miles``.

    Parameters
    ----------
    miles : float
        The vertiport-to-vertiport distance; the eVTOL flies it.
    att : dict
        ``demand.modechoice.attributes``; car and transit travel the road distance
        ``road_circuity * miles``.
    fare_per_mile : float
        The eVTOL fare per passenger mile, dollars.
    cruise_mph : float
        The eVTOL's cruise speed.

    Returns
    -------
    dict[str, dict[str, float]]
        Mode -> {cost_usd, ivt_min, ovt_min, transfers}.
    """
    road = att["road_circuity"] * miles
    car, tr, ev = att["car"], att["transit"], att["evtol"]
    return {
        "car": {
            "cost_usd": car["cost_per_mile_usd"] * road,
            "ivt_min": 60.0 * road / car["speed_mph"],
            "ovt_min": car["ovt_min"],
            "transfers": 0.0,
        },
        "transit": {
            "cost_usd": tr["fare_usd"],
            "ivt_min": 60.0 * road / tr["speed_mph"],
            "ovt_min": (tr["access_egress_min"] + tr["wait_min"]
                        + tr["transfers"] * tr["transfer_wait_min"]),
            "transfers": float(tr["transfers"]),
        },
        "evtol": {
            "cost_usd": fare_per_mile * miles,
            "ivt_min": 60.0 * miles / cruise_mph,
            "ovt_min": ev["access_egress_min"] + ev["processing_min"],
            "transfers": 0.0,
        },
    }


def mode_shares(
    pairs: pd.DataFrame,
    coefficients: pd.DataFrame,
    county_class: dict[str, str],
    *,
    att: dict,
    applied_asc: dict[str, float],
    transfer_penalty_ovt_minutes: float,
    fare_per_mile: float,
    cruise_mph: float,
) -> pd.DataFrame:
    """Shares per county pair.

    Parameters
    ----------
    pairs : pandas.DataFrame
        residence_fips, workplace_fips, miles (one row each).
    coefficients : pandas.DataFrame
        A coefficient table (term, coef).
    county_class : dict[str, str]
        County FIPS -> income class (:func:`income_classes`); the residence county's class
        applies.
    att : dict
        ``demand.modechoice.attributes`` (:func:`trip_attributes`).
    applied_asc : dict[str, float]
        Mode -> alternative-specific constant; a mode without one gets 0.
    transfer_penalty_ovt_minutes : float
        A transfer's out-of-vehicle minutes, b_xfer = b_ovt * that.
    fare_per_mile : float
        The eVTOL fare per passenger mile, dollars.
    cruise_mph : float
        The eVTOL's cruise speed.

    Returns
    -------
    pandas.DataFrame
        One row per pair: the pair, its income class, miles, each mode's attributes,
        utility and share.
    """
    b = _coef(coefficients)
    b_xfer = b["ovt_per_min"] * transfer_penalty_ovt_minutes
    rows = []
    for _, p in pairs.iterrows():
        cls = county_class[str(p["residence_fips"])]
        a = trip_attributes(float(p["miles"]), att, fare_per_mile, cruise_mph)
        v = {
            m: applied_asc.get(m, 0.0)
            + b[f"cost_per_usd_{cls}"] * a[m]["cost_usd"]
            + b["ivt_per_min"] * a[m]["ivt_min"]
            + b["ovt_per_min"] * a[m]["ovt_min"]
            + b_xfer * a[m]["transfers"]
            for m in MODES
        }
        vmax = max(v.values())
        e = {m: np.exp(v[m] - vmax) for m in MODES}
        tot = sum(e.values())
        row = {"residence_fips": p["residence_fips"], "workplace_fips": p["workplace_fips"],
               "income_class": cls, "miles": float(p["miles"])}  # fmt: skip
        for m in MODES:
            for k, x in a[m].items():
                row[f"{m}_{k}"] = x
            row[f"{m}_utility"] = v[m]
        for m in MODES:
            row[f"share_{m}"] = e[m] / tot
        rows.append(row)
    return pd.DataFrame(rows)
