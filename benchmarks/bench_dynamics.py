"""Throughput of the SPEC section 4 dynamics on one core.

Reports joint steps per second of :func:`deepdispatch.dynamics.step` on an M5_N20-like
synthetic instance (5 vertiports, 20 aircraft, 10 pads each, T = 6) for three kinds of
joint action, the time of a whole-episode :func:`simulate`, and the baselines' episode
times. Usage::

    .venv/bin/python benchmarks/bench_dynamics.py [--seconds 1.0] [--M 5] [--N 20]
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from deepdispatch.baselines import run_baseline  # noqa: E402
from deepdispatch.dynamics import simulate, step  # noqa: E402
from deepdispatch.plans import default_placement  # noqa: E402
from deepdispatch.synthetic import synthetic_instance  # noqa: E402


def _time(fn, seconds: float) -> float:
    """Mean seconds per call of ``fn()`` over about ``seconds`` of wall time (best of 3)."""
    fn()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds / 10:
        fn()
        n += 1
    n = max(n * 3, 1)
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--M", type=int, default=5)
    ap.add_argument("--N", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=1.0, help="rough wall time per row")
    args = ap.parse_args()
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        pass

    inst = synthetic_instance(args.M, args.N, seed=0)
    place = default_placement(inst)
    rng = np.random.default_rng(0)
    full = np.full(inst.N, inst.battery_kwh)
    batt = rng.uniform(0.3, 1.0, inst.N) * inst.battery_kwh
    uniform = rng.integers(0, inst.M + 1, size=(64, inst.N))
    flights = np.empty((64, inst.N), dtype=np.int64)
    for r in range(64):  # every aircraft requests a feasible flight: heavy pad resolution
        for i in range(inst.N):
            flights[r, i] = rng.choice(np.nonzero(inst.feasible[place[i]])[0])
    waits = np.tile(place, (64, 1))
    greedy = run_baseline(inst, "greedy", place).actions

    rows = []
    for name, acts, bat in [("uniform random codes", uniform, batt),
                            ("all aircraft fly", flights, full),
                            ("all wait", waits, full)]:
        it = iter(range(10**12))
        s = _time(lambda acts=acts, bat=bat, it=it: step(inst, 0, place, bat, acts[next(it) % 64]),
                  args.seconds)
        rows.append((f"step: {name}", s))
    s = _time(lambda: simulate(inst, place, greedy), args.seconds)
    rows.append((f"simulate (T={inst.T}), greedy plan", s))
    rows.append(("run_baseline greedy (episode)", _time(lambda: run_baseline(inst, "greedy", place),
                                                        args.seconds)))
    rows.append(("run_baseline random (episode)", _time(lambda: run_baseline(inst, "random", place),
                                                        args.seconds)))

    print(f"instance: synthetic M={inst.M} N={inst.N} T={inst.T} pads={int(inst.pads[1])} "
          f"routes={int(inst.feasible.sum())}; numpy {np.__version__}; one core")
    print(f"{'what':40s} {'us/call':>10s} {'calls/s':>10s} {'us/aircraft':>12s}")
    for name, s in rows:
        per = s / inst.N if name.startswith("step") else s / (inst.N * inst.T)
        print(f"{name:40s} {s * 1e6:10.1f} {1 / s:10.0f} {per * 1e6:12.2f}")


if __name__ == "__main__":
    main()
