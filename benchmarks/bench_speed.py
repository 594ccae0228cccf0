"""Training speed of the DQN dispatchers, side by side: a git revision against the
working tree, on the same instances, in one run on one machine.

Each (case, method, seed) is trained once by the revision's code and once by the working
tree's, one after the other (order alternating), each in a fresh process with one torch
thread; both use their own package defaults for the method (the pipeline's profile)
unless ``--set KEY=VALUE`` overrides a hyperparameter of the working tree's run. Printed
per run: wall and CPU seconds of the training (``train_seconds`` and the child's CPU
time), the greedy profit and its gap to the optimum (``results/plans/opt`` plans, or
``--opt-dir``). CPU seconds are the steadier figure on a shared machine.

Usage::

    python benchmarks/bench_speed.py --ref f06d5b0 --cases M5_N20_MDB M4_N10_LDB \\
        --results results --methods ma_dqn --seeds 0 --out speed.csv
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, resource, sys, time
from pathlib import Path
import deepdispatch
from deepdispatch.agents.profiles import resolve_hyper
from deepdispatch.agents.train import train
from deepdispatch.instance import load_instance
from deepdispatch.plans import read_placement, read_plan, replay_plan
inst_path, opt_path, method, seed, over = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), json.loads(sys.argv[5])
inst = load_instance(inst_path)
placement = read_placement(opt_path, inst)
opt = replay_plan(inst, read_plan(opt_path, inst)).profit
hyper = resolve_hyper(None, method)
if over:
    from deepdispatch.agents.profiles import with_overrides
    hyper = with_overrides(hyper, over)
c0 = time.process_time()
res = train(inst, method, seed, None, hyper, placement, threads=1)
cpu = time.process_time() - c0
print("RESULT " + json.dumps({"package": str(Path(deepdispatch.__file__).parent), "profit": res.profit,
      "opt": opt, "train_seconds": res.train_seconds, "cpu_seconds": cpu, "timesteps": res.timesteps}))
"""  # noqa: E501


def export_ref(ref: str, dest: Path) -> Path:
    """The source tree of git revision ``ref`` under ``dest``; returns its ``src``."""
    data = subprocess.run(["git", "-C", str(REPO), "archive", ref], check=True,
                          capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(data)) as tar:
        tar.extractall(dest, filter="data")
    return dest / "src"


def run_child(src: Path, inst: Path, opt: Path, method: str, seed: int, over: dict) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    res = subprocess.run([sys.executable, "-c", CHILD, str(inst), str(opt), method, str(seed),
                          json.dumps(over)],
                         capture_output=True, text=True, env=env)
    line = next((x for x in res.stdout.splitlines() if x.startswith("RESULT ")), None)
    if res.returncode != 0 or line is None:
        raise RuntimeError(f"training with {src} failed:\n{res.stderr[-3000:]}")
    out = json.loads(line[len("RESULT "):])
    if not out["package"].startswith(str(src)):
        raise RuntimeError(f"the child imported {out['package']}, not the code under {src}")
    return out


def _value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ref", required=True, help="git revision to compare against (e.g. f06d5b0)")
    p.add_argument("--cases", nargs="+", required=True, help="case ids, e.g. M5_N20_MDB")
    p.add_argument("--results", default="results", help="folder with instances/ and plans/opt/")
    p.add_argument("--methods", nargs="+", default=["ma_dqn"])
    p.add_argument("--seeds", nargs="+", type=int, default=[0])
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                   help="hyperparameter overrides of the working tree's runs (JSON values)")
    p.add_argument("--out", help="CSV of the runs")
    args = p.parse_args()
    over = {k: _value(v) for k, v in (s.split("=", 1) for s in args.set)}
    results = Path(args.results)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        old_src = export_ref(args.ref, Path(tmp))
        new_src = REPO / "src"
        k = 0
        for case in args.cases:
            inst, opt = results / f"instances/{case}.json", results / f"plans/opt/{case}.csv"
            for method in args.methods:
                for seed in args.seeds:
                    order = [("ref", old_src, {}), ("tree", new_src, over)]
                    for label, src, o in order[::-1] if k % 2 else order:
                        r = run_child(src, inst, opt, method, seed, o)
                        row = {"case": case, "method": method, "seed": seed, "code": label,
                               "ref": args.ref if label == "ref" else "working tree",
                               "train_seconds": round(r["train_seconds"], 1),
                               "cpu_seconds": round(r["cpu_seconds"], 1),
                               "timesteps": r["timesteps"], "profit": round(r["profit"], 2),
                               "gap_pct": round(100 * (r["opt"] - r["profit"]) / r["opt"], 3)}
                        rows.append(row)
                        print(" ".join(f"{k2}={v}" for k2, v in row.items()), flush=True)
                    k += 1
    df = pd.DataFrame(rows)
    wide = df.pivot_table(index=["case", "method", "seed"], columns="code",
                          values=["train_seconds", "cpu_seconds", "gap_pct"])
    wide[("speedup", "wall")] = wide[("train_seconds", "ref")] / wide[("train_seconds", "tree")]
    wide[("speedup", "cpu")] = wide[("cpu_seconds", "ref")] / wide[("cpu_seconds", "tree")]
    print(wide.round(3).to_string())
    if args.out:
        df.to_csv(args.out, index=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
