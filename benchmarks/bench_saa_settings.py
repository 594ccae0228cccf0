"""What ``mpc_saa`` costs and earns under cheaper settings, on the stage's pilot days.

``mpc_saa`` re-solves K copies of the rest of the day at every step, so it costs about ten
times ``mpc``. Each setting here is ``K:GAP:START``: K sampled futures (the training
days of :func:`deepdispatch.stochastic.methods.saa_futures`, run seed 0 unless
``--seeds``), HiGHS's relative MIP gap, and whether each re-solve is handed the previous
step's plan as a MIP start (``warm``) or not (``cold``, the stage's way). For each case
(its mean instance, the optimum's placement, the stage's first ``--days`` possible test
days, the pilot) every setting plays every day; ``mpc`` and the hindsight optimum play them
too. Per case and setting: the mean profit, its paired difference per day to the
reference setting (the first) and to ``mpc`` with 95% intervals (1.96 standard errors),
whether that interval lies above or below 0, and the decision time per step.

With ``--stage RESULTS`` (a run's ``results/`` folder), the trained methods' rows of that
run's pilot (``stochastic/pilot/rows/METHOD/seed0/CASE.csv``, where the run has them)
join the comparison, so that they are set beside ``mpc_saa`` on every case; the run's
``mpc`` rows must equal this benchmark's on every day (the same days and placement).
``--reuse DAYS`` summarises an earlier run's ``days.csv`` instead of playing the days.

Usage::

    python benchmarks/bench_saa_settings.py results/instances/M4_N10_{HDB,MDB,LDB}.json \\
        --settings 10:0:cold 5:0:cold 10:0:warm --jobs 2 --out /tmp/saa
    python benchmarks/bench_saa_settings.py results/instances/M*_N*_?DB.json \
        --jobs 2 --out /tmp/saa36
    python benchmarks/bench_saa_settings.py --reuse /tmp/saa36/days.csv --stage results
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the pilot of bench_learn_from_optimiser


@dataclass(frozen=True)
class Setting:
    """One way of running ``mpc_saa``."""

    futures: int
    gap: float
    warm: bool
    seed: int = 0

    @property
    def name(self) -> str:
        """The setting's label in the tables, e.g. ``K=10 gap=0 cold seed=0``."""
        return (f"K={self.futures} gap={self.gap:g} {'warm' if self.warm else 'cold'}"
                f" seed={self.seed}")


def parse_setting(text: str, seed: int = 0) -> Setting:
    """``K:GAP:START`` (START ``warm`` or ``cold``) as a :class:`Setting`.

    Parameters
    ----------
    text : str
        The setting.
    seed : int
        The futures' run seed.

    Returns
    -------
    Setting
        The setting.

    Raises
    ------
    argparse.ArgumentTypeError
        Naming the part that is not understood.
    """
    parts = text.split(":")
    if len(parts) != 3 or parts[2] not in ("warm", "cold"):
        raise argparse.ArgumentTypeError(f"setting {text!r}: expected K:GAP:warm|cold")
    try:
        k, gap = int(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"setting {text!r}: K must be an integer and GAP a "
                                         "number") from None
    if k < 1 or not 0 <= gap < 1:
        raise argparse.ArgumentTypeError(f"setting {text!r}: expected K >= 1 and 0 <= GAP < 1")
    return Setting(k, gap, parts[2] == "warm", seed)


class _WarmSAA:
    """``mpc_saa`` whose every re-solve after the first step starts from the previous step's
    plan (copy 0's columns in every copy, clipped by the solver to the new bounds)."""

    def __init__(self, policy):
        self.policy = policy
        self.resolver = policy.resolver
        self._start = None
        solve = self.resolver.solve

        def warm_solve(*args, **kwargs):
            sol = solve(*args, start=self._start, **kwargs)
            n = self.resolver.n_cols
            self._start = None if sol.columns is None else np.tile(sol.columns[:n],
                                                                   self.resolver.K)
            return sol

        self.resolver.solve = warm_solve

    @property
    def status(self):
        return self.policy.status

    def reset(self, placement):
        self._start = None
        self.policy.reset(placement)

    def act(self, t, location, battery_kwh, demand_t):
        return self.policy.act(t, location, battery_kwh, demand_t)


def run_case(path: str, n_days: int, settings: tuple[Setting, ...]) -> pd.DataFrame:
    """Every setting's (and ``mpc``'s) profit and decision time on one case's pilot days.

    Parameters
    ----------
    path : str
        The case's mean instance (JSON).
    n_days : int
        The first possible test days of the stage played (its pilot: 100).
    settings : tuple[Setting, ...]
        The settings of ``mpc_saa`` played.

    Returns
    -------
    pandas.DataFrame
        One row per (setting, day): profit, hindsight bound, decision time per step.
    """
    from bench_learn_from_optimiser import pilot

    from deepdispatch.optimize.resolve import FlowResolver
    from deepdispatch.policy import run_online
    from deepdispatch.stochastic.methods import saa_futures
    from deepdispatch.stochastic.mpc import MPCPolicy, SAAPolicy

    case = pilot(path, n_days)
    mean, placement, days, bound = case.mean, case.placement, case.days, case.bound
    policies = {"mpc": MPCPolicy(mean)}
    for st in settings:
        futures = saa_futures(mean, case.model, 0, st.futures, run_seed=st.seed,
                              exclude=case.exclude)
        pol = SAAPolicy(mean, futures)
        if st.gap:
            pol.resolver = FlowResolver(mean, st.futures, mip_rel_gap=st.gap)
        policies[st.name] = _WarmSAA(pol) if st.warm else pol
    rows = []
    for name, policy in policies.items():
        t0 = time.perf_counter()
        for s, day in enumerate(days):
            r = run_online(day, policy, placement)
            if r.status != "ok":
                raise SystemExit(f"{mean.case}: {name} ended day {s} with {r.status}")
            rows.append({"case": mean.case, "setting": name, "scenario": s, "profit": r.profit,
                         "hindsight": bound[s], "step_ms": 1000 * r.online_seconds / mean.T})
        print(f"{mean.case} {name}: {time.perf_counter() - t0:.1f} s", flush=True)
    return pd.DataFrame(rows)


TIE_DOLLARS = 1e-4  # a paired difference per day within this is a tie (solver round-off)


def stage_rows(results: Path, case: str, mpc: pd.DataFrame) -> pd.DataFrame:
    """The trained methods' pilot rows of a run on ``case``, as this benchmark's rows.

    Parameters
    ----------
    results : Path
        The run's ``results/`` folder.
    case : str
        The case.
    mpc : pandas.DataFrame
        This benchmark's ``mpc`` rows of the case (scenario, profit, hindsight).

    Returns
    -------
    pandas.DataFrame
        One row per (method, day) the run has, setting = the method's name.

    Raises
    ------
    SystemExit
        When the run's ``mpc`` rows are missing or differ from ``mpc``'s on a day.
    """
    from deepdispatch.registry import names

    pilot = results / "stochastic" / "pilot" / "rows"
    path = pilot / "mpc" / f"{case}.csv"
    if not path.is_file():
        raise SystemExit(f"{path}: no mpc rows of the run for case {case}")
    ours = mpc.set_index("scenario")
    theirs = pd.read_csv(path).set_index("scenario").reindex(ours.index)
    worst = float((theirs["profit"] - ours["profit"]).abs().max())
    if not worst <= 1e-4:
        raise SystemExit(f"{path}: the run's mpc differs from this benchmark's by up to ${worst} "
                         "a day (not the same days or placement)")
    frames = []
    for method in names("stochastic", trained=True):
        f = pilot / method / "seed0" / f"{case}.csv"
        if f.is_file():
            r = pd.read_csv(f)[["scenario", "profit"]]
            r = r[r["scenario"].isin(ours.index)]
            frames.append(r.assign(case=case, setting=method,
                                   hindsight=ours["hindsight"].reindex(r["scenario"]).to_numpy(),
                                   step_ms=float("nan")))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def summarise(days: pd.DataFrame, reference: str) -> pd.DataFrame:
    """Per case and setting: mean % of hindsight, paired differences ($/day, 95% interval)
    to ``reference`` and to ``mpc``, decision time per step.

    Parameters
    ----------
    days : pandas.DataFrame
        One row per (case, setting, scenario): profit, hindsight, step_ms.
    reference : str
        The setting every other is compared with.

    Returns
    -------
    pandas.DataFrame
        One row per (case, setting); ``*_above`` / ``*_below``: the interval lies above /
        below 0 (differences within :data:`TIE_DOLLARS` are ties).
    """
    out = []
    for (case, setting), g in days.groupby(["case", "setting"], sort=False):
        g = g.set_index("scenario").sort_index()
        row = {"case": case, "setting": setting,
               "pct_of_hindsight": 100 * g.profit.sum() / g.hindsight.sum(),
               "step_ms": g.step_ms.mean()}
        for other, key in ((reference, "to_reference"), ("mpc", "to_mpc")):
            base = days[(days.case == case) & (days.setting == other)].set_index("scenario")
            d = (g.profit - base.profit.reindex(g.index)).to_numpy()
            d = np.where(np.abs(d) < TIE_DOLLARS, 0.0, d)
            half = 1.96 * d.std(ddof=1) / np.sqrt(d.size) if d.size > 1 else 0.0
            row[key], row[key + "_ci"] = d.mean(), half
            row[key + "_above"] = bool(d.mean() - half > 0)
            row[key + "_below"] = bool(d.mean() + half < 0)
        out.append(row)
    return pd.DataFrame(out)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (see the module docstring).

    Parameters
    ----------
    argv : list[str], optional
        The command line (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0.
    """
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("instances", nargs="*", help="case instance JSON files")
    ap.add_argument("--settings", nargs="+", default=["10:0:cold"],
                    help="K:GAP:warm|cold, the first the reference (default: the stage's)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0],
                    help="the futures' run seeds of every setting but the reference")
    ap.add_argument("--days", type=int, default=100, help="test days per case (the pilot)")
    ap.add_argument("--jobs", type=int, default=1, help="cases at a time")
    ap.add_argument("--reuse", type=Path,
                    help="an earlier run's days.csv to summarise (no day is played)")
    ap.add_argument("--stage", type=Path,
                    help="a run's results/ folder whose trained methods' pilot rows join in")
    ap.add_argument("--out", type=Path, help="folder for days.csv and summary.csv")
    args = ap.parse_args(argv)
    ref = parse_setting(args.settings[0])
    settings = (ref, *(parse_setting(s, seed) for s in args.settings[1:] for seed in args.seeds))
    if args.reuse is not None:
        played = pd.read_csv(args.reuse)
        kinds = [s for s in dict.fromkeys(played["setting"]) if s != "mpc"]
        if not kinds:
            raise SystemExit(f"{args.reuse}: no mpc_saa setting's rows")
        ref_name = kinds[0]  # the reference is the first setting played
    elif not args.instances:
        ap.error("give the instances to play, or --reuse DAYS")
    else:
        with ProcessPoolExecutor(max_workers=args.jobs) as ex:
            frames = list(ex.map(run_case, args.instances, [args.days] * len(args.instances),
                                 [settings] * len(args.instances)))
        played, ref_name = pd.concat(frames, ignore_index=True), ref.name
    days = played
    if args.stage is not None:
        mpc = played[played["setting"] == "mpc"]
        days = pd.concat([played, *(stage_rows(args.stage, c, g) for c, g in mpc.groupby("case"))],
                         ignore_index=True)
    summary = summarise(days, ref_name)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        if args.reuse is None:
            played.to_csv(args.out / "days.csv", index=False)
        summary.to_csv(args.out / "summary.csv", index=False)
    print(summary.to_markdown(index=False, floatfmt=".2f"))
    overall = summary.groupby("setting", sort=False).agg(
        cases=("case", "size"), pct_of_hindsight=("pct_of_hindsight", "mean"),
        to_reference=("to_reference", "mean"), above_reference=("to_reference_above", "sum"),
        below_reference=("to_reference_below", "sum"), to_mpc=("to_mpc", "mean"),
        above_mpc=("to_mpc_above", "sum"), below_mpc=("to_mpc_below", "sum"),
        step_ms=("step_ms", "mean"))
    print()
    print(overall.to_markdown(floatfmt=".2f"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
