"""Provenance of the inputs stage: which source each input actually used.

Each build script that can choose between a primary download and an embedded fallback
writes a small provenance JSON beside its table (:func:`write_provenance`);
:func:`inputs_metadata` gathers them with the mode-choice and tariff facts into
``results/inputs/metadata.json``, which the report's reproduction notes render.
"""

from __future__ import annotations

import json
from importlib.metadata import version
from pathlib import Path
from typing import Any

import pandas as pd

__all__ = ["write_provenance", "inputs_metadata"]


def write_provenance(path: str | Path, *, name: str, requested: str, used: list[str],
                     message: str) -> None:
    """Record that input ``name`` was asked for ``requested`` and built from ``used``.

    Parameters
    ----------
    path : str or Path
        The provenance JSON to write.
    name : str
        The input.
    requested : str
        The configured source (``auto`` or a named one).
    used : list of str
        The sources it was built from.
    message : str
        The sentence naming the source used (and, for a fallback, why).
    """
    Path(path).write_text(
        json.dumps({"input": name, "requested": requested, "used": used, "message": message},
                   indent=1) + "\n"
    )


def inputs_metadata(
    provenance_files: list[str | Path],
    coefficients_csv: str | Path,
    price_by_step_csv: str | Path,
    suppliers: dict[str, dict[str, Any]],
    gravity_json: str | Path | None = None,
    incomes_json: str | Path | None = None,
    network: str = "study",
) -> dict[str, Any]:
    """The metadata dict: data sources used, tariff values present and missing, deviations,
    and the network's extrapolations.

    Parameters
    ----------
    provenance_files : list of str or Path
        The build scripts' provenance JSONs (:func:`write_provenance`).
    coefficients_csv : str or Path
        The mode-choice coefficients table (its ``source`` column).
    price_by_step_csv : str or Path
        The price table per bin (its ``n_suppliers`` column).
    suppliers : dict[str, dict[str, Any]]
        The ``prices.suppliers`` config section (periods with ``price_per_kwh``).
    gravity_json : str or Path, optional
        The flows rule's gravity-model record (null when every county pair has published
        flows).
    incomes_json : str or Path, optional
        The mode-choice rule's rescaled-income record (null when every county has a SAIPE
        income).
    network : str, default "study"
        The network's name (``study``, ``scale``).

    Returns
    -------
    dict[str, Any]
        network, extrapolations, data_sources, tariffs, missing,
        suppliers_with_price_per_step (min, max) and deviations. Each non-null record
        becomes one entry of ``extrapolations``: what was modelled rather than observed,
        and from what.
    """
    sources = _data_sources(provenance_files, coefficients_csv)
    prices = pd.read_csv(price_by_step_csv)
    tariffs, missing = _tariffs(suppliers)
    n_min, n_max = int(prices["n_suppliers"].min()), int(prices["n_suppliers"].max())
    deviations = _deviations(sources, missing, n_min, n_max)
    extrapolations = _extrapolations(gravity_json, incomes_json)
    for e in extrapolations:
        deviations.append(f"EXTRAPOLATION {e['input']} of {', '.join(e['counties'])}: "
                          f"{e['method']}")
    return {
        "network": network,
        "extrapolations": extrapolations,
        "data_sources": sources,
        "tariffs": tariffs,
        "missing": missing,
        "suppliers_with_price_per_step": {"min": n_min, "max": n_max},
        "deviations": deviations,
    }


def _data_sources(provenance_files: list[str | Path],
                  coefficients_csv: str | Path) -> dict[str, Any]:
    """Each input's source: the provenance records, the mode-choice coefficients' sources and
    the network's libraries."""
    sources: dict[str, Any] = {}
    for p in provenance_files:
        rec = json.loads(Path(p).read_text())
        sources[rec["input"]] = {k: rec[k] for k in ("requested", "used", "message")}
    coef = pd.read_csv(coefficients_csv)
    sources["mode choice coefficients"] = {
        "used": sorted(coef["source"].dropna().unique().tolist())}
    sources["network"] = {
        "used": [f"airportsdata {version('airportsdata')} coordinates; pyproj {version('pyproj')} "
                 "WGS84 geodesic distances"]
    }
    return sources


def _tariffs(suppliers: dict[str, dict[str, Any]]) -> tuple[dict[str, Any], list[str]]:
    """Each supplier's tariff facts, and the suppliers that lack a price of some period."""
    tariffs: dict[str, Any] = {}
    missing: list[str] = []
    for key, sup in suppliers.items():
        values = [p.get("price_per_kwh") for p in sup.get("periods", [])]
        has = bool(values) and all(v is not None for v in values)
        tariffs[key] = {
            "supplier": sup.get("supplier"),
            "status": sup.get("status"),
            "effective_date": sup.get("effective_date"),
            "prices_present": has,
        }
        if not has:
            missing.append(f"{sup.get('supplier', key)} ({key}): {sup.get('status', 'no prices')}")
    return tariffs, missing


def _deviations(sources: dict[str, Any], missing: list[str], n_min: int,
                n_max: int) -> list[str]:
    """The deviations of the sources (a fallback's message, no source recorded) and of the
    electricity price (suppliers without prices)."""
    deviations = []
    for name, rec in sources.items():
        used = rec.get("used", [])
        if rec.get("requested") == "auto" and rec.get("message"):
            deviations.append(f"{name}: {rec['message']}")
        elif not used:
            deviations.append(f"{name}: no source recorded")
    if missing:
        deviations.append(
            f"electricity price: mean over {n_min}..{n_max} supplier(s) with a price in force; "
            f"missing: {'; '.join(missing)}"
        )
    return deviations


def _extrapolations(gravity_json: str | Path | None,
                    incomes_json: str | Path | None) -> list[dict[str, Any]]:
    """One entry per non-null record of the gravity model and of the rescaled incomes."""
    extrapolations = []
    grav = json.loads(Path(gravity_json).read_text()) if gravity_json is not None else None
    if grav:
        c = grav["coef"]
        extrapolations.append({
            "input": "commute flows",
            "counties": grav["modelled_counties"],
            "method": f"gravity model {grav['model']}, fitted to the {grav['pairs']} published "
                      f"flows among {', '.join(grav['fitted_on'])} (pseudo-R^2 "
                      f"{grav['pseudo_r2']:.3f}); county populations from {grav['population']}",
            "coefficients": c,
            "modelled_pairs": grav["modelled_pairs"],
        })
    inc = json.loads(Path(incomes_json).read_text()) if incomes_json is not None else None
    if inc:
        extrapolations.append({
            "input": "median household income (mode choice's income class)",
            "counties": inc["counties"],
            "method": f"{Path(inc['source']).name} (ACS 2014-2018) x {inc['ratio']}, the mean "
                      f"SAIPE 2018 / ACS ratio of {', '.join(inc['matched_on'])}",
            "income": inc.get("income"),
        })
    return extrapolations
