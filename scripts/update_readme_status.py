#!/usr/bin/env python
"""Rewrite README.md's status block (between <!-- status:start --> and <!-- status:end -->).

Usage (after `snakemake --cores 2`):

    python scripts/update_readme_status.py                # uses results/tables/
    python scripts/update_readme_status.py --results DIR --readme README.md --check

The block is results/tables/readme_status.md when the workflow wrote it (rule
readme_status); otherwise it is generated here from profit.csv, gap_summary.csv and
replay_check.csv. Further blocks are rewritten only when the target that writes them has
run (README.md without a block's markers: that block is skipped, with a note on stderr):

- study_regime (<!-- study_regime:start --> ... end): results/tables/study_regime/
  readme_block.md, written by `snakemake --cores 2 study_regime`;
- stochastic (<!-- stochastic:start --> ... end): results/tables/stochastic_readme_block.md,
  written by `snakemake --cores 2 stochastic`;
- scale (<!-- scale:start --> ... end): results/tables/scale_readme_block.md, written by
  `snakemake --cores 2 scale`;
- recipe_ablation (<!-- recipe_ablation:start --> ... end):
  results/tables/recipe_ablation_readme_block.md, written by
  `snakemake --cores 2 recipe_ablation`.

--only study_regime / stochastic / scale / recipe_ablation: that block alone (for a run of
that target without the default run's tables); it is an error (exit 1) if its file is
missing or README.md lacks its markers. --check exits 1 when README.md is out of date
instead of writing it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from deepdispatch.report.readme import replace_block, replace_status_block, status_markdown

# block name -> (its file under --results, the target that writes it)
BLOCKS = {
    "study_regime": ("study_regime/readme_block.md", "study_regime"),
    "stochastic": ("stochastic_readme_block.md", "stochastic"),
    "scale": ("scale_readme_block.md", "scale"),
    "recipe_ablation": ("recipe_ablation_readme_block.md", "recipe_ablation"),
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", default="results/tables", help="folder of the result tables")
    ap.add_argument("--readme", default="README.md")
    ap.add_argument("--check", action="store_true", help="only check that the block is current")
    ap.add_argument("--only", choices=list(BLOCKS), help="rewrite only this block")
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
            block = status_markdown(pd.read_csv(tables / "profit.csv"),
                                    pd.read_csv(tables / "gap_summary.csv"),
                                    pd.read_csv(replay) if replay.exists() else None)
        new = replace_status_block(new, block)
    for name, (rel, target) in BLOCKS.items():
        if args.only not in (None, name):
            continue
        block_file = tables / rel
        if not block_file.exists():
            if args.only:
                print(f"{block_file} does not exist: run `snakemake --cores 2 {target}` first",
                      file=sys.stderr)
                return 1
            continue
        try:
            new = replace_block(new, block_file.read_text(), name)
        except ValueError:
            markers = f"<!-- {name}:start --> ... <!-- {name}:end -->"
            if args.only:
                print(f"{readme} has no {name} block: add the markers {markers} (in that order) "
                      "where it belongs, then rerun", file=sys.stderr)
                return 1
            print(f"{readme}: no markers {markers}; {block_file} not copied in", file=sys.stderr)
    what = f"{args.only} block" if args.only else "generated blocks"
    if args.check:
        if new != old:
            print(f"{readme}: {what} out of date; run {Path(__file__).name}", file=sys.stderr)
            return 1
        return 0
    readme.write_text(new)
    print(f"{readme}: {what} updated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
