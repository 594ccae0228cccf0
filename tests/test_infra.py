"""The workflow on real infrastructure (docs/infrastructure.md).

- a real one-node SLURM cluster on this machine (``scripts/slurm_local.sh``): the
  ``profiles/slurm`` profile runs the ``evaluate`` target of ``config/test.yaml``
  through sbatch to the same tables as a local run;
- the ``snakemake --report`` page in headless Chromium (``scripts/report_browser_check.py``):
  it renders, requests nothing from the network, logs no console error, and shows every
  figure and table the report rules declare;
- a run (``evaluate`` of ``config/test.yaml``) killed with SIGKILL in the middle of a
  training job resumes after
  ``--unlock`` with ``--rerun-incomplete`` (README "After an interruption"), reruns only
  the jobs that had not finished, and ends with the same tables as an uninterrupted run;
- determinism: two runs from an empty directory give the same profit table byte for
  byte, timing columns aside.

Every comparison is against the session's reference run (``tests/conftest.py``), so the
module adds two part runs of the workflow (:data:`PART_TARGET`): the interrupted one,
and one through SLURM, which
goes on in the background beside the interrupted run and the browser checks (it mostly
waits on the scheduler) and whose test, last in the module, waits for it (CI time:
docs/infrastructure.md). The SLURM and Chromium checks need Linux, root and apt-get (they
install Debian's packages when missing); elsewhere they skip saying why, and under CI
(``CI=true``) a missing prerequisite fails instead of skipping.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml

from tests.conftest import (
    REPO,
    TEST_CONFIG,
    assert_same_tables,
    profit_without_timings,
    run_snakemake,
    run_snakemake_in_group,
    snakemake_argv,
    snakemake_env,
)

# Under pytest-xdist the module must stay on one worker (its SLURM cluster is one per
# machine), the worker of the reference run: the suite's --dist loadgroup and the group
# below (tests/conftest.py), or --dist loadfile, or no -n.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("reference_run")]
SLURM_TEST = "test_slurm_profile_runs_the_test_config_through_sbatch"
# The target of the interrupted run and of the SLURM run. Both check how jobs are
# scheduled, killed, resumed and submitted, which is the same for every rule (all rules
# are script rules with one thread and the same kinds of resources), so they make the
# study grid's part of config/test.yaml: inputs, the instance, the optimum, the
# baselines, the four trainings, the rollouts and the evaluation (about half of `all`'s
# job time). The stochastic and report stages run in the reference run they are
# compared with.
PART_TARGET = "evaluate"


def _prerequisite_missing(binary: str) -> str | None:
    """Why this machine cannot run a real-infrastructure check, or None."""
    if sys.platform != "linux":
        return "needs Linux"
    if os.geteuid() != 0:
        return "needs root (installs Debian packages, starts daemons)"
    if not shutil.which("apt-get") and not shutil.which(binary):
        return f"{binary} is not installed and there is no apt-get to install it"
    return None


def _missing_prerequisite(tool: str, binary: str) -> None:
    """Skip (fail under CI) when this machine cannot run a real-infrastructure check."""
    reason = _prerequisite_missing(binary)
    if reason is None:
        return
    if os.environ.get("CI") == "true":
        pytest.fail(f"{tool}: {reason}; CI must run this check")
    pytest.skip(f"{tool}: {reason}")


# --- Snakemake's own output, parsed ---------------------------------------------------

JOB_BLOCK = re.compile(r"^(local)?rule (\w+):\n((?:    .*\n)+)", re.M)
FINISHED = re.compile(r"^Finished jobid: (\d+) \(Rule: (\w+)\)", re.M)


@dataclass(frozen=True)
class Job:
    """A job as Snakemake prints it when it starts it."""

    jobid: int
    rule: str
    local: bool
    files: tuple[str, ...]  # output, log and benchmark files

    @property
    def key(self) -> tuple[str, tuple[str, ...]]:
        """The same job in another invocation (job ids are per invocation)."""
        return (self.rule, self.files)


def started_jobs(text: str) -> dict[int, Job]:
    jobs = {}
    for m in JOB_BLOCK.finditer(text):
        fields = dict(line.strip().split(": ", 1) for line in m.group(3).splitlines()
                      if ": " in line)
        if "jobid" not in fields:
            continue
        files = []
        for key in ("output", "log", "benchmark"):
            if key in fields:
                value = fields[key].split(" (check log", 1)[0]
                files += [f.strip() for f in value.split(",") if f.strip()]
        jobid = int(fields["jobid"])
        jobs[jobid] = Job(jobid, m.group(2), bool(m.group(1)), tuple(files))
    return jobs


def finished_jobids(text: str) -> set[int]:
    return {int(m.group(1)) for m in FINISHED.finditer(text)}


def job_stats(text: str) -> Counter:
    """The first "Job stats" table Snakemake prints (the plan: rule -> number of jobs)."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if re.match(r"^job\s+count$", line))
    counts: Counter = Counter()
    for line in lines[start + 2:]:
        name, _, n = line.rpartition(" ")
        name = name.strip()
        if name == "total":
            assert sum(counts.values()) == int(n), (counts, line)
            return counts
        counts[name] = int(n)
    raise AssertionError("job stats table without a total line")


def mtimes(run_dir: Path) -> dict[str, int]:
    results = run_dir / "results"
    return {str(p.relative_to(run_dir)): p.stat().st_mtime_ns for p in results.rglob("*")
            if p.is_file()}


# --- a real one-node SLURM cluster, and the run through it (its test is last) ---------


@dataclass
class Cluster:
    partition: str


@pytest.fixture(scope="module")
def slurm_cluster(request):
    """The cluster of scripts/slurm_local.sh, stopped afterwards if this fixture started it."""
    _missing_prerequisite("SLURM", "sbatch")
    # On a pytest-xdist worker the option `dist` reads "no"; xdist sets `loadgroup` when the
    # suite runs with --dist loadgroup (pyproject.toml), which keeps this module on one worker.
    if (os.environ.get("PYTEST_XDIST_WORKER")
            and not getattr(request.config.option, "loadgroup", False)):
        reason = ("under pytest-xdist run with --dist loadgroup (the suite's default): "
                  "on any other distribution two workers could share (and stop) one cluster")
        if os.environ.get("CI") == "true":
            pytest.fail(f"SLURM: {reason}; CI must run this check")
        pytest.skip(f"SLURM: {reason}")
    script = REPO / "scripts/slurm_local.sh"
    was_up = subprocess.run(["bash", str(script), "status"], capture_output=True).returncode == 0
    try:
        res = subprocess.run(["bash", str(script)], capture_output=True, text=True, timeout=900)
        assert res.returncode == 0, f"{script} failed:\n{res.stdout}\n{res.stderr}"[-5000:]
        yield Cluster(partition="debug")
    finally:
        if not was_up:
            subprocess.run(["bash", str(script), "stop"], capture_output=True, timeout=120)


def slurm_override(partition: str) -> list[str]:
    """Command-line settings for the one-node cluster, on top of profiles/slurm.

    The profile's default-resources stay as they are, except the account and partition
    placeholders meant for real users: this cluster has one partition and no accounting
    storage, so any account name is accepted (the plugin cannot validate it and says so)
    and ``sacct`` answers "Slurm accounting storage is disabled", which
    snakemake-executor-plugin-slurm 2.8.0 would wait on forever: job status comes from
    ``squeue`` instead (MinJobAge=3600 keeps finished jobs listed). The plugin checks the
    status 5 s after a submission instead of 40 s, and keeps the SLURM log of every job,
    successful ones too, as evidence that the job ran through SLURM.
    """
    profile = yaml.safe_load((REPO / "profiles/slurm/config.yaml").read_text())
    defaults = dict(profile["default-resources"])
    defaults.update(slurm_account="local", slurm_partition=partition)
    return [
        "--default-resources", *[f"{k}={v}" for k, v in defaults.items()],
        "--slurm-status-command", "squeue",
        "--slurm-init-seconds-before-status-checks", "5",
        "--slurm-keep-successful-logs",
    ]


@dataclass
class SlurmRun:
    """The profile's run of config/test.yaml through sbatch, going on in the background."""

    work: Path
    log: Path
    proc: subprocess.Popen
    t0: float

    def wait(self, timeout: float) -> tuple[int, str, float]:
        """(return code, output, seconds since the start); kills the run on a timeout."""
        try:
            rc = self.proc.wait(timeout=max(1.0, timeout - (time.monotonic() - self.t0)))
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
            rc = -9
        return rc, self.log.read_text(errors="replace"), time.monotonic() - self.t0


@pytest.fixture(scope="module")
def slurm_run(slurm_cluster, tmp_path_factory):
    """Start the SLURM run and hand it over without waiting for it.

    It spends most of its time on the scheduler's round trips (a Snakemake start in every
    job, status checks every 5 to 25 s) and leaves most of the two cores idle, so
    ``interrupted_run`` starts it first and the interrupted run and the browser checks go
    on beside it; the SLURM test (:data:`SLURM_TEST`, last in the module) waits for it. Its SLURM
    jobs never outlive the module.
    """
    base = tmp_path_factory.mktemp("slurm")
    work = base / "run"
    work.mkdir()
    args = [PART_TARGET, "--profile", str(REPO / "profiles/slurm"),
            "--configfile", str(TEST_CONFIG), *slurm_override(slurm_cluster.partition)]
    log = base / "snakemake.log"
    with open(log, "w") as out:
        proc = subprocess.Popen(snakemake_argv(args, work), stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=snakemake_env(cluster=True), cwd=work,
                                start_new_session=True)
    run = SlurmRun(work, log, proc, time.monotonic())
    try:
        yield run
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        run_id = re.search(r"^SLURM run ID: (\S+)", log.read_text(errors="replace"), re.M)
        if run_id:
            subprocess.run(["scancel", f"--name={run_id.group(1)}"], capture_output=True)


def _start_slurm_run_beside(request) -> None:
    """Start ``slurm_run`` now where this machine can run it (see there); if it cannot
    start, the SLURM test reports why (pytest keeps a fixture's error for its scope)."""
    if _prerequisite_missing("sbatch") is not None:
        return
    if not any(item.name == SLURM_TEST for item in request.session.items):
        return  # the SLURM test is not selected
    try:
        request.getfixturevalue("slurm_run")
    except (Exception, pytest.skip.Exception, pytest.fail.Exception):
        pass


# --- an interrupted run, and determinism -----------------------------------------------


@dataclass
class Interrupted:
    work: Path
    first: str  # output of the killed invocation
    locked: str  # output of the plain rerun that the lock refused
    rerun: str  # output of the rerun after --unlock
    killed: list[Job]  # jobs running at the kill
    before: dict[str, int]  # results/ files and their mtimes after the kill
    after: dict[str, int] = field(default_factory=dict)


def _kill_during_training(work: Path, log: Path, timeout: float = 900) -> tuple[str, list[Job]]:
    """Start the run, SIGKILL its whole process group while only training jobs run.

    Waiting until the training jobs are all that runs (for 1 s) makes the cut clean: no
    other job is half-way through writing its outputs, so the jobs Snakemake reported as
    finished are exactly those that finished.
    """
    args = [PART_TARGET, "--cores", "2", "--configfile", str(TEST_CONFIG)]
    with open(log, "w") as out:
        proc = subprocess.Popen(snakemake_argv(args, work), stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=snakemake_env(), cwd=work,
                                start_new_session=True)
    t0 = time.monotonic()
    stable_since, last = None, None
    try:
        while True:
            if proc.poll() is not None:
                raise AssertionError(
                    "the run ended before a moment with only training jobs running:\n"
                    + log.read_text()[-4000:])
            if time.monotonic() - t0 > timeout:
                raise AssertionError(
                    f"no moment with only training jobs running within {timeout} s")
            text = log.read_text(errors="replace")
            jobs = started_jobs(text)
            running = frozenset(set(jobs) - finished_jobids(text))
            only_training = bool(running) and all(jobs[j].rule.startswith("train_")
                                                  for j in running)
            if only_training and running == last:
                if time.monotonic() - stable_since >= 1.0:
                    break
            else:
                stable_since, last = time.monotonic(), running if only_training else None
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    text = log.read_text(errors="replace")
    jobs = started_jobs(text)
    return text, [jobs[j] for j in sorted(set(jobs) - finished_jobids(text))]


@pytest.fixture(scope="module")
def interrupted_run(tmp_path_factory, request) -> Interrupted:
    """:data:`PART_TARGET` of config/test.yaml from an empty directory, killed
    mid-training, then resumed as README "After an interruption" says: --unlock, then
    the same command with --rerun-incomplete."""
    _start_slurm_run_beside(request)
    base = tmp_path_factory.mktemp("interrupted")
    work = base / "run"
    work.mkdir()
    first, killed = _kill_during_training(work, base / "first.log")
    rec = Interrupted(work, first, "", "", killed, mtimes(work))
    args = [PART_TARGET, "--cores", "2", "--configfile", str(TEST_CONFIG)]
    # A SIGKILLed Snakemake cannot release its lock: the plain rerun is refused.
    res = run_snakemake(args, work, timeout=300)
    rec.locked = res.stdout + res.stderr
    assert res.returncode != 0, rec.locked[-3000:]
    res = run_snakemake(["--configfile", str(TEST_CONFIG), "--unlock"], work, timeout=300)
    assert res.returncode == 0, (res.stdout + res.stderr)[-3000:]
    rc, rec.rerun = run_snakemake_in_group([*args, "--rerun-incomplete"], work, timeout=1200,
                                           log=base / "rerun.log")
    assert rc == 0, rec.rerun[-5000:]
    rec.after = mtimes(work)
    return rec


def test_interrupted_run_resumes_and_reruns_only_what_was_unfinished(interrupted_run,
                                                                     reference_run):
    run = interrupted_run
    assert any(j.rule.startswith("train_") for j in run.killed), run.killed
    assert "Directory cannot be locked" in run.locked, run.locked[-2000:]

    # The rerun's plan is the first plan less the jobs that finished before the kill ...
    jobs1 = started_jobs(run.first)
    finished1 = [jobs1[j] for j in finished_jobids(run.first)]
    assert finished1, "nothing had finished before the kill"
    expected_plan = job_stats(run.first) - Counter(j.rule for j in finished1)
    assert job_stats(run.rerun) == expected_plan
    # ... it ran the killed jobs again, and none of the finished ones.
    rerun_keys = {j.key for j in started_jobs(run.rerun).values()}
    assert {j.key for j in run.killed} <= rerun_keys
    assert not rerun_keys & {j.key for j in finished1}
    # Files written before the kill are untouched, except the killed jobs' own.
    killed_files = {f for j in run.killed for f in j.files}
    touched = sorted(p for p, t in run.before.items()
                     if p not in killed_files and run.after.get(p) != t)
    assert not touched, touched
    for f in killed_files:
        assert f in run.after, f"{f} of a killed job was not made again"

    # The same tables as an uninterrupted run (timings aside).
    assert {"profit.csv", "gap_summary.csv", "replay_check.csv"} \
        <= {p.name for p in (run.work / "results/tables").iterdir()}
    assert_same_tables(run.work, reference_run, part=True)


def test_two_runs_give_the_same_profit_table(interrupted_run, reference_run):
    """Determinism: profit.csv of two runs from an empty directory agrees byte for byte
    apart from the timing columns (and so do the other tables it has: see the test above).

    The second run is the interrupted one: it also started in an empty directory and
    shares nothing with the reference run, and its later jobs (training, rollout, the
    evaluation) ran in a second Snakemake process; using it saves CI a fourth run of the
    workflow. The SLURM test compares a third such run.
    """
    a = profit_without_timings(reference_run)
    b = profit_without_timings(interrupted_run.work)
    assert len(a) > 2
    assert a == b, "\n".join(",".join(r) for r in a + [["---"]] + b)


# --- the report in a real browser ------------------------------------------------------


def expected_report_entries(run_dir: Path) -> dict[str, str]:
    """What the report must show, from what the run wrote: path -> "img" or "html".

    report.smk flags every table's HTML rendering (results/tables/*.html), every figure
    of the report stage (results/figures/*.png), the inputs stage's figures through
    their copies (results/report/inputs/*.png, the originals stay unflagged) and the
    reproduction notes (results/report/*.html).
    """
    res = run_dir / "results"
    copies = {p.name for p in (res / "report/inputs").glob("*.png")}
    out = {f"results/tables/{p.name}": "html" for p in (res / "tables").glob("*.html")}
    out |= {f"results/figures/{p.name}": "img" for p in (res / "figures").glob("*.png")
            if p.name not in copies}
    out |= {f"results/report/inputs/{n}": "img" for n in copies}
    out |= {f"results/report/{p.name}": "html" for p in (res / "report").glob("*.html")}
    return out


def browser_check(report: Path, out_json: Path, *extra: str, timeout: int = 600) -> dict:
    cmd = [sys.executable, str(REPO / "scripts/report_browser_check.py"), str(report),
           "--json", str(out_json), *extra]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    assert out_json.exists(), \
        f"the browser check wrote no summary (rc {res.returncode}):\n{res.stderr[-4000:]}"
    return json.loads(out_json.read_text())


def test_browser_check_catches_network_requests_and_console_errors(tmp_path):
    """The instrument first: a page that fetches from the network and logs errors fails."""
    _missing_prerequisite("Chromium", "chromium")
    page = tmp_path / "bad.html"
    page.write_text('<html><body><img src="http://127.0.0.1:9/remote.png">'
                    '<script>console.error("broken on purpose"); '
                    'throw new Error("thrown on purpose")</script>'
                    "</body></html>")
    summary = browser_check(page, tmp_path / "bad.json", "--load-timeout", "3", timeout=300)
    assert "http://127.0.0.1:9/remote.png" in summary["network_requests"], summary["requests"]
    errors = " ".join(summary["console_errors"])
    assert "broken on purpose" in errors and "thrown on purpose" in errors, \
        summary["console_errors"]
    assert summary["problems"]


def test_report_renders_in_headless_chromium(reference_run, reference_report):
    _missing_prerequisite("Chromium", "chromium")
    shot = reference_run / "results/report_screenshot.png"
    summary = browser_check(reference_report, reference_run / "report_check.json",
                            "--screenshot", str(shot))
    assert summary["network_requests"] == [], summary["network_requests"]
    assert summary["console_errors"] == [], summary["console_errors"]

    expected = expected_report_entries(reference_run)
    assert len(expected) > 20, expected
    assert set(summary["embedded"]) == set(expected), \
        sorted(set(summary["embedded"]) ^ set(expected))
    rendered = summary["rendered"]
    assert set(rendered) == set(expected), sorted(set(rendered) ^ set(expected))
    wrong = {p: e for p, e in rendered.items() if not e["ok"] or e["kind"] != expected[p]}
    assert not wrong, wrong
    # a table shows as a real <table> in its frame
    for p, e in rendered.items():
        if p.startswith("results/tables/"):
            assert e["frame"]["tables"] >= 1 and e["frame"]["rows"] >= 2, (p, e)
    assert not summary["problems"], summary["problems"]
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 10_000


# --- the SLURM run, compared with the local one (waits for the run started above) ----


def test_slurm_profile_runs_the_test_config_through_sbatch(slurm_run, reference_run):
    rc, out, seconds = slurm_run.wait(timeout=2400)
    work = slurm_run.work
    run_id = re.search(r"^SLURM run ID: (\S+)", out, re.M)
    assert rc == 0, f"SLURM run failed (rc {rc}) after {seconds:.0f} s:\n{out[-6000:]}"
    assert run_id, "the SLURM executor printed no run ID"

    # Every job except the local rules went through sbatch: one SLURM log per job, named
    # by its SLURM job id, and squeue (MinJobAge=3600) lists each of them as COMPLETED
    # under the run's name.
    jobs = started_jobs(out)
    remote = [j for j in jobs.values() if not j.local]
    assert len(remote) == sum(job_stats(out).values()) - sum(j.local for j in jobs.values()), \
        out[-3000:]
    logs = sorted((work / ".snakemake/slurm_logs").rglob("*.log"))
    assert len(logs) == len(remote), (len(logs), len(remote))
    assert {p.relative_to(work / ".snakemake/slurm_logs").parts[0] for p in logs} == {
        f"rule_{j.rule}" for j in remote}
    for p in logs:
        assert "--executor slurm-jobstep" in p.read_text(errors="replace"), p
    queue = subprocess.run(["squeue", "--states=all", "--noheader", f"--name={run_id.group(1)}",
                            "--format=%i %T"], capture_output=True, text=True, check=True).stdout
    states = dict(line.split() for line in queue.splitlines())
    assert set(states) == {p.stem for p in logs}, (sorted(states), [p.stem for p in logs])
    assert set(states.values()) == {"COMPLETED"}, states

    # ... to the same results as the local run.
    assert profit_without_timings(work) == profit_without_timings(reference_run)
    assert_same_tables(work, reference_run, part=True)
    print(f"SLURM run of config/test.yaml: {len(remote)} sbatch jobs, {seconds:.0f} s")


