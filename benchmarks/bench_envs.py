"""Environment throughput on one core (target: >= 20,000 decisions/s).

Reports agent decisions per second of :class:`SequentialDispatchEnv` (random valid
actions, with and without the mask features), joint steps per second of
:class:`JointDispatchEnv` where its action space fits, and joint steps per second of the
core dynamics (:func:`deepdispatch.dynamics.step`), on an M5_N20 instance.

Usage: ``python benchmarks/bench_envs.py [INSTANCE.json] [--seconds S]``; without an
instance file a synthetic M=5, N=20 instance is used.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from deepdispatch.dynamics import step as dynamics_step  # noqa: E402
from deepdispatch.envs import JointDispatchEnv, SequentialDispatchEnv  # noqa: E402
from deepdispatch.instance import load_instance  # noqa: E402
from deepdispatch.plans import default_placement  # noqa: E402
from deepdispatch.synthetic import synthetic_instance  # noqa: E402


def bench_env(env, seconds: float, batch: int = 1000) -> float:
    """Steps per second of ``env`` under random valid actions (from ``info["action_mask"]``)."""
    rng = np.random.default_rng(0)
    obs, info = env.reset(seed=0)
    n, t0 = 0, time.perf_counter()
    while True:
        for _ in range(batch):
            valid = np.flatnonzero(info["action_mask"])
            obs, r, term, trunc, info = env.step(int(valid[rng.integers(valid.size)]))
            if term:
                obs, info = env.reset()
        n += batch
        dt = time.perf_counter() - t0
        if dt >= seconds:
            return n / dt


def bench_dynamics(inst, placement, seconds: float) -> float:
    rng = np.random.default_rng(0)
    acts = rng.integers(0, inst.M + 1, size=(1000, inst.N))
    loc, bat = placement.copy(), np.full(inst.N, inst.battery_kwh)
    n, t0 = 0, time.perf_counter()
    while True:
        for k in range(1000):
            t = k % inst.T
            if t == 0:
                loc, bat = placement.copy(), np.full(inst.N, inst.battery_kwh)
            out = dynamics_step(inst, t, loc, bat, acts[k])
            loc, bat = out.next_location, out.next_battery_kwh
        n += 1000
        dt = time.perf_counter() - t0
        if dt >= seconds:
            return n / dt


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("instance", nargs="?", help="instance JSON (default: synthetic M5 N20)")
    p.add_argument("--seconds", type=float, default=3.0)
    args = p.parse_args()
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core
    except (AttributeError, OSError):
        pass
    inst = load_instance(args.instance) if args.instance else synthetic_instance(5, 20, seed=0)
    pl = default_placement(inst)
    print(f"instance {inst.case}: M={inst.M} N={inst.N} T={inst.T} routes={len(inst.routes)}")
    for kw in ({}, {"obs_mask": True, "obs_extra": True}):
        rate = bench_env(SequentialDispatchEnv(inst, pl, "paper", **kw), args.seconds)
        print(f"SequentialDispatchEnv {kw or 'plain'}: {rate:,.0f} agent decisions/s")
    print(f"dynamics.step: {bench_dynamics(inst, pl, args.seconds):,.0f} joint steps/s")
    small = synthetic_instance(3, 5, seed=0)
    joint = JointDispatchEnv(small, default_placement(small), "paper")
    print("JointDispatchEnv M3 N5 (1024 actions): "
          f"{bench_env(joint, args.seconds, batch=200):,.0f} joint steps/s")


if __name__ == "__main__":
    main()
