"""Departure-time curves: share of home->work and work->home departures per 30-min bin.

Output table: one row per bin of the day (``bin`` 0..47, ``start`` "HH:MM"), columns
``home_to_work`` and ``work_to_home``, each summing to 1 (dimensionless shares).

Sources (``demand.departures.source``):

- ``nhts2017``: NHTS 2017 trip file ``trippub.csv``. Weekday trips (``TDWKND`` == 2) of
  households in the configured states (``HHSTATE``) and, if given, CBSAs (``HH_CBSA``);
  home->work = ``WHYFROM`` 1 -> ``WHYTO`` 3, work->home = 3 -> 1; departure bin from
  ``STRTTIME`` (HHMM, local time); each trip weighted by ``WTTRDFIN``. Trips with a
  missing (negative) start time or weight are dropped.
- ``census2000``: the embedded offline default. Home->work: "Time leaving home to go to
  work", United States, Census 2000 SF3 (percent of workers 16+), shipped as
  ``resources/census2000_time_leaving_home.csv``. "Worked at home" is dropped and the rest
  renormalised; a published bin wider than 30 min (e.g. 00:00-04:59, 12:00-15:59) is split
  evenly over its half-hour bins (assumption: uniform within the bin). Work->home: no
  published table is available offline, so the home->work curve is shifted by
  ``return_shift_hours`` (assumption, config; default 9 h = an 8-hour working day plus a
  1-hour meal break), wrapping past midnight.
- ``auto``: NHTS if the trip file is present (or downloads within the short timeout),
  otherwise the Census 2000 curve, with a WARNING naming the source.
"""

from __future__ import annotations

import io
import logging
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd

from .common import (
    BIN_MINUTES,
    BINS_PER_DAY,
    InputError,
    bin_labels,
    download,
    hhmm_to_minutes,
    read_table,
)

__all__ = [
    "NHTS_COLUMNS",
    "curves_from_nhts",
    "curves_from_census2000",
    "validate_curves",
    "build_departures",
]

log = logging.getLogger("deepdispatch.inputs.departures")

NHTS_COLUMNS = ["STRTTIME", "WHYFROM", "WHYTO", "WTTRDFIN", "TDWKND", "HHSTATE", "HH_CBSA"]
HOME, WORK, WEEKDAY = 1, 3, 2


def _table(h2w: np.ndarray, w2h: np.ndarray) -> pd.DataFrame:
    return pd.DataFrame(
        {"bin": np.arange(BINS_PER_DAY), "start": bin_labels(), "home_to_work": h2w,
         "work_to_home": w2h}
    )


def validate_curves(df: pd.DataFrame, where: str, tol: float = 1e-6) -> pd.DataFrame:
    """Check 48 bins, shares >= 0, each curve summing to 1 (within ``tol``).

    Parameters
    ----------
    df : pandas.DataFrame
        The curves: one row per bin, home_to_work and work_to_home.
    where : str
        What the errors name (the file).
    tol : float, default 1e-6
        How far from 1 a curve's sum may be.

    Returns
    -------
    pandas.DataFrame
        ``df``, unchanged.

    Raises
    ------
    InputError
        When a bin or column is missing, a share is negative or non-finite, or a curve
        does not sum to 1.
    """
    if len(df) != BINS_PER_DAY:
        raise InputError(f"{where}: has {len(df)} bins, expected {BINS_PER_DAY} half-hour bins")
    for col in ("home_to_work", "work_to_home"):
        if col not in df:
            raise InputError(f"{where}: missing column '{col}'")
        v = df[col].to_numpy(dtype=float)
        if (v < 0).any() or not np.isfinite(v).all():
            raise InputError(f"{where}: field '{col}' has negative or non-finite shares")
        if abs(v.sum() - 1.0) > tol:
            raise InputError(f"{where}: field '{col}' sums to {v.sum():.6f}, expected 1")
    return df


def curves_from_nhts(path: str | Path, states: list[str],
                     cbsas: list[str] | None = None) -> pd.DataFrame:
    """Weighted weekday commute departure curves from an NHTS 2017 trip file (csv or zip).

    Parameters
    ----------
    path : str or Path
        ``trippub.csv``, or a zip archive holding it.
    states : list of str
        Households' states kept (``HHSTATE``).
    cbsas : list of str, optional
        Households' CBSAs kept (``HH_CBSA``); None or empty keeps all (and the column may
        be absent).

    Returns
    -------
    pandas.DataFrame
        The curves, one row per bin (:func:`validate_curves`).

    Raises
    ------
    InputError
        When the file or a column is missing, a start time is not HHMM, or a direction
        has no weighted weekday trip.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: NHTS trip file not found")
    if path.suffix == ".zip":
        with zipfile.ZipFile(path) as z:
            name = next((n for n in z.namelist() if n.lower().endswith("trippub.csv")), None)
            if name is None:
                raise InputError(f"{path}: zip archive has no trippub.csv")
            raw = io.BytesIO(z.read(name))
        df = pd.read_csv(raw, dtype=str)
    else:
        df = pd.read_csv(path, dtype=str)
    missing = [c for c in NHTS_COLUMNS
               if c not in df.columns and not (c == "HH_CBSA" and not cbsas)]
    if missing:
        raise InputError(f"{path}: NHTS trip file is missing column(s) {missing}")
    num = {c: pd.to_numeric(df[c], errors="coerce")
           for c in ("STRTTIME", "WHYFROM", "WHYTO", "WTTRDFIN", "TDWKND")}
    keep = (num["TDWKND"] == WEEKDAY) & df["HHSTATE"].isin(states)
    if cbsas:
        keep &= df["HH_CBSA"].isin([str(c) for c in cbsas])
    keep &= (num["STRTTIME"] >= 0) & (num["WTTRDFIN"] >= 0)
    hhmm = num["STRTTIME"].fillna(-1).astype(int)
    hh, mm = hhmm // 100, hhmm % 100
    bad = keep & ((hh > 23) | (mm > 59))
    if bad.any():
        i = int(bad.to_numpy().nonzero()[0][0])
        raise InputError(f"{path}: field 'STRTTIME' on data row {i + 1} is "
                         f"'{df['STRTTIME'].iloc[i]}', not HHMM")
    b = ((hh * 60 + mm) // BIN_MINUTES).clip(0, BINS_PER_DAY - 1)
    curves = {}
    for name, (f, t) in {"home_to_work": (HOME, WORK), "work_to_home": (WORK, HOME)}.items():
        sel = keep & (num["WHYFROM"] == f) & (num["WHYTO"] == t)
        w = np.bincount(b[sel].to_numpy(), weights=num["WTTRDFIN"][sel].to_numpy(),
                        minlength=BINS_PER_DAY)
        if w.sum() <= 0:
            raise InputError(f"{path}: no weighted {name.replace('_', ' ')} weekday trips for "
                             f"states {states}, CBSAs {cbsas}")
        curves[name] = w / w.sum()
    log.info("NHTS %s: %d weekday trips kept for states %s, CBSAs %s", path, int(keep.sum()),
             states, cbsas)
    return validate_curves(_table(curves["home_to_work"], curves["work_to_home"]), str(path))


def curves_from_census2000(path: str | Path, return_shift_hours: float) -> pd.DataFrame:
    """Home->work from the Census 2000 table; work->home = home->work shifted (see module).

    Parameters
    ----------
    path : str or Path
        The shipped table (start, end, percent; a ``home`` start is "worked at home").
    return_shift_hours : float
        Shift of the work->home curve, a multiple of 0.5 h.

    Returns
    -------
    pandas.DataFrame
        The curves, one row per bin (:func:`validate_curves`).

    Raises
    ------
    InputError
        When a published interval is not a run of half-hour bins, a percent is negative,
        the intervals do not tile the day, or the shift is not a multiple of 0.5 h.
    """
    df = read_table(path, ["start", "end", "percent"])
    h2w = np.zeros(BINS_PER_DAY)
    covered = np.zeros(BINS_PER_DAY, dtype=int)
    for i, r in df.iterrows():
        where = f"{path}: row {i + 1}"
        if str(r["start"]).strip().lower() == "home":
            continue  # "worked at home": no commute trip
        s = hhmm_to_minutes(r["start"], f"{where} field 'start'")
        e = hhmm_to_minutes(r["end"], f"{where} field 'end'", allow_24=True)
        if s % BIN_MINUTES or e % BIN_MINUTES or e <= s:
            raise InputError(f"{where}: interval {r['start']}-{r['end']} is not a run of "
                             "half-hour bins")
        if float(r["percent"]) < 0:
            raise InputError(f"{where}: field 'percent' is negative")
        bins = range(s // BIN_MINUTES, e // BIN_MINUTES)
        for b in bins:
            h2w[b] += float(r["percent"]) / len(bins)
            covered[b] += 1
    if (covered != 1).any():
        b = int(np.nonzero(covered != 1)[0][0])
        what = "gap" if covered[b] == 0 else "overlap"
        raise InputError(f"{path}: {what} at bin {bin_labels()[b]} (published bins must "
                         "tile the day)")
    h2w = h2w / h2w.sum()
    shift = return_shift_hours * 60 / BIN_MINUTES
    if shift != int(shift):
        raise InputError(f"demand.departures.return_shift_hours: {return_shift_hours} is not a "
                         "multiple of 0.5 h")
    w2h = np.roll(h2w, int(shift))
    return validate_curves(_table(h2w, w2h), str(path))


def build_departures(
    source: str,
    census_path: str | Path,
    *,
    return_shift_hours: float,
    states: list[str],
    cbsas: list[str] | None,
    nhts_path: str | Path | None = None,
    nhts_url: str | None = None,
    download_dest: str | Path | None = None,
    timeout_s: float = 5.0,
) -> tuple[pd.DataFrame, str]:
    """Curves from the configured source (see the module docstring).

    Parameters
    ----------
    source : str
        ``nhts2017``, ``census2000`` or ``auto`` (``demand.departures.source``).
    census_path : str or Path
        The embedded Census 2000 table.
    return_shift_hours : float
        Shift of the Census work->home curve, hours.
    states : list of str
        NHTS households' states kept.
    cbsas : list of str or None
        NHTS households' CBSAs kept; None keeps all.
    nhts_path : str or Path, optional
        The NHTS trip file, if downloaded; ``nhts2017`` needs it.
    nhts_url : str, optional
        Where ``auto`` downloads the trip file from when ``nhts_path`` is absent.
    download_dest : str or Path, optional
        Where ``auto`` writes the download.
    timeout_s : float, default 5.0
        Timeout of the download's connection and each read, seconds.

    Returns
    -------
    pandas.DataFrame
        The curves, one row per bin.
    str
        A sentence naming the source used (and, for an ``auto`` fallback, why).

    Raises
    ------
    InputError
        When the source is unknown, ``nhts2017`` has no trip file, or a table is unusable.
    """
    if source == "nhts2017":
        if nhts_path is None:
            raise InputError("demand.departures.source: nhts2017 needs the downloaded "
                             "NHTS trip file")
        return curves_from_nhts(nhts_path, states, cbsas), f"departures: nhts2017 from {nhts_path}"
    if source == "census2000":
        return (
            curves_from_census2000(census_path, return_shift_hours),
            f"departures: census2000 (embedded {Path(census_path).name}, as configured; "
            f"work->home = home->work shifted {return_shift_hours:g} h)",
        )
    if source != "auto":
        raise InputError(f"demand.departures.source: unknown source '{source}'")
    if nhts_path is not None and Path(nhts_path).exists():
        return (curves_from_nhts(nhts_path, states, cbsas),
                f"departures: auto -> nhts2017 from existing {nhts_path}")
    reason = "no download URL configured"
    if nhts_url and download_dest is not None:
        try:
            download(nhts_url, download_dest, timeout_s)
            return (curves_from_nhts(download_dest, states, cbsas),
                    f"departures: auto -> nhts2017 downloaded from {nhts_url}")
        except OSError as exc:
            reason = (f"download of {nhts_url} failed within {timeout_s:g} s "
                      f"({type(exc).__name__}: {exc})")
    msg = (
        f"departures: auto -> offline embedded Census 2000 table ({Path(census_path).name}), "
        f"work->home = home->work shifted {return_shift_hours:g} h, because {reason}"
    )
    return curves_from_census2000(census_path, return_shift_hours), msg
