"""County-to-county commute flows (SPEC section 5), residence -> workplace, workers per day.

Two sources write the same table (columns ``residence_fips, workplace_fips, commuters,
moe90, source``), restricted to the study counties:

- ``lodes2019``: LEHD LODES 2019 origin-destination file ``ca_od_main_JT00_2019.csv.gz``
  (all jobs, JT00; residence and workplace both in California). Block pairs are summed to
  county pairs on ``S000``; a county is the first 5 characters of the 15-character
  geocode, which is read as a *string* and must be exactly 15 digits (a reader that parses
  geocodes as integers drops California's leading 0 - such a file is rejected, not
  silently re-padded). LODES counts jobs, so a worker with two jobs counts twice.
- ``acs2009_2013``: the embedded offline default, U.S. Census Bureau Table 1 (ACS 2009-2013
  5-year) residence county to workplace county flows, shipped as
  ``resources/acs_2009_2013_county_flows.csv`` with 90% margins of error.

``auto`` tries the LODES download (short timeout) and falls back to the embedded table,
logging a WARNING that says which source was used and why.
"""

from __future__ import annotations

import gzip
import logging
from pathlib import Path

import pandas as pd

from .common import InputError, download, read_table

__all__ = ["LODES_COLUMNS", "read_lodes", "read_acs", "acs_counties", "validate_flows",
           "FLOW_COLUMNS"]

log = logging.getLogger("deepdispatch.inputs.flows")

LODES_COLUMNS = [
    "w_geocode", "h_geocode", "S000", "SA01", "SA02", "SA03",
    "SE01", "SE02", "SE03", "SI01", "SI02", "SI03", "createdate",
]  # fmt: skip
FLOW_COLUMNS = ["residence_fips", "workplace_fips", "commuters", "moe90", "source"]


def read_lodes(path: str | Path, counties: list[str], chunksize: int = 500_000) -> pd.DataFrame:
    """Aggregate a LODES OD file (csv or csv.gz) to county pairs among ``counties``.

    Parameters
    ----------
    path : str or Path
        The LODES OD file.
    counties : list of str
        The study counties, 5-digit FIPS.
    chunksize : int, default 500_000
        Rows read at a time.

    Returns
    -------
    pandas.DataFrame
        The flows table (:data:`FLOW_COLUMNS`), every ordered pair of ``counties``
        (missing pairs 0 commuters), source ``lodes2019``.

    Raises
    ------
    InputError
        Naming the file and field for a missing file or column, a geocode that is not 15
        digits (e.g. a dropped leading zero), or a negative / non-integer ``S000``.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: LODES file not found")
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as f:
        header = f.readline().strip().split(",")
    missing = [c for c in ("w_geocode", "h_geocode", "S000") if c not in header]
    if missing:
        raise InputError(f"{path}: LODES file is missing column(s) {missing}; header is {header}")
    wanted = set(counties)
    parts = []
    reader = pd.read_csv(
        path,
        usecols=["w_geocode", "h_geocode", "S000"],
        dtype={"w_geocode": str, "h_geocode": str, "S000": "Int64"},
        chunksize=chunksize,
    )
    row0 = 0
    for chunk in reader:
        for col in ("w_geocode", "h_geocode"):
            bad = ~chunk[col].fillna("").str.fullmatch(r"\d{15}")
            if bad.any():
                i = int(bad.to_numpy().nonzero()[0][0])
                raise InputError(
                    f"{path}: field '{col}' on data row {row0 + i + 1} is "
                    f"'{chunk[col].iloc[i]}', not a 15-digit block geocode "
                    "(leading zero dropped?)"
                )
        s = chunk["S000"]
        if s.isna().any() or (s < 0).any():
            i = int((s.isna() | (s < 0)).to_numpy().nonzero()[0][0])
            raise InputError(f"{path}: field 'S000' on data row {row0 + i + 1} is '{s.iloc[i]}', "
                             "expected a count >= 0")
        row0 += len(chunk)
        res = chunk["h_geocode"].str[:5]
        work = chunk["w_geocode"].str[:5]
        keep = res.isin(wanted) & work.isin(wanted)
        if keep.any():
            parts.append(
                pd.DataFrame({"residence_fips": res[keep], "workplace_fips": work[keep],
                              "commuters": s[keep].astype("int64")})
            )
    if parts:
        agg = pd.concat(parts).groupby(["residence_fips", "workplace_fips"],
                                       as_index=False)["commuters"].sum()
    else:
        agg = pd.DataFrame(columns=["residence_fips", "workplace_fips", "commuters"])
    full = _complete(agg, counties)
    full["moe90"] = pd.NA
    full["source"] = "lodes2019"
    return validate_flows(full[FLOW_COLUMNS], str(path), counties)


def read_acs(path: str | Path, counties: list[str]) -> pd.DataFrame:
    """The embedded ACS 2009-2013 county flows, restricted to ``counties``.

    Parameters
    ----------
    path : str or Path
        The shipped table (residence_fips, workplace_fips, workers, moe90).
    counties : list of str
        The study counties, 5-digit FIPS.

    Returns
    -------
    pandas.DataFrame
        The flows table (:data:`FLOW_COLUMNS`), every ordered pair of ``counties``
        (missing pairs 0 commuters), source ``acs2009_2013``.
    """
    df = read_table(
        path,
        ["residence_fips", "workplace_fips", "workers", "moe90"],
        dtype={"residence_fips": str, "workplace_fips": str},
    )
    df = df.rename(columns={"workers": "commuters"})
    df = validate_flows(df.assign(source="acs2009_2013"), str(path), counties, column="workers")
    keep = df["residence_fips"].isin(counties) & df["workplace_fips"].isin(counties)
    return _complete(df[keep], counties,
                     fill={"moe90": pd.NA, "source": "acs2009_2013"})[FLOW_COLUMNS]


def acs_counties(path: str | Path) -> list[str]:
    """The counties the embedded ACS table has flows of (as residence or workplace).

    Parameters
    ----------
    path : str or Path
        The shipped table.

    Returns
    -------
    list of str
        Their 5-digit FIPS, sorted.
    """
    df = read_table(path, ["residence_fips", "workplace_fips"],
                    dtype={"residence_fips": str, "workplace_fips": str})
    return sorted(set(df["residence_fips"]) | set(df["workplace_fips"]))


def _complete(df: pd.DataFrame, counties: list[str], fill: dict | None = None) -> pd.DataFrame:
    """All ordered county pairs (including intra-county), missing pairs with 0 commuters."""
    idx = pd.MultiIndex.from_product([counties, counties],
                                     names=["residence_fips", "workplace_fips"])
    out = df.set_index(["residence_fips", "workplace_fips"]).reindex(idx).reset_index()
    out["commuters"] = out["commuters"].fillna(0).astype("int64")
    for k, v in (fill or {}).items():
        out[k] = out[k].fillna(v) if k in out else v
    return out


def validate_flows(df: pd.DataFrame, where: str, counties: list[str],
                   column: str = "commuters") -> pd.DataFrame:
    """Check a flows table: 5-digit FIPS strings, integer counts >= 0, no duplicate pairs.

    A county of ``counties`` without any flow is logged as a WARNING.

    Parameters
    ----------
    df : pandas.DataFrame
        The table: residence_fips, workplace_fips, commuters.
    where : str
        What the errors name (the file).
    counties : list of str
        The study counties, 5-digit FIPS.
    column : str, default "commuters"
        The counts' column name in the file, for the errors.

    Returns
    -------
    pandas.DataFrame
        A copy of ``df``, commuters as int64.

    Raises
    ------
    InputError
        When a FIPS code is not 5 digits, a count is not an integer >= 0, or a county pair
        is duplicated.
    """
    for col in ("residence_fips", "workplace_fips"):
        bad = ~df[col].astype(str).str.fullmatch(r"\d{5}")
        if bad.any():
            i = int(bad.to_numpy().nonzero()[0][0])
            raise InputError(f"{where}: field '{col}' on row {i + 1} is '{df[col].iloc[i]}', not a "
                             "5-digit FIPS code")
    c = pd.to_numeric(df["commuters"], errors="coerce")
    bad = c.isna() | (c < 0) | (c != c.round())
    if bad.any():
        i = int(bad.to_numpy().nonzero()[0][0])
        raise InputError(f"{where}: field '{column}' on row {i + 1} is "
                         f"'{df['commuters'].iloc[i]}', expected an integer count >= 0")
    dup = df.duplicated(["residence_fips", "workplace_fips"])
    if dup.any():
        i = int(dup.to_numpy().nonzero()[0][0])
        raise InputError(f"{where}: duplicate county pair on row {i + 1}")
    present = set(df["residence_fips"]) | set(df["workplace_fips"])
    absent = [x for x in counties if x not in present]
    if absent:
        log.warning("%s: no flows at all for county %s", where, absent)
    out = df.copy()
    out["commuters"] = c.astype("int64")
    return out


def build_flows(
    source: str,
    counties: list[str],
    acs_path: str | Path,
    lodes_path: str | Path | None = None,
    lodes_url: str | None = None,
    download_dest: str | Path | None = None,
    timeout_s: float = 5.0,
) -> tuple[pd.DataFrame, str]:
    """Flows from the configured ``source``.

    - ``lodes2019``: read ``lodes_path`` (downloaded by the retrieve rule); errors propagate.
    - ``acs2009_2013``: the embedded table.
    - ``auto``: use ``lodes_path`` if it exists, else try one download of ``lodes_url`` to
      ``download_dest`` with ``timeout_s``; on any network failure fall back to the
      embedded table. Bad *content* of a LODES file is never silently replaced.

    Parameters
    ----------
    source : str
        ``lodes2019``, ``acs2009_2013`` or ``auto`` (``demand.flows.source``).
    counties : list of str
        The study counties, 5-digit FIPS.
    acs_path : str or Path
        The embedded ACS table.
    lodes_path : str or Path, optional
        The LODES file, if downloaded; ``lodes2019`` needs it.
    lodes_url : str, optional
        Where ``auto`` downloads the LODES file from.
    download_dest : str or Path, optional
        Where ``auto`` writes the download.
    timeout_s : float, default 5.0
        Timeout of the download's connection and each read, seconds.

    Returns
    -------
    pandas.DataFrame
        The flows table (:data:`FLOW_COLUMNS`).
    str
        A sentence naming the source used (and, for an ``auto`` fallback, why).

    Raises
    ------
    InputError
        When the source is unknown, ``lodes2019`` has no file, or a table is unusable.
    """
    if source == "lodes2019":
        if lodes_path is None:
            raise InputError("demand.flows.source: lodes2019 needs the downloaded LODES file")
        return read_lodes(lodes_path, counties), f"flows: lodes2019 from {lodes_path}"
    if source == "acs2009_2013":
        return (read_acs(acs_path, counties),
                f"flows: acs2009_2013 (embedded {Path(acs_path).name}, as configured)")
    if source != "auto":
        raise InputError(f"demand.flows.source: unknown source '{source}'")
    if lodes_path is not None and Path(lodes_path).exists():
        return (read_lodes(lodes_path, counties),
                f"flows: auto -> lodes2019 from existing {lodes_path}")
    reason = "no download URL configured"
    if lodes_url and download_dest is not None:
        try:
            download(lodes_url, download_dest, timeout_s)
            return (read_lodes(download_dest, counties),
                    f"flows: auto -> lodes2019 downloaded from {lodes_url}")
        except OSError as exc:
            reason = (f"download of {lodes_url} failed within {timeout_s:g} s "
                      f"({type(exc).__name__}: {exc})")
    msg = f"flows: auto -> offline embedded ACS 2009-2013 ({Path(acs_path).name}) because {reason}"
    return read_acs(acs_path, counties), msg
