"""Shared test helpers, and the one uninterrupted reference run of ``config/test.yaml``.

The reference run (:func:`reference_run`) is session-scoped: the end-to-end checks
(``test_pipeline_e2e.py``), the report in a browser, the SLURM run, the interrupted run
and the determinism check (``test_infra.py``) all compare against, or look into, the same
run directory, so the suite runs the workflow on ``config/test.yaml`` from scratch once
for all of them. The suite runs on two pytest-xdist workers (``-n 2 --dist loadgroup``,
pyproject.toml), and a session fixture runs once per worker that asks for it: every test
that uses the run is in the xdist group ``reference_run``, so one worker runs it, once,
and the other worker takes the unit tests meanwhile.
"""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TEST_CONFIG = REPO / "config/test.yaml"


@pytest.fixture(autouse=True, scope="session")
def _sb3_logs_under_pytest_tmp(tmp_path_factory):
    """stable-baselines3 makes a log folder (``SB3-<time>`` in the system's temp folder) for
    every ``model.learn`` of a model without a logger of its own, as the tests' short
    trainings are; ``SB3_LOGDIR`` puts them under pytest's temporary folders, which pytest
    removes in turn, instead of leaving hundreds behind."""
    os.environ.setdefault("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3_logs")))


def snakemake_cmd() -> list[str]:
    """The snakemake of this interpreter's environment."""
    exe = Path(sys.executable).with_name("snakemake")
    return [str(exe)] if exe.exists() else [shutil.which("snakemake") or "snakemake"]


def snakemake_argv(args: list[str], workdir: Path) -> list[str]:
    """The command line that runs snakemake on the repo's Snakefile in ``workdir``."""
    return snakemake_cmd() + ["--snakefile", str(REPO / "Snakefile"), "--directory", str(workdir),
                              *args]


# snakemake-executor-plugin-slurm (2.8.0) runs `scontrol show config` when it is imported,
# that is at every Snakemake start, wherever SLURM's client tools are installed (on a CI
# machine, for the SLURM test): with no controller running, scontrol retries for about 9 s.
# The runs that use no cluster point SLURM_CONF at a file that scontrol refuses at once.
NO_CLUSTER_CONF = REPO / "tests/fixtures/slurm/no_cluster.conf"


def snakemake_env(cluster: bool = False) -> dict[str, str]:
    """The environment of a Snakemake run in a test; ``cluster``: it submits to SLURM
    (then SLURM's client tools keep the machine's configuration)."""
    env = dict(os.environ, MPLBACKEND="Agg")
    if not cluster:
        env["SLURM_CONF"] = str(NO_CLUSTER_CONF)
    return env


def run_snakemake(args: list[str], workdir: Path,
                  timeout: int = 600) -> subprocess.CompletedProcess:
    """Run snakemake on the repo's Snakefile with ``workdir`` as working directory."""
    return subprocess.run(snakemake_argv(args, workdir), capture_output=True, text=True,
                          timeout=timeout, env=snakemake_env(), cwd=workdir)


def run_snakemake_in_group(args: list[str], workdir: Path, timeout: int,
                           log: Path) -> tuple[int, str]:
    """Run snakemake in a process group of its own, output (stdout and stderr) to ``log``.

    On a timeout the whole group (snakemake and its jobs) is killed and the output so far
    is returned with return code -9, so that a hung run fails the test instead of hanging
    the suite. Returns (return code, output).
    """
    with open(log, "w") as out:
        proc = subprocess.Popen(snakemake_argv(args, workdir), stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=snakemake_env(), cwd=workdir,
                                start_new_session=True)
        try:
            rc = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            rc = -9
    return rc, log.read_text(errors="replace")



class Named(dict):
    """A dict read by attribute, like Snakemake's input/output/params of a script's
    ``snakemake`` object (for running a workflow script in a test)."""

    def __getattr__(self, key):
        try:
            return self[key]
        except KeyError as e:
            raise AttributeError(key) from e


@pytest.fixture
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def reference_run(tmp_path_factory) -> Path:
    """Directory of one uninterrupted local run of the workflow on config/test.yaml."""
    work = tmp_path_factory.mktemp("reference_run")
    res = run_snakemake(["--cores", "2", "--configfile", str(TEST_CONFIG)], work, timeout=1200)
    assert res.returncode == 0, (res.stdout + res.stderr)[-5000:]
    return work


@pytest.fixture(scope="session")
def reference_report(reference_run) -> Path:
    """``snakemake --report`` of the reference run: ``report.html`` in its directory."""
    out = reference_run / "report.html"
    res = run_snakemake(["--configfile", str(TEST_CONFIG), "--report", str(out)], reference_run,
                        timeout=600)
    assert res.returncode == 0, (res.stdout + res.stderr)[-3000:]
    return out


# --- comparing two runs ---------------------------------------------------------------
#
# What differs between two runs of the same configuration is wall-clock time. In
# results/tables/profit.csv those are the columns ending in "_seconds":
# deepdispatch.results.PROFIT_COLUMNS has train_seconds and solve_seconds, and solve_opt
# adds build_seconds. The tables derived from it name theirs the same way
# (run_stats.csv: train_seconds_mean, solve_seconds_mean; compute_cost.csv:
# opt_solve_seconds, ...), and hyperparameters.csv, which has one row per
# hyperparameter, has a row search_seconds. Everything else must agree byte for byte.


def is_timing(name: str) -> bool:
    """Whether a column (or, in a transposed table, a row) holds wall-clock seconds."""
    return "seconds" in name


def csv_without_timings(path: Path) -> list[list[str]]:
    """The cells of a CSV file as written (strings, no float parsing), without the timing
    columns and timing rows."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return rows
    keep = [i for i, name in enumerate(rows[0]) if not is_timing(name)]
    return [[r[i] for i in keep if i < len(r)] for r in rows if not (r and is_timing(r[0]))]


def profit_without_timings(run_dir: Path) -> list[list[str]]:
    """results/tables/profit.csv of a run without its timing columns."""
    path = run_dir / "results/tables/profit.csv"
    header = next(csv.reader(open(path, newline="")))
    timing = [c for c in header if is_timing(c)]
    # Fail loudly if the timing columns change, rather than comparing less than we think.
    assert {"train_seconds", "solve_seconds"} <= set(timing) <= {"train_seconds", "solve_seconds",
                                                                  "build_seconds"}, timing
    return csv_without_timings(path)


def tables_without_timings(run_dir: Path) -> dict[str, object]:
    """Every file under results/tables of a run, comparable across runs.

    A CSV file gives its cells without timing columns/rows; a rendering of a table
    (``.md``, ``.tex``, ``.html``) is compared byte for byte unless its CSV has timings
    (then only the CSV counts). ``readme_status.md`` (a rendering of profit.csv,
    gap_summary.csv and replay_check.csv with a compute-seconds column) is left out:
    its sources are compared; so are the stochastic stage's notes and README block
    (renderings of stochastic_summary.csv, with decision times in milliseconds).
    """
    tables = run_dir / "results/tables"
    out: dict[str, object] = {}
    timed: set[str] = {"readme_status", "stochastic_notes", "stochastic_readme_block"}
    for p in sorted(tables.glob("*.csv")):
        full = list(csv.reader(open(p, newline="")))
        cells = csv_without_timings(p)
        if cells != full:
            timed.add(p.stem)
        out[p.name] = cells
    for p in sorted(tables.iterdir()):
        if p.suffix != ".csv" and p.stem not in timed:
            out[p.name] = p.read_bytes()
    return out


def assert_same_tables(run_a: Path, run_b: Path, *, part: bool = False) -> None:
    """Every table of two runs agrees, timings aside.

    ``part``: ``run_a`` made a part of ``run_b``'s targets (e.g. ``evaluate`` of ``all``),
    so its tables are some of ``run_b``'s: each of them must be there and agree.
    """
    a, b = tables_without_timings(run_a), tables_without_timings(run_b)
    if part:
        assert a and a.keys() <= b.keys(), sorted(set(a) - set(b))
        b = {name: b[name] for name in a}
    assert a.keys() == b.keys(), sorted(set(a) ^ set(b))
    differ = sorted(name for name in a if a[name] != b[name])
    assert not differ, f"tables differ (timings aside) between {run_a} and {run_b}: {differ}"
