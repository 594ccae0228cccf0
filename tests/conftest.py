"""Shared test helpers."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def snakemake_cmd() -> list[str]:
    """The snakemake of this interpreter's environment."""
    exe = Path(sys.executable).with_name("snakemake")
    return [str(exe)] if exe.exists() else [shutil.which("snakemake") or "snakemake"]


def run_snakemake(args: list[str], workdir: Path, timeout: int = 600) -> subprocess.CompletedProcess:
    """Run snakemake on the repo's Snakefile with ``workdir`` as working directory."""
    cmd = snakemake_cmd() + ["--snakefile", str(REPO / "Snakefile"), "--directory", str(workdir), *args]
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, cwd=workdir)


@pytest.fixture
def repo() -> Path:
    return REPO
