"""Shared helpers of the inputs stage: errors, clock arithmetic, shipped tables, downloads.

Clock convention: a day has 48 half-hour bins; bin b covers [b*30, (b+1)*30) minutes after
midnight, local time (America/Los_Angeles, the vertiports' zone). Times are "HH:MM"
strings; "24:00" is allowed only as the end of an interval.
"""

from __future__ import annotations

import hashlib
import logging
import shutil
import urllib.error
import urllib.request
from pathlib import Path

import pandas as pd

__all__ = [
    "InputError",
    "BINS_PER_DAY",
    "BIN_MINUTES",
    "hhmm_to_minutes",
    "minutes_to_hhmm",
    "bin_labels",
    "read_table",
    "sha256",
    "download",
]

log = logging.getLogger("deepdispatch.inputs")

BIN_MINUTES = 30
BINS_PER_DAY = 24 * 60 // BIN_MINUTES


class InputError(ValueError):
    """An input file or config value is unusable; the message names file and field."""


def hhmm_to_minutes(text: str, where: str = "time", allow_24: bool = False) -> int:
    """Minutes after midnight of an "HH:MM" string.

    Parameters
    ----------
    text : str
        The time, "HH:MM".
    where : str, default "time"
        What the error names (the config key or file field).
    allow_24 : bool, default False
        Whether "24:00" is allowed (as the end of an interval).

    Returns
    -------
    int
        0..1439, or 1440 for "24:00".

    Raises
    ------
    InputError
        When ``text`` is not HH:MM or not a time of day.
    """
    try:
        hh, mm = str(text).split(":")
        h, m = int(hh), int(mm)
    except ValueError:
        raise InputError(f"{where}: '{text}' is not HH:MM") from None
    total = h * 60 + m
    if not (0 <= m < 60) or not (0 <= total < 1440 or (allow_24 and total == 1440)):
        raise InputError(f"{where}: '{text}' is not a time of day")
    return total


def minutes_to_hhmm(minutes: int) -> str:
    """"HH:MM" of minutes after midnight.

    Parameters
    ----------
    minutes : int
        Minutes after midnight, taken modulo one day.

    Returns
    -------
    str
        The time, "HH:MM".
    """
    minutes = int(minutes) % 1440
    return f"{minutes // 60:02d}:{minutes % 60:02d}"


def bin_labels() -> list[str]:
    """Start times of the 48 half-hour bins of a day.

    Returns
    -------
    list of str
        "00:00" .. "23:30".
    """
    return [minutes_to_hhmm(b * BIN_MINUTES) for b in range(BINS_PER_DAY)]


def read_table(path: str | Path, required: list[str], dtype: dict | None = None) -> pd.DataFrame:
    """Read a shipped CSV (lines starting with '#' are provenance comments).

    Parameters
    ----------
    path : str or Path
        The CSV.
    required : list of str
        Columns it must have.
    dtype : dict, optional
        Column types, as :func:`pandas.read_csv` takes them.

    Returns
    -------
    pandas.DataFrame
        The table.

    Raises
    ------
    InputError
        Naming the file when it is missing, or the file and the missing column.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: file not found")
    df = pd.read_csv(path, comment="#", dtype=dtype)
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise InputError(f"{path}: missing column(s) {missing}; found {list(df.columns)}")
    return df


def sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    str
        Its SHA-256, hex digits.
    """
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def download(url: str, dest: str | Path, timeout_s: float) -> str:
    """Download ``url`` to ``dest`` (atomically) and return its SHA-256.

    The checksum is also written beside the file as ``<dest>.sha256``.

    Parameters
    ----------
    url : str
        What to download.
    dest : str or Path
        Where to write it; parent folders are created.
    timeout_s : float
        Bounds the connection and each read, so an offline machine fails in seconds.

    Returns
    -------
    str
        The file's SHA-256, hex digits.

    Raises
    ------
    OSError
        On any failure (urllib's URLError is one); a partial file is removed.
    """
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(dest.name + ".part")
    try:
        with urllib.request.urlopen(url, timeout=timeout_s) as resp, open(tmp, "wb") as out:
            shutil.copyfileobj(resp, out, length=1 << 20)
        tmp.replace(dest)
    except (OSError, urllib.error.URLError):
        tmp.unlink(missing_ok=True)
        raise
    digest = sha256(dest)
    Path(str(dest) + ".sha256").write_text(f"{digest}  {dest.name}\n")
    log.info("downloaded %s -> %s (sha256 %s)", url, dest, digest)
    return digest
