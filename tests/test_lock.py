"""requirements/lock.txt: the locked environment agrees with pyproject.toml, is complete
in pip's hash-checking sense, and is what this environment has installed."""

from __future__ import annotations

import re
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parents[1]
LOCK = REPO / "requirements" / "lock.txt"
ENTRY = re.compile(r"^(?P<name>[A-Za-z0-9._-]+)==(?P<version>\S+) \\\n    "
                   r"--hash=sha256:(?P<sha>[0-9a-f]{64})$", re.M)


def locked() -> dict[str, tuple[str, str]]:
    """name (canonical) -> (version, sha256) of every entry of the lock."""
    text = LOCK.read_text()
    body = "\n".join(line for line in text.splitlines() if not line.startswith("#"))
    entries = {canonicalize_name(m["name"]): (m["version"], m["sha"]) for m in ENTRY.finditer(body)}
    # nothing in the lock that is not an entry (pip would read it as an option or requirement)
    rest = ENTRY.sub("", body).strip()
    assert not rest, f"{LOCK}: lines that are not `name==version --hash=sha256:...`: {rest[:300]!r}"
    return entries


def pyproject_pins() -> list[Requirement]:
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    return [Requirement(r) for r in [*project["dependencies"],
                                     *project["optional-dependencies"]["test"]]]


def test_every_pyproject_pin_is_locked_at_its_version():
    lock = locked()
    for req in pyproject_pins():
        name = canonicalize_name(req.name)
        assert name in lock, f"{LOCK}: {req.name} (pyproject.toml) is not locked"
        version = lock[name][0]
        assert req.specifier.contains(version, prereleases=True), \
            f"{LOCK}: {req.name}=={version}, but pyproject.toml asks for {req}"


def test_the_lock_is_complete_and_holds_no_project_or_duplicate():
    lock = locked()
    assert "deepdispatch" not in lock  # the README installs the project itself with --no-deps
    names = [canonicalize_name(m["name"]) for m in ENTRY.finditer(LOCK.read_text())]
    assert len(names) == len(set(names)), "a package is locked twice"
    assert lock["torch"][0].endswith("+cpu"), "the lock is for the CPU build of torch"
    # complete: every requirement of every locked package (for this platform) is locked too
    env = {"extra": ""}
    for name in lock:
        for spec in metadata.requires(name) or []:
            req = Requirement(spec)
            if req.marker is not None and not req.marker.evaluate(env):
                continue
            dep = canonicalize_name(req.name)
            assert dep in lock, f"{LOCK}: {name} needs {req}, which is not locked"
            assert req.specifier.contains(lock[dep][0], prereleases=True), \
                f"{LOCK}: {name} needs {req}, the lock has {lock[dep][0]}"


def test_this_environment_is_the_lock_s():
    """The environment the tests run in (installed from the lock by the README's commands
    and CI) has every locked package at its locked version."""
    lock = locked()
    wrong = {}
    for name, (version, _) in lock.items():
        try:
            have = metadata.version(name)
        except metadata.PackageNotFoundError:
            have = None
        if have != version:
            wrong[name] = (version, have)
    if wrong:
        pytest.fail(f"installed versions differ from {LOCK.name} (locked, installed): {wrong}; "
                    "install with the README's commands, "
                    "or regenerate the lock (scripts/lock_requirements.py)")
