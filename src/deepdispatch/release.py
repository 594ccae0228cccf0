"""A finished run as a publication bundle: code, results, checksums and archive metadata.

:func:`write_release` writes into one folder (``results/release/`` in the workflow):

- ``deepdispatch-{version}-source.tar.gz``: the code, config, shipped inputs
  (``resources/``) and the locked environment (``requirements/lock.txt``) that made the
  run: the checkout's tracked files when it is a git checkout, else every file of the
  checkout except what runs write (:data:`NOT_SOURCE`). The archive is byte-for-byte
  reproducible: members sorted, owner root, one timestamp (:data:`EPOCH`), gzip without a
  name or time, so the same checkout gives the same checksum on any machine;
- ``tables/`` and ``figures/``: the run's tables (CSV, Markdown, LaTeX) and figures (PDF,
  PNG), copied from ``results/``;
- ``.zenodo.json``: Zenodo's deposit metadata from ``CITATION.cff`` (title, version,
  creators, licence, keywords, abstract, and the study as the work it reproduces);
- ``SHA256SUMS``: the SHA-256 of every other file of the folder, in ``sha256sum``'s
  format (``sha256sum -c SHA256SUMS`` in the folder checks them).

The HTML report (``snakemake --report``) joins the folder before the checksums are
written; the workflow's ``release`` rule makes it.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import json
import os
import shutil
import subprocess
import tarfile
from collections.abc import Iterable
from pathlib import Path

import yaml

__all__ = ["EPOCH", "NOT_SOURCE", "source_files", "write_source_tarball", "zenodo_metadata",
           "copy_outputs", "write_checksums", "write_release", "sha256_of_file"]

# 2000-01-01T00:00:00Z: the one modification time of every archive member (a fixed time,
# so that the archive's bytes depend on the files' contents only)
EPOCH = 946684800
# what runs, installs and editors write into a checkout; never part of the source
NOT_SOURCE = (".git", ".snakemake", ".venv", "results", "__pycache__", ".pytest_cache",
              ".ruff_cache", ".hypothesis")
TABLE_SUFFIXES = (".csv", ".md", ".tex")
FIGURE_SUFFIXES = (".pdf", ".png")
CHECKSUMS = "SHA256SUMS"


def source_files(root: str | os.PathLike) -> list[str]:
    """Paths (relative, POSIX, sorted) of the source files of the checkout at ``root``.

    A git checkout's tracked files that exist (``git ls-files``); otherwise every file
    under ``root`` outside the folders of :data:`NOT_SOURCE` and not ending in ``.egg-info``.

    Parameters
    ----------
    root : str or os.PathLike
        The checkout.

    Returns
    -------
    list[str]
        The paths.
    """
    root = Path(root)
    if (root / ".git").exists():
        res = subprocess.run(["git", "ls-files", "-z"], cwd=root, capture_output=True, check=False)
        if res.returncode == 0:
            names = [n for n in res.stdout.decode().split("\0") if n]
            return sorted(n for n in names if (root / n).is_file())
    found = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames
                             if d not in NOT_SOURCE and not d.endswith(".egg-info"))
        rel = Path(dirpath).relative_to(root)
        found += [(rel / f).as_posix() for f in filenames]
    return sorted(found)


def write_source_tarball(root: str | os.PathLike, files: Iterable[str], out: str | os.PathLike,
                         prefix: str) -> None:
    """``out``: a gzipped tar of ``files`` (relative to ``root``) under the folder ``prefix``,
    reproducible byte for byte (module docstring).

    Parameters
    ----------
    root : str or os.PathLike
        The checkout.
    files : Iterable[str]
        Paths relative to ``root`` (:func:`source_files`).
    out : str or os.PathLike
        The archive written.
    prefix : str
        The folder every member is under.
    """
    root = Path(root)
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w", format=tarfile.PAX_FORMAT) as tar:
        for name in sorted(files):
            path = root / name
            info = tarfile.TarInfo(f"{prefix}/{name}")
            info.size = path.stat().st_size
            info.mtime = EPOCH
            info.mode = 0o755 if os.access(path, os.X_OK) else 0o644
            info.uid = info.gid = 0
            info.uname = info.gname = "root"
            with open(path, "rb") as f:
                tar.addfile(info, f)
    with open(out, "wb") as raw, gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as gz:
        gz.write(buf.getvalue())


def zenodo_metadata(citation: str | os.PathLike) -> dict:
    """Zenodo's deposit metadata (``.zenodo.json``) from a ``CITATION.cff`` file.

    Parameters
    ----------
    citation : str or os.PathLike
        The ``CITATION.cff`` file.

    Returns
    -------
    dict
        The metadata (module docstring); the DOIs of its references as related
        identifiers.

    Raises
    ------
    ValueError
        When title, version, authors or license is missing.
    """
    cff = yaml.safe_load(Path(citation).read_text())
    missing = [k for k in ("title", "version", "authors", "license") if k not in cff]
    if missing:
        raise ValueError(f"{citation}: key(s) {missing} missing (needed for .zenodo.json)")

    def creator(a: dict) -> dict:
        """A Zenodo creator from a CFF author: "family, given" (or the entity's name).

        Parameters
        ----------
        a : dict
            The author's entry.

        Returns
        -------
        dict
            ``name`` and, when the author has one, ``affiliation``.
        """
        if "family-names" in a:
            name = ", ".join(p for p in (a["family-names"], a.get("given-names")) if p)
        else:
            name = a["name"]
        return {"name": name, **({"affiliation": a["affiliation"]} if "affiliation" in a else {})}

    meta = {
        "upload_type": "software",
        "title": cff["title"],
        "version": str(cff["version"]),
        "creators": [creator(a) for a in cff["authors"]],
        "license": str(cff["license"]).lower(),
        "description": str(cff.get("abstract", cff["title"])).strip(),
        "keywords": list(cff.get("keywords", [])),
    }
    related = []
    for ref in cff.get("references", []):
        for ident in ref.get("identifiers", []):
            if ident.get("type") == "doi":
                related.append({"identifier": f"https://doi.org/{ident['value']}",
                                "relation": "isSupplementTo", "scheme": "doi",
                                "resource_type": "publication-preprint"})
    if related:
        meta["related_identifiers"] = related
    return meta


def copy_outputs(results: str | os.PathLike, dest: str | os.PathLike,
                 suffixes: tuple[str, ...]) -> list[str]:
    """Copy the files of the folder ``results`` whose names end in ``suffixes`` (subfolders
    kept) into ``dest``.

    Parameters
    ----------
    results : str or os.PathLike
        The folder copied from.
    dest : str or os.PathLike
        The folder copied into.
    suffixes : tuple[str, ...]
        The suffixes of the files copied.

    Returns
    -------
    list[str]
        Their paths relative to ``dest``, sorted.

    Raises
    ------
    ValueError
        When there is no such file.
    """
    results, dest = Path(results), Path(dest)
    copied = []
    for path in sorted(p for p in results.rglob("*") if p.is_file() and p.suffix in suffixes):
        rel = path.relative_to(results)
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, dest / rel)
        copied.append(rel.as_posix())
    if not copied:
        raise ValueError(f"{results}: no {'/'.join(suffixes)} file to release")
    return copied


def sha256_of_file(path: str | os.PathLike) -> str:
    """Hex SHA-256 of the file at ``path``, read in 1 MiB chunks.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    str
        The hex digest.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def write_checksums(folder: str | os.PathLike) -> Path:
    """``folder/SHA256SUMS`` over every other file under ``folder`` (``sha256sum`` format:
    digest, two spaces, the path relative to ``folder``).

    Parameters
    ----------
    folder : str or os.PathLike
        The folder.

    Returns
    -------
    Path
        The ``SHA256SUMS`` file written.
    """
    folder = Path(folder)
    out = folder / CHECKSUMS
    files = sorted(p for p in folder.rglob("*") if p.is_file() and p != out)
    out.write_text("".join(f"{sha256_of_file(p)}  {p.relative_to(folder).as_posix()}\n"
                           for p in files))
    return out


def write_release(root: str | os.PathLike, results: str | os.PathLike, dest: str | os.PathLike,
                  version: str) -> dict[str, object]:
    """Everything of the bundle but the report and the checksums (module docstring):
    the source tarball, ``tables/``, ``figures/`` and ``.zenodo.json`` in ``dest``.

    Parameters
    ----------
    root : str or os.PathLike
        The checkout.
    results : str or os.PathLike
        The run's results folder (its ``tables/`` and ``figures/``).
    dest : str or os.PathLike
        The release folder, created if missing.
    version : str
        The package's version, in the tarball's name; ``CITATION.cff`` must give it.

    Returns
    -------
    dict[str, object]
        What it wrote: the tarball's path and member count, the tables and figures.

    Raises
    ------
    ValueError
        When ``requirements/lock.txt`` is not among the source files, ``CITATION.cff``
        gives another version, or there are no tables or figures.
    """
    root, results, dest = Path(root), Path(results), Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    files = source_files(root)
    lock = "requirements/lock.txt"
    if lock not in files:
        raise ValueError(f"{root}: {lock} is not among the source files; a release "
                         "carries its lock")
    tarball = dest / f"deepdispatch-{version}-source.tar.gz"
    write_source_tarball(root, files, tarball, prefix=f"deepdispatch-{version}")
    tables = copy_outputs(results / "tables", dest / "tables", TABLE_SUFFIXES)
    figures = copy_outputs(results / "figures", dest / "figures", FIGURE_SUFFIXES)
    meta = zenodo_metadata(root / "CITATION.cff")
    if meta["version"] != version:
        raise ValueError(f"{root / 'CITATION.cff'}: version {meta['version']}, the package "
                         f"is {version}")
    (dest / ".zenodo.json").write_text(json.dumps(meta, indent=2) + "\n")
    return {"tarball": tarball, "members": len(files), "tables": tables, "figures": figures}
