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


def write_provenance(path: str | Path, *, name: str, requested: str, used: list[str], message: str) -> None:
    """Record that input ``name`` was asked for ``requested`` and built from ``used``."""
    Path(path).write_text(
        json.dumps({"input": name, "requested": requested, "used": used, "message": message}, indent=1) + "\n"
    )


def inputs_metadata(
    provenance_files: list[str | Path],
    coefficients_csv: str | Path,
    price_by_step_csv: str | Path,
    suppliers: dict[str, dict[str, Any]],
) -> dict[str, Any]:
    """The metadata dict: data sources used, tariff values present and missing, deviations.

    suppliers: the ``prices.suppliers`` config section (periods with ``price_per_kwh``).
    """
    sources: dict[str, Any] = {}
    for p in provenance_files:
        rec = json.loads(Path(p).read_text())
        sources[rec["input"]] = {k: rec[k] for k in ("requested", "used", "message")}
    coef = pd.read_csv(coefficients_csv)
    sources["mode choice coefficients"] = {"used": sorted(coef["source"].dropna().unique().tolist())}
    sources["network"] = {
        "used": [f"airportsdata {version('airportsdata')} coordinates; pyproj {version('pyproj')} WGS84 geodesic distances"]
    }

    prices = pd.read_csv(price_by_step_csv)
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
    n_min, n_max = int(prices["n_suppliers"].min()), int(prices["n_suppliers"].max())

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
    return {
        "data_sources": sources,
        "tariffs": tariffs,
        "missing": missing,
        "suppliers_with_price_per_step": {"min": n_min, "max": n_max},
        "deviations": deviations,
    }
