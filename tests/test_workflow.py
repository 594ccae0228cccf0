"""The workflow as a whole: lint, formatting, planning, cluster profile."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO, run_snakemake, snakemake_cmd, snakemake_env


def test_ruff_is_clean():
    ruff = Path(sys.executable).with_name("ruff")
    exe = str(ruff) if ruff.exists() else shutil.which("ruff")
    res = subprocess.run([exe, "check", "."], cwd=REPO, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_snakemake_lint_is_clean(tmp_path):
    res = subprocess.run(snakemake_cmd() + ["--lint"], cwd=REPO, capture_output=True, text=True,
                         timeout=300)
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
    # the README's picture of the workflow (scripts/rule_graph.py) draws exactly these rules
    drawn = set(re.findall(r'label="?(\w+)', (REPO / "docs/workflow.dot").read_text()))
    assert drawn == set(jobs), ("run scripts/rule_graph.py", sorted(drawn ^ set(jobs)))


def test_slurm_profile_dry_run_parses(tmp_path):
    res = run_snakemake(["-n", "--quiet", "rules", "--profile", str(REPO / "profiles/slurm")],
                        tmp_path, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]


def _checkout_copy(dest: Path) -> Path:
    """The checkout's files (no virtual environment, results or Snakemake state) in ``dest``."""
    skip = shutil.ignore_patterns(".git", ".venv", "results", ".snakemake", "__pycache__",
                                  "*.egg-info", ".pytest_cache", "downloads")
    shutil.copytree(REPO, dest, ignore=skip)
    return dest


def _in_checkout(args: list[str], checkout: Path,
                 timeout: int = 600) -> subprocess.CompletedProcess:
    """snakemake run in ``checkout`` as the README runs it (its own Snakefile, no --directory),
    with the checkout's own library (PYTHONPATH) in the workflow and in its jobs."""
    env = dict(snakemake_env(), PYTHONPATH=str(checkout / "src"))
    return subprocess.run(snakemake_cmd() + args + TEST_CFG, cwd=checkout, capture_output=True,
                          text=True, timeout=timeout, env=env)


TEST_CFG = ["--configfile", "config/test.yaml"]


@pytest.fixture(scope="module")
def inputs_done(tmp_path_factory) -> Path:
    """A checkout copy in which the inputs stage (``instances``) ran on config/test.yaml."""
    checkout = _checkout_copy(tmp_path_factory.mktemp("inputs_done") / "deepdispatch")
    res = _in_checkout(["--cores", "2", "instances"], checkout)
    assert res.returncode == 0, (res.stdout + res.stderr)[-3000:]
    return checkout


def _planned(checkout: Path, target: str = "instances") -> dict[str, int]:
    res = _in_checkout(["-n", target, "--quiet", "rules"], checkout)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    return {} if "Nothing to be done" in out else _planned_jobs(out)


def test_a_finished_run_copied_elsewhere_plans_nothing_again(inputs_done, tmp_path):
    """The inputs stage (the rules that read the shipped inputs under resources/) run in a
    checkout, then the checkout copied with its results: the copy has nothing to do for
    that stage and plans the same jobs as the original for the rest."""
    moved = tmp_path / "elsewhere" / "deeper" / "copy"
    shutil.copytree(inputs_done, moved, symlinks=True)  # copy2: modification times kept
    assert _planned(moved) == {}
    whole = [_planned(d, "all") for d in (inputs_done, moved)]
    assert whole[0] == whole[1] and whole[0] and "build_flows" not in whole[0]


def test_a_library_change_reruns_the_rules_whose_scripts_import_it(inputs_done, tmp_path):
    """Library code is an input: a change to deepdispatch.inputs.flows replans the flows
    and what is built from them, not the network, departures or prices; a change to
    deepdispatch.optimize replans nothing of the inputs stage; a comment-only change and a
    reverted change replan nothing."""
    work = tmp_path / "work"
    shutil.copytree(inputs_done, work, symlinks=True)
    flows = work / "src/deepdispatch/inputs/flows.py"
    opt = work / "src/deepdispatch/optimize/__init__.py"
    original = {f: f.read_text() for f in (flows, opt)}

    flows.write_text(original[flows] + "\n# a comment only\n")
    assert _planned(work) == {}
    flows.write_text(original[flows] + "\n_PROBE = 1\n")
    planned = _planned(work)
    assert "build_flows" in planned and "build_instance" in planned, planned
    assert not {"build_network", "build_departures", "build_prices"} & set(planned), planned
    flows.write_text(original[flows])
    assert _planned(work) == {}

    opt.write_text(original[opt] + "\n_PROBE = 1\n")
    assert _planned(work) == {}


def test_every_rule_that_runs_a_script_passes_its_code_digest():
    """A rule without the param would not rerun when the library code it runs changes."""
    missing, scripted = [], 0
    for smk in sorted((REPO / "workflow/rules").glob("*.smk")):
        blocks = re.split(r"\n(?=\s*rule(?: \w+)?:)", smk.read_text())
        for block in blocks:
            script = re.search(r'script:\s*\n\s*"\.\./scripts/(\w+\.py)"', block)
            scripted += bool(script)
            if script and f'code=code_param(SCRIPTS / "{script.group(1)}")' not in block:
                missing.append(f"{smk.name}: {block.strip().splitlines()[0]}")
    assert not missing, missing
    assert scripted >= 40  # the split found the rules


def test_no_tracked_file_speaks_of_issues_sessions_or_stops():
    """The repository stands alone: what a stage or a change is, not the tracker's numbers."""
    listed = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True)
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    pattern = re.compile(r"\b(issue|session|stop) \d+", re.IGNORECASE)
    hits = []
    for name in listed.stdout.splitlines():
        path = REPO / name
        if name.startswith("tests/fixtures/") or not path.is_file():
            continue
        try:
            text = path.read_text()
        except UnicodeDecodeError:
            continue
        hits += [f"{name}:{i}" for i, line in enumerate(text.splitlines(), 1)
                 if pattern.search(line)]
    assert not hits, hits
