"""Where a run's time went: the Snakemake ``benchmark:`` files of ``results/benchmarks/``, summed
per rule family.

Every rule writes ``results/benchmarks/{rule}/.../{job}.tsv`` (wall seconds ``s``, ``cpu_time``,
``max_rss`` in MB, ...). A family is the rule; the rules that run many methods
(``stochastic_method``, ``stochastic_extend``, ``stochastic_sweep_method``) are split by method,
the first folder below the rule (a sweep's by the folder after its demand model). The table gives
per family the jobs, wall and CPU seconds summed over its jobs, the mean and largest job, the
largest resident memory of one job, and the family's share of the run's job time (wall) and
CPU. Families are ordered by wall time: Snakemake's ``cpu_time`` is sampled while the job
runs and falls short of what a job uses (a single-threaded training of 27.5 s of wall time
was given 15.3 s), so on a machine whose cores the jobs keep busy the summed wall time of the
jobs is the better account of where the cores went.

``--baseline OTHER`` compares the run with another run's benchmark folder instead: per
family the jobs and summed wall seconds of both, and the change, first over all the
family's jobs, then over the jobs (the same path below the folder) that both runs have.
The latter is what a lever changed where a family's jobs are the same; a family whose job
code did not change gives the two machines' relative speed on the day.

Usage::

    python benchmarks/summarise_run.py results/benchmarks              # a Markdown table
    python benchmarks/summarise_run.py results/benchmarks --csv fam.csv
    python benchmarks/summarise_run.py results/benchmarks --baseline /old/results/benchmarks
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

# rules whose jobs are named {rule}/{method or method/seed}/{case}.tsv (sweep: {rule}/{demand}/...)
_BY_METHOD = {"stochastic_method": 0, "stochastic_extend": 0, "stochastic_sweep_method": 1}


def family(rel: Path) -> str:
    """The family of a benchmark file, from its path below the benchmarks folder."""
    parts = rel.parts
    rule = parts[0]
    if rule in _BY_METHOD and len(parts) > 2 + _BY_METHOD[rule]:
        return f"{rule} {parts[1 + _BY_METHOD[rule]]}"
    return rule


def read_benchmarks(root: str | Path) -> pd.DataFrame:
    """One row per benchmark file: family, job (the path below ``root``), wall_s, cpu_s, rss_mb.
    A file that is not a Snakemake benchmark (no ``s`` or ``cpu_time`` column) is a ValueError
    naming it."""
    root = Path(root)
    files = sorted(root.rglob("*.tsv"))
    if not files:
        raise ValueError(f"{root}: no benchmark files (*.tsv); run the workflow first")
    rows = []
    for f in files:
        df = pd.read_csv(f, sep="\t")
        missing = [c for c in ("s", "cpu_time", "max_rss") if c not in df.columns]
        if missing or df.empty:
            raise ValueError(f"{f}: not a Snakemake benchmark file (missing columns "
                             f"{missing} or no row)")
        rel = f.relative_to(root)
        rss = pd.to_numeric(df["max_rss"].iloc[-1], errors="coerce")  # '-' when not measured
        rows.append({"family": family(rel), "job": str(rel.with_suffix("")),
                     "wall_s": float(df["s"].iloc[-1]), "cpu_s": float(df["cpu_time"].iloc[-1]),
                     "rss_mb": float(rss)})
    return pd.DataFrame(rows)


def summarise(jobs: pd.DataFrame) -> pd.DataFrame:
    """Per family: jobs, wall_s, cpu_s (sums), mean_wall_s, max_wall_s, max_rss_mb, wall_share_pct,
    cpu_share_pct; families by wall time, largest first, then a row ``all``."""
    g = jobs.groupby("family")
    out = pd.DataFrame({
        "jobs": g.size(), "wall_s": g["wall_s"].sum(), "cpu_s": g["cpu_s"].sum(),
        "mean_wall_s": g["wall_s"].mean(), "max_wall_s": g["wall_s"].max(),
        "max_rss_mb": g["rss_mb"].max(),
    })
    out["wall_share_pct"] = 100 * out["wall_s"] / jobs["wall_s"].sum()
    out["cpu_share_pct"] = 100 * out["cpu_s"] / jobs["cpu_s"].sum()
    out = out.sort_values("wall_s", ascending=False)
    total = pd.DataFrame([{"jobs": len(jobs), "wall_s": jobs["wall_s"].sum(),
                           "cpu_s": jobs["cpu_s"].sum(), "mean_wall_s": jobs["wall_s"].mean(),
                           "max_wall_s": jobs["wall_s"].max(), "max_rss_mb": jobs["rss_mb"].max(),
                           "wall_share_pct": 100.0, "cpu_share_pct": 100.0}], index=["all"])
    return pd.concat([out, total]).rename_axis("family").reset_index()


def markdown(table: pd.DataFrame) -> str:
    """The summary as a Markdown table (seconds to one decimal, memory in whole MB)."""
    head = ("| family | jobs | wall (s) | CPU, sampled (s) | mean job (s) | largest job (s) "
            "| peak RSS of a job (MB) | share of job time (%) | share of sampled CPU (%) |")
    lines = [head, "|:---|" + "---:|" * 8]
    for r in table.itertuples():
        rss = "–" if pd.isna(r.max_rss_mb) else f"{r.max_rss_mb:,.0f}"
        lines.append(f"| {r.family} | {r.jobs:,} | {r.wall_s:,.1f} | {r.cpu_s:,.1f} | "
                     f"{r.mean_wall_s:,.2f} | {r.max_wall_s:,.1f} | {rss} | "
                     f"{r.wall_share_pct:.1f} | {r.cpu_share_pct:.1f} |")
    return "\n".join(lines) + "\n"


def compare(jobs: pd.DataFrame, baseline: pd.DataFrame) -> pd.DataFrame:
    """Per family of either run: jobs and wall_s in ``baseline`` and in ``jobs``, the change
    (``change_pct``, of the baseline's wall time), and over the jobs both have
    (``common_jobs``, ``common_base_s``, ``common_s``, ``common_change_pct``); families by the
    baseline's wall time, largest first, then a row ``all``. A family one run lacks has 0
    jobs there and no change."""
    def per_family(df: pd.DataFrame) -> pd.DataFrame:
        return df.groupby("family").agg(jobs=("job", "size"), wall_s=("wall_s", "sum"))

    new, old = per_family(jobs), per_family(baseline)
    both = jobs.merge(baseline, on=["family", "job"], suffixes=("", "_base"))
    common = both.groupby("family").agg(common_jobs=("job", "size"),
                                        common_base_s=("wall_s_base", "sum"),
                                        common_s=("wall_s", "sum"))
    out = old.add_suffix("_base").join(new, how="outer").join(common, how="left")
    out = out.fillna({"jobs_base": 0, "wall_s_base": 0.0, "jobs": 0, "wall_s": 0.0,
                      "common_jobs": 0, "common_base_s": 0.0, "common_s": 0.0})
    out = out.sort_values(["wall_s_base", "wall_s"], ascending=False)
    total = pd.DataFrame([out.sum(numeric_only=True)], index=["all"])
    out = pd.concat([out, total])
    for c in ("jobs_base", "jobs", "common_jobs"):
        out[c] = out[c].astype(int)

    def change(a: pd.Series, b: pd.Series) -> pd.Series:
        return (100 * (b - a) / a).where(a > 0)

    out["change_pct"] = change(out["wall_s_base"], out["wall_s"])
    out["common_change_pct"] = change(out["common_base_s"], out["common_s"])
    return out.rename_axis("family").reset_index()


def compare_markdown(table: pd.DataFrame) -> str:
    """:func:`compare`'s table in Markdown (seconds to one decimal, changes in %)."""
    def pct(x: float) -> str:
        return "–" if pd.isna(x) else f"{x:+.1f}"

    lines = ["| family | jobs, baseline | wall, baseline (s) | jobs | wall (s) | change (%) "
             "| jobs in both | their wall, baseline (s) | their wall (s) | their change (%) |",
             "|:---|" + "---:|" * 9]
    for r in table.itertuples():
        lines.append(f"| {r.family} | {r.jobs_base:,} | {r.wall_s_base:,.1f} | {r.jobs:,} | "
                     f"{r.wall_s:,.1f} | {pct(r.change_pct)} | {r.common_jobs:,} | "
                     f"{r.common_base_s:,.1f} | {r.common_s:,.1f} | "
                     f"{pct(r.common_change_pct)} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("benchmarks", nargs="?", default="results/benchmarks",
                   help="the run's benchmark folder")
    p.add_argument("--csv", help="also write the table as CSV")
    p.add_argument("--baseline", help="another run's benchmark folder to compare with")
    args = p.parse_args(argv)
    try:
        jobs = read_benchmarks(args.benchmarks)
        if args.baseline:
            table = compare(jobs, read_benchmarks(args.baseline))
        else:
            table = summarise(jobs)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(compare_markdown(table) if args.baseline else markdown(table))
    if args.csv:
        table.to_csv(args.csv, index=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
