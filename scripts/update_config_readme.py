"""Rewrite the generated hyperparameter table of config/README.md from the dataclasses
of deepdispatch.agents.profiles (the one definition). Usage:
``python scripts/update_config_readme.py [--check]`` (--check: exit 1 if it is stale)."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from deepdispatch.agents.profiles import hyperparameter_markdown

README = Path(__file__).resolve().parents[1] / "config" / "README.md"
START, END = "<!-- hyperparameters:start -->", "<!-- hyperparameters:end -->"


def render(text: str) -> str:
    """``text`` with the block between the markers replaced by the generated table."""
    pattern = re.compile(re.escape(START) + r".*?" + re.escape(END), re.S)
    if not pattern.search(text):
        raise SystemExit(f"{README}: markers {START} ... {END} not found")
    return pattern.sub(lambda _: f"{START}\n{hyperparameter_markdown()}{END}", text)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="only check that the table is current")
    args = p.parse_args()
    old = README.read_text()
    new = render(old)
    if args.check:
        return 0 if new == old else 1
    README.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
