"""The publication bundle (deepdispatch.release and the workflow's `release` target)."""

from __future__ import annotations

import json
import shutil
import subprocess
import tarfile

import pytest

from deepdispatch import __version__
from deepdispatch.release import (
    EPOCH,
    source_files,
    write_checksums,
    write_release,
    write_source_tarball,
    zenodo_metadata,
)
from tests.conftest import REPO, TEST_CONFIG, run_snakemake


def _tree(root, files: dict[str, str]) -> None:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)


def test_source_files_are_the_tracked_ones_or_all_but_run_outputs(tmp_path):
    _tree(tmp_path, {"a.py": "1", "sub/b.yaml": "2", "results/t.csv": "3", ".snakemake/x": "4",
                     ".venv/bin/python": "5", "pkg.egg-info/PKG-INFO": "6",
                     "sub/__pycache__/b.pyc": "7"})
    assert source_files(tmp_path) == ["a.py", "sub/b.yaml"]
    subprocess.run(["git", "init", "-q"], cwd=tmp_path, check=True)
    subprocess.run(["git", "add", "a.py"], cwd=tmp_path, check=True)
    assert source_files(tmp_path) == ["a.py"]  # a git checkout: what it tracks


def test_source_tarball_is_reproducible_and_holds_the_files(tmp_path):
    _tree(tmp_path / "src", {"a.py": "print(1)\n", "d/b.txt": "b"})
    (tmp_path / "src/run.sh").write_text("#!/bin/sh\n")
    (tmp_path / "src/run.sh").chmod(0o755)
    files = source_files(tmp_path / "src")
    write_source_tarball(tmp_path / "src", files, tmp_path / "one.tar.gz", prefix="p-1")
    (tmp_path / "src/a.py").touch()  # a newer mtime changes nothing
    write_source_tarball(tmp_path / "src", files, tmp_path / "two.tar.gz", prefix="p-1")
    assert (tmp_path / "one.tar.gz").read_bytes() == (tmp_path / "two.tar.gz").read_bytes()
    with tarfile.open(tmp_path / "one.tar.gz") as tar:
        members = {m.name: m for m in tar.getmembers()}
        assert sorted(members) == ["p-1/a.py", "p-1/d/b.txt", "p-1/run.sh"]
        assert {m.mtime for m in members.values()} == {EPOCH} \
            and {m.uid for m in members.values()} == {0}
        assert members["p-1/run.sh"].mode == 0o755 and members["p-1/a.py"].mode == 0o644
        assert tar.extractfile("p-1/d/b.txt").read() == b"b"


def test_zenodo_metadata_of_the_project_s_citation():
    meta = zenodo_metadata(REPO / "CITATION.cff")
    assert meta["upload_type"] == "software" and meta["version"] == __version__
    assert meta["license"] == "mit" and meta["creators"] == [{"name": "deepdispatch developers"}]
    assert "eVTOL" in meta["keywords"]
    assert {"identifier": "https://doi.org/10.48550/arXiv.2312.10809", "relation": "isSupplementTo",
            "scheme": "doi", "resource_type": "publication-preprint"} in meta["related_identifiers"]


def test_zenodo_metadata_names_a_missing_key(tmp_path):
    (tmp_path / "CITATION.cff").write_text("cff-version: 1.2.0\ntitle: x\n"
                                           "authors: [{name: a}]\nlicense: MIT\n")
    with pytest.raises(ValueError, match=r"CITATION.cff: key\(s\) \['version'\] missing"):
        zenodo_metadata(tmp_path / "CITATION.cff")


def test_checksums_check_with_sha256sum_and_catch_a_change(tmp_path):
    _tree(tmp_path, {"x.csv": "1,2\n", "figures/f.png": "png"})
    sums = write_checksums(tmp_path)
    assert sums.read_text().count("\n") == 2
    assert subprocess.run(["sha256sum", "-c", "--quiet", sums.name], cwd=tmp_path).returncode == 0
    (tmp_path / "figures/f.png").write_text("changed")
    assert subprocess.run(["sha256sum", "-c", "--quiet", sums.name], cwd=tmp_path,
                          capture_output=True).returncode != 0


def test_a_release_carries_its_lock(tmp_path):
    _tree(tmp_path / "root", {"CITATION.cff": (REPO / "CITATION.cff").read_text(), "a.py": ""})
    _tree(tmp_path / "results", {"tables/t.csv": "a\n", "figures/f.png": "p"})
    with pytest.raises(ValueError, match=r"requirements/lock.txt is not among the source files"):
        write_release(tmp_path / "root", tmp_path / "results", tmp_path / "out", __version__)
    _tree(tmp_path / "root", {"requirements/lock.txt": "x==1\n"})
    made = write_release(tmp_path / "root", tmp_path / "results", tmp_path / "out", __version__)
    assert made["tables"] == ["t.csv"] and made["figures"] == ["f.png"] and made["members"] == 3
    assert json.loads((tmp_path / "out/.zenodo.json").read_text())["version"] == __version__


@pytest.mark.slow
@pytest.mark.xdist_group("reference_run")  # tests/conftest.py
def test_release_target_of_the_reference_run(reference_run, tmp_path):
    """`snakemake release` on a copy of the finished test run: it runs the release job only;
    the tarball unpacks and carries the repository's lock; `sha256sum -c` passes over the
    bundle; the report and the metadata are in it."""
    work = tmp_path / "run"
    shutil.copytree(reference_run, work, symlinks=True)
    args = ["release", "--cores", "1", "--configfile", str(TEST_CONFIG)]
    res = run_snakemake(args, work, timeout=900)
    assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
    out = res.stdout + res.stderr
    assert "release" in out and "train_ma_dqn" not in out, out[-3000:]  # nothing of the run again
    dest = work / "results/release"
    assert subprocess.run(["sha256sum", "-c", "--quiet", "SHA256SUMS"], cwd=dest).returncode == 0
    listed = {line.split("  ", 1)[1] for line in (dest / "SHA256SUMS").read_text().splitlines()}
    assert {"report.html", ".zenodo.json", f"deepdispatch-{__version__}-source.tar.gz",
            "tables/profit.csv"} <= listed
    assert any(n.startswith("figures/") and n.endswith(".pdf") for n in listed)
    prefix = f"deepdispatch-{__version__}"
    with tarfile.open(dest / f"{prefix}-source.tar.gz") as tar:
        names = set(tar.getnames())
        assert {f"{prefix}/Snakefile", f"{prefix}/config/config.yaml", f"{prefix}/LICENSE"} <= names
        assert any(n.startswith(f"{prefix}/resources/") for n in names)
        assert tar.extractfile(f"{prefix}/requirements/lock.txt").read() \
            == (REPO / "requirements/lock.txt").read_bytes()
    assert "<html" in (dest / "report.html").read_text(errors="replace")[:5000].lower()
