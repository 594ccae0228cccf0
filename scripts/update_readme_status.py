#!/usr/bin/env python
"""Rewrite README.md's status block (between <!-- status:start --> and <!-- status:end -->).

Usage (after `snakemake --cores 2`):

    python scripts/update_readme_status.py                # uses results/tables/
    python scripts/update_readme_status.py --results DIR --readme README.md --check

The block is results/tables/readme_status.md when the workflow wrote it (rule
readme_status); otherwise it is generated here from profit.csv, gap_summary.csv and
replay_check.csv. The study regime's block (<!-- study_regime:start --> ... end) is
results/tables/study_regime/readme_block.md, written by `snakemake --cores 2 study_regime`,
and is rewritten only when that file exists (--only study_regime: that block alone, for a
run of the study_regime target without the default run's tables). --check exits 1 when
README.md is out of date instead of writing it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from deepdispatch.report.readme import replace_block, replace_status_block, status_markdown


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default="results/tables", help="folder of the result tables")
    ap.add_argument("--readme", default="README.md")
    ap.add_argument("--check", action="store_true", help="only check that the block is current")
    ap.add_argument("--only", choices=["study_regime"], help="rewrite only this block")
    args = ap.parse_args(argv)
    tables = Path(args.results)
    readme = Path(args.readme)
    old = readme.read_text()
    new = old
    if args.only is None:
        block_file = tables / "readme_status.md"
        if block_file.exists():
            block = block_file.read_text()
        else:
            replay = tables / "replay_check.csv"
            block = status_markdown(pd.read_csv(tables / "profit.csv"), pd.read_csv(tables / "gap_summary.csv"),
                                    pd.read_csv(replay) if replay.exists() else None)
        new = replace_status_block(new, block)
    regime_block = tables / "study_regime" / "readme_block.md"
    if regime_block.exists():
        new = replace_block(new, regime_block.read_text(), "study_regime")
    elif args.only:
        print(f"{regime_block} does not exist: run `snakemake --cores 2 study_regime` first", file=sys.stderr)
        return 1
    if args.check:
        if new != old:
            print(f"{readme}: status block is out of date; run {Path(__file__).name}", file=sys.stderr)
            return 1
        return 0
    readme.write_text(new)
    print(f"{readme}: status block updated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
