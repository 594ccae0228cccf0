"""The README's main command on a fresh clone, timed: elapsed time, peak memory, disk, and where
the time went per rule family.

Clones the repository at its current commit into ``--dest`` (which must not exist), runs the
main command exactly as the README gives it (the first command of its "Two commands" section
that runs snakemake), and meanwhile samples the resident memory of the whole process tree
once a second. Then writes a Markdown report (``--out``): the date, commit and machine, the
command's exit status, elapsed time (and the install's share: until the first snakemake
process), peak memory, the disk taken by the virtual environment, ``results/`` and the whole
clone, and the per-family table of ``benchmarks/summarise_run.py``.

Usage (from the repository, with its virtual environment for psutil and pandas)::

    .venv/bin/python benchmarks/bench_default_run.py --dest /tmp/dd-run --out run.md
    .venv/bin/python benchmarks/bench_default_run.py --dest /tmp/dd-st --target stochastic  # one stage
"""  # noqa: E501

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import psutil

sys.path.insert(0, str(Path(__file__).resolve().parent))
from summarise_run import markdown, read_benchmarks, summarise  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def main_command(readme: Path) -> str:
    """The README's main command: the first line of a ``bash`` block that runs snakemake."""
    blocks = re.findall(r"```bash\n(.*?)```", readme.read_text(), flags=re.S)
    for block in blocks:
        for line in block.splitlines():
            if "snakemake" in line and not line.lstrip().startswith("#"):
                return line.strip()
    raise ValueError(f"{readme}: no bash block with a snakemake command")


class TreeMemory(threading.Thread):
    """Samples the summed RSS of a process and its descendants every ``period`` seconds; also
    notes when the first ``snakemake`` process appears (the install's end)."""

    def __init__(self, pid: int, period: float = 1.0) -> None:
        super().__init__(daemon=True)
        self.root, self.period = psutil.Process(pid), period
        self.peak_bytes = 0
        self.first_snakemake: float | None = None
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            try:
                procs = [self.root, *self.root.children(recursive=True)]
            except psutil.NoSuchProcess:
                return
            total = 0
            for p in procs:
                try:
                    total += p.memory_info().rss
                    if self.first_snakemake is None and "snakemake" in " ".join(p.cmdline()[:2]):
                        self.first_snakemake = time.monotonic()
                except (psutil.NoSuchProcess, psutil.AccessDenied):
                    pass
            self.peak_bytes = max(self.peak_bytes, total)
            self.stop.wait(self.period)


def du_bytes(path: Path) -> int:
    """Bytes on disk under ``path`` (``du -sb``); 0 when it does not exist."""
    if not path.exists():
        return 0
    return int(subprocess.run(["du", "-sb", str(path)], capture_output=True, text=True,
                              check=True).stdout.split()[0])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dest", required=True, help="folder of the fresh clone (must not exist)")
    p.add_argument("--out", help="Markdown report (default: DEST/default_run.md)")
    p.add_argument("--source", default=str(REPO), help="repository to clone (default: this one)")
    p.add_argument("--target", nargs="*", default=[],
                   help="snakemake targets appended to the main command (default: none, the whole "
                        "run), e.g. `stochastic` to time one stage as a new user would run it")
    args = p.parse_args(argv)
    dest = Path(args.dest)
    if dest.exists():
        print(f"error: {dest} exists; the benchmark needs a fresh clone", file=sys.stderr)
        return 2
    subprocess.run(["git", "clone", "--quiet", args.source, str(dest)], check=True)
    commit = subprocess.run(["git", "-C", str(dest), "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True, check=True).stdout.strip()
    command = " ".join([main_command(dest / "README.md"), *args.target])
    log_path = dest.parent / f"{dest.name}.log"
    print(f"{commit}: {command}  (log: {log_path})", flush=True)
    started = dt.datetime.now(dt.UTC)
    t0 = time.monotonic()
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    with open(log_path, "w") as log:
        proc = subprocess.Popen(["bash", "-c", command], cwd=dest, stdout=log,
                                stderr=subprocess.STDOUT, env=env)
        mem = TreeMemory(proc.pid)
        mem.start()
        rc = proc.wait()
        mem.stop.set()
    elapsed = time.monotonic() - t0
    install = None if mem.first_snakemake is None else mem.first_snakemake - t0
    gib = 2**30
    lines = [
        f"# The README's main command on a fresh clone of {commit}"
        + (f", target {' '.join(args.target)}" if args.target else ""),
        "",
        f"- Command: `{command}`",
        f"- Started {started:%Y-%m-%d %H:%M} UTC on {platform.node()}: {os.cpu_count()} cores, "
        f"{psutil.virtual_memory().total / gib:.1f} GiB of memory, "
        f"Python {platform.python_version()}",
        f"- Exit status {rc}; elapsed **{elapsed / 60:.1f} min** ({elapsed:,.0f} s)"
        + ("" if install is None else f", of which the install {install:,.0f} s"),
        "- Peak memory of the whole process tree (sampled each second): "
        f"**{mem.peak_bytes / gib:.2f} GiB**",
        f"- Disk: the virtual environment {du_bytes(dest / '.venv') / gib:.2f} GiB, `results/` "
        f"{du_bytes(dest / 'results') / gib:.2f} GiB, the whole clone "
        f"{du_bytes(dest) / gib:.2f} GiB",
        "- Produced by `benchmarks/bench_default_run.py`; the table by "
        "`benchmarks/summarise_run.py results/benchmarks` (job times from Snakemake's "
        "`benchmark:` files)",
        "",
    ]
    bench = dest / "results" / "benchmarks"
    if bench.exists():
        lines.append(markdown(summarise(read_benchmarks(bench))))
    report = "\n".join(lines)
    out = Path(args.out) if args.out else dest / "default_run.md"
    out.write_text(report)
    print(report)
    return rc


if __name__ == "__main__":
    sys.exit(main())
