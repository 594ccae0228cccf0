"""Rewrite the generated tables of the documentation from their one definition: the
hyperparameter table of config/README.md (deepdispatch.agents.profiles) and the method table
of docs/spec.md (deepdispatch.registry). Usage:
``python scripts/update_docs.py [--check]`` (--check: exit 1 if one is stale)."""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable
from pathlib import Path

from deepdispatch.agents.profiles import hyperparameter_markdown
from deepdispatch.registry import methods_markdown

ROOT = Path(__file__).resolve().parents[1]
# (file, marker name, generator): the block between <!-- NAME:start --> and <!-- NAME:end -->
BLOCKS: list[tuple[Path, str, Callable[[], str]]] = [
    (ROOT / "config" / "README.md", "hyperparameters", hyperparameter_markdown),
    (ROOT / "docs" / "spec.md", "methods", methods_markdown),
]


def render(text: str, name: str, generate: Callable[[], str], where: Path) -> str:
    """``text`` with the block between the markers of ``name`` replaced by ``generate()``."""
    start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
    pattern = re.compile(re.escape(start) + r".*?" + re.escape(end), re.S)
    if not pattern.search(text):
        raise SystemExit(f"{where}: markers {start} ... {end} not found")
    return pattern.sub(lambda _: f"{start}\n{generate()}{end}", text)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="only check that the tables are current")
    args = p.parse_args()
    stale = []
    for path, name, generate in BLOCKS:
        old = path.read_text()
        new = render(old, name, generate, path)
        if new != old:
            stale.append(path)
            if not args.check:
                path.write_text(new)
    if args.check and stale:
        print("stale: " + ", ".join(str(s.relative_to(ROOT)) for s in stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
