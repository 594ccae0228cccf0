"""The workflow as a whole: lint, formatting, planning, cluster profile."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

from tests.conftest import REPO, run_snakemake, snakemake_cmd


def test_ruff_is_clean():
    ruff = Path(sys.executable).with_name("ruff")
    exe = str(ruff) if ruff.exists() else shutil.which("ruff")
    res = subprocess.run([exe, "check", "."], cwd=REPO, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_snakemake_lint_is_clean(tmp_path):
    res = subprocess.run(snakemake_cmd() + ["--lint"], cwd=REPO, capture_output=True, text=True, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    assert "Congratulations" in out or "no issues" in out.lower(), out[-3000:]


def _planned_jobs(out: str) -> dict[str, int]:
    """Parse the 'Job stats' table of a dry run: rule -> count."""
    jobs = {}
    for line in out.splitlines():
        m = re.match(r"^([A-Za-z_]\w*)\s+(\d+)\s*$", line.strip())
        if m and m.group(1) != "total":
            jobs[m.group(1)] = int(m.group(2))
    return jobs


def test_dry_run_plans_all_36_cases(tmp_path):
    res = run_snakemake(["-n", "--quiet", "rules"], tmp_path, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    jobs = _planned_jobs(out)
    for rule in ("build_instance", "solve_opt"):
        assert jobs.get(rule) == 36, (rule, jobs)


def test_slurm_profile_dry_run_parses(tmp_path):
    res = run_snakemake(["-n", "--quiet", "rules", "--profile", str(REPO / "profiles/slurm")], tmp_path, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
