"""Write requirements/lock.txt: every package the project and its tests install, pinned to
an exact version with the SHA-256 of its file, in pip's hash-checking format.

    python scripts/lock_requirements.py            # resolve again and rewrite the lock
    python scripts/lock_requirements.py --check    # exit 1 if a fresh resolution differs

The lock is for Linux x86-64, CPython 3.11 and the CPU build of torch (the platform of the
README's commands and CI). It is what ``pip install -e ".[test]"`` resolves from
pyproject.toml's pins at the time of locking: pip resolves it in a dry run
(``pip install --dry-run --ignore-installed --report``) with the interpreter running this
script, and each file's hash is the index's (the ``#sha256=`` of its link) or, where the
index gives none (a local wheel such as the CPU torch build), computed from the file
itself, downloaded with ``pip download`` when it is not local. The project itself is not
in the lock: the README installs it afterwards with ``pip install --no-deps -e .``.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import urllib.parse
import urllib.request
from pathlib import Path

from deepdispatch.release import sha256_of_file

REPO = Path(__file__).resolve().parents[1]
LOCK = REPO / "requirements" / "lock.txt"
PROJECT = "deepdispatch"
HEADER = """\
# Every package that `pip install -e ".[test]"` installs, pinned with its file's SHA-256
# (pip's hash-checking mode; the README's two commands install from it). Platform: Linux
# x86-64, CPython 3.11, the CPU build of torch ({torch}; on a machine whose index does not
# serve it, add --extra-index-url https://download.pytorch.org/whl/cpu).
# Written by scripts/lock_requirements.py from pyproject.toml; do not edit by hand.
"""


def resolve(extras: str = "test") -> list[dict]:
    """The install report's entries (pip's JSON report, version 1) of a fresh resolution of
    the project with ``extras``, the project itself left out."""
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "report.json"
        cmd = [sys.executable, "-m", "pip", "install", "--quiet", "--dry-run", "--ignore-installed",
               "--report", str(report), f"{REPO}[{extras}]"]
        subprocess.run(cmd, check=True, cwd=REPO)
        entries = json.loads(report.read_text())["install"]
    return [e for e in entries if e["metadata"]["name"].lower() != PROJECT]


def file_hash(entry: dict) -> str:
    """SHA-256 of the file pip would install for ``entry``."""
    info = entry["download_info"]
    hashes = info.get("archive_info", {}).get("hashes") or {}
    if "sha256" in hashes:
        return hashes["sha256"]
    url = info["url"]
    parsed = urllib.parse.urlparse(url)
    if parsed.scheme == "file":
        return sha256_of_file(Path(urllib.request.url2pathname(parsed.path)))
    name, version = entry["metadata"]["name"], entry["metadata"]["version"]
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "pip", "download", "--quiet", "--no-deps", "-d", tmp,
                        f"{name}=={version}"], check=True)
        (path,) = Path(tmp).iterdir()
        return sha256_of_file(path)


def lock_text(entries: list[dict]) -> str:
    rows = sorted((e["metadata"]["name"].lower(), e["metadata"]["version"], file_hash(e))
                  for e in entries)
    torch = next((v for n, v, _ in rows if n == "torch"), "not locked")
    lines = [HEADER.format(torch=f"torch {torch}")]
    lines += [f"{name}=={version} \\\n    --hash=sha256:{digest}\n"
              for name, version, digest in rows]
    return "".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true",
                        help="compare with the lock instead of writing it")
    args = parser.parse_args(argv)
    if (platform.system() != "Linux" or platform.machine() != "x86_64"
            or sys.version_info[:2] != (3, 11)):
        print(f"the lock is for Linux x86-64 and CPython 3.11; this is {platform.system()} "
              f"{platform.machine()}, Python {platform.python_version()}", file=sys.stderr)
        return 2
    text = lock_text(resolve())
    if args.check:
        if LOCK.exists() and LOCK.read_text() == text:
            print(f"{LOCK.relative_to(REPO)} is current")
            return 0
        print(f"{LOCK.relative_to(REPO)} differs from a fresh resolution: "
              f"run {Path(__file__).name}", file=sys.stderr)
        return 1
    LOCK.parent.mkdir(exist_ok=True)
    LOCK.write_text(text)
    print(f"wrote {LOCK.relative_to(REPO)}: {text.count('--hash=')} packages")
    return 0


if __name__ == "__main__":
    sys.exit(main())
