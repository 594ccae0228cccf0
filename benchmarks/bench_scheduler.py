"""The Snakemake scheduler's own CPU time, with and without deepdispatch's workaround.

Snakemake's job rate limiter starts one more wake-up timer chain for every job that
finishes while other jobs wait (snakemake/snakemake#3804; see
:mod:`deepdispatch.snakemake_compat`). This benchmark runs a toy workflow of ``--jobs``
independent jobs of ``--sleep`` seconds each with ``--cores 2``, once as Snakemake ships
and once with :func:`~deepdispatch.snakemake_compat.single_reevaluation_timer` applied
in the Snakefile (as ``workflow/rules/common.smk`` does), and reports for each the wall
time, the CPU seconds of the Snakemake process itself and its largest thread count.

Usage: ``python benchmarks/bench_scheduler.py [--jobs 60] [--sleep 1.5]``
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

SNAKEFILE = """\
{patch}
rule all:
    input: expand("out/{{i}}.txt", i=range({jobs}))

rule sleep:
    output: "out/{{i}}.txt"
    shell: "sleep {sleep}; touch {{output}}"
"""

PATCH = ("from deepdispatch.snakemake_compat import single_reevaluation_timer\n"
         "single_reevaluation_timer()\n")


def run(workdir: Path, jobs: int, sleep: float, patched: bool) -> dict:
    workdir.mkdir(parents=True)
    (workdir / "Snakefile").write_text(SNAKEFILE.format(patch=PATCH if patched else "", jobs=jobs,
                                                        sleep=sleep))
    cmd = [sys.executable, "-m", "snakemake", "--cores", "2", "--quiet", "all"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=workdir, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    ps = psutil.Process(proc.pid)
    cpu, threads = 0.0, 0
    while proc.poll() is None:
        try:
            with ps.oneshot():
                t = ps.cpu_times()
                cpu, threads = t.user + t.system, max(threads, ps.num_threads())
        except psutil.Error:
            pass
        time.sleep(0.2)
    wall = time.perf_counter() - t0
    if proc.returncode:
        raise SystemExit(f"snakemake failed in {workdir}:\n{proc.stderr.read()}")
    return {"wall_s": wall, "cpu_s": cpu, "max_threads": threads}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=60)
    ap.add_argument("--sleep", type=float, default=1.5)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        for patched in (False, True):
            r = run(Path(tmp) / ("patched" if patched else "plain"), args.jobs, args.sleep, patched)
            label = "with single_reevaluation_timer" if patched else "Snakemake as shipped"
            print(f"{label:32s} {args.jobs} jobs of {args.sleep} s: wall {r['wall_s']:.1f} s, "
                  f"Snakemake CPU {r['cpu_s']:.1f} s (up to the last sample), "
                  f"up to {r['max_threads']} threads")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
