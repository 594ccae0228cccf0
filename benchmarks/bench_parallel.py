"""What a second core adds: the same job alone, then ``k`` copies of it at once.

A Snakemake run with ``--cores 2`` keeps two one-threaded jobs running. How much faster
that is than one job at a time depends on the machine: two virtual CPUs that share a
physical core (or its caches, or memory bandwidth) run two jobs each more slowly than one
alone. This benchmark measures it for the kinds of work the default run does, in fresh
processes with one thread each (``OMP_NUM_THREADS=1`` and the like, as the pipeline sets):

``train``
    a short MA-DQN training (``deepdispatch train --timesteps``) of ``--instance`` from the
    optimum's placement (``--placement``), as the training rules run it;
``numpy``
    the matrix-vector products of acting: a (1 x 139) by (139 x 256) product and a
    (1 x 256) by (256 x 40) product, ``--reps`` times;
``python``
    an interpreter-bound loop (integer arithmetic and list appends), ``--reps`` times.

For each workload and each ``k`` of ``--copies`` (1 = alone), ``k`` copies start together
and the mean wall and CPU seconds per copy are printed, with the throughput against one
copy alone: ``k x wall(1) / wall(k)`` (2.0 = the second core doubles the work done; 1.0 =
it adds nothing). Run it on an otherwise idle machine.

Usage::

    python benchmarks/bench_parallel.py --instance results/instances/M4_N10_MDB.json \\
        --placement results/plans/opt/M4_N10_MDB.csv --timesteps 20000 --copies 1 2 \\
        --out /tmp/parallel.csv
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pandas as pd

ONE_THREAD = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                               "NUMEXPR_NUM_THREADS")}

NUMPY_CHILD = """
import sys, numpy as np
rng = np.random.default_rng(0)
x, w1, w2 = (rng.standard_normal(s).astype(np.float32) for s in ((1, 139), (139, 256), (256, 40)))
for _ in range(int(sys.argv[1])):
    h = np.maximum(x @ w1, 0.0)
    q = h @ w2
    q.argmax()
"""

PYTHON_CHILD = """
import sys
out = []
for i in range(int(sys.argv[1])):
    out.append((i * 7 + 3) % 11)
    if len(out) > 1000:
        out.clear()
"""


def commands(args: argparse.Namespace, work: Path) -> dict[str, list[list[str]]]:
    """Per workload, the command of each copy (copy ``j`` trains seed ``j``)."""
    py = sys.executable
    n = max(args.copies)
    out: dict[str, list[list[str]]] = {}
    if "train" in args.workloads:
        exe = str(Path(py).parent / "deepdispatch")
        out["train"] = [[exe, "train", args.instance, "--method", "ma_dqn", "--seed", str(j),
                         "--placement", args.placement, "--timesteps", str(args.timesteps),
                         "--out", str(work / f"train{j}")] for j in range(n)]
    if "numpy" in args.workloads:
        out["numpy"] = [[py, "-c", NUMPY_CHILD, str(args.reps)] for _ in range(n)]
    if "python" in args.workloads:
        out["python"] = [[py, "-c", PYTHON_CHILD, str(10 * args.reps)] for _ in range(n)]
    return out


def run_together(cmds: list[list[str]]) -> list[tuple[float, float]]:
    """Start every command at once; (wall, CPU seconds) of each, in order (the CPU from the
    kernel's account of the finished child, ``os.wait4``)."""
    env = {**os.environ, **ONE_THREAD}
    t0 = time.perf_counter()
    procs = [subprocess.Popen(c, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for c in cmds]
    out: list[tuple[float, float] | None] = [None] * len(procs)

    def wait(i: int) -> None:
        _, status, usage = os.wait4(procs[i].pid, 0)
        out[i] = (time.perf_counter() - t0, usage.ru_utime + usage.ru_stime)
        procs[i].returncode = os.waitstatus_to_exitcode(status)

    threads = [threading.Thread(target=wait, args=(i,)) for i in range(len(procs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for c, p in zip(cmds, procs, strict=True):
        if p.returncode != 0:
            raise SystemExit(f"{' '.join(c[:3])} ... exited {p.returncode}")
    return [o for o in out if o is not None]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workloads", nargs="+", default=["train", "numpy", "python"],
                    choices=["train", "numpy", "python"])
    ap.add_argument("--instance", help="instance JSON (workload train)")
    ap.add_argument("--placement", help="plan CSV of the initial placement (workload train)")
    ap.add_argument("--timesteps", type=int, default=20000)
    ap.add_argument("--reps", type=int, default=300000)
    ap.add_argument("--copies", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--repeat", type=int, default=2, help="runs of each (workload, k)")
    ap.add_argument("--out", help="CSV of every run")
    args = ap.parse_args()
    if "train" in args.workloads and not (args.instance and args.placement):
        ap.error("workload train needs --instance and --placement")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        cmds = commands(args, Path(tmp))
        for name, per_copy in cmds.items():
            for rep in range(args.repeat):
                for k in args.copies:
                    for j, (wall, cpu) in enumerate(run_together(per_copy[:k])):
                        rows.append({"workload": name, "copies": k, "repeat": rep, "copy": j,
                                     "wall_s": wall, "cpu_s": cpu})
                    print(rows[-1], flush=True)
    df = pd.DataFrame(rows)
    if args.out:
        df.to_csv(args.out, index=False)
    mean = df.groupby(["workload", "copies"])[["wall_s", "cpu_s"]].mean().reset_index()
    alone = mean[mean["copies"] == 1].set_index("workload")["wall_s"]
    mean["throughput_vs_alone"] = [k * alone[w] / wall for w, k, wall in
                                   zip(mean["workload"], mean["copies"], mean["wall_s"],
                                       strict=True)]
    print(mean.to_string(index=False, float_format=lambda x: f"{x:.2f}"))


if __name__ == "__main__":
    main()
