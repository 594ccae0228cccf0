"""Draw the default run's workflow: ``docs/workflow.dot`` and ``docs/workflow.svg``.

The rule graph of ``snakemake --rulegraph`` on the default config (every rule the README's
main command runs, planned from nothing, nothing executed), with the edges that other paths
already imply removed (graphviz ``tred``) so that each arrow is a direct input, laid out by
graphviz ``dot``. Needs graphviz (Debian: ``apt-get install graphviz``).
``tests/test_workflow.py`` checks that the drawn rules are the rules the default run plans,
so a rule added or renamed without drawing the graph again fails a test.

Usage::

    .venv/bin/python scripts/rule_graph.py          # writes docs/workflow.dot and .svg
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def rule_graph(snakemake: str) -> str:
    """The DOT text of the default run's rule graph, planned in an empty working folder."""
    env = {**os.environ, "SLURM_CONF": str(REPO / "tests/fixtures/slurm/no_cluster.conf")}
    with tempfile.TemporaryDirectory() as work:
        res = subprocess.run([snakemake, "--snakefile", str(REPO / "Snakefile"),
                              "--directory", work, "--rulegraph", "--forceall", "--quiet", "all"],
                             capture_output=True, text=True, env=env, cwd=work, check=False)
    if res.returncode != 0 or "digraph" not in res.stdout:
        raise SystemExit(f"snakemake --rulegraph failed:\n{res.stderr[-3000:]}")
    return res.stdout[res.stdout.index("digraph"):]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(REPO / "docs" / "workflow"),
                   help="path without suffix (default: docs/workflow)")
    args = p.parse_args()
    for tool in ("tred", "dot"):
        if shutil.which(tool) is None:
            print(f"error: graphviz's {tool} not found (Debian: apt-get install graphviz)",
                  file=sys.stderr)
            return 2
    snakemake = str(Path(sys.executable).parent / "snakemake")
    dot = subprocess.run(["tred"], input=rule_graph(snakemake), capture_output=True, text=True,
                         check=True).stdout
    out = Path(args.out)
    out.with_suffix(".dot").write_text(dot)
    svg = subprocess.run(["dot", "-Tsvg"], input=dot, capture_output=True, text=True,
                         check=True).stdout
    out.with_suffix(".svg").write_text(svg)
    print(f"wrote {out.with_suffix('.dot')} and {out.with_suffix('.svg')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
