"""One docstring style: every public function, method and class of ``src/`` passes
``numpydoc lint`` with the checks of ``[tool.numpydoc_validation]`` in pyproject.toml
(parameters documented in order with descriptions, Returns/Yields sections, numpy-doc's
sections only). A property describes the attribute it is, so it needs no Returns section."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from numpydoc.hooks.validate_docstrings import parse_config, process_file

REPO = Path(__file__).resolve().parents[1]
SOURCES = sorted((REPO / "src").rglob("*.py"))
CONFIG = parse_config(REPO)


def _property_lines(path: Path) -> set[int]:
    """Line numbers (of the ``def``) of the functions decorated as properties."""
    lines = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.FunctionDef):
            names = {d.id if isinstance(d, ast.Name) else getattr(d, "attr", "")
                     for d in node.decorator_list}
            if names & {"property", "cached_property"}:
                lines.add(node.lineno)
    return lines


def test_the_checks_are_configured():
    assert {"PR01", "PR02", "RT01", "GL08"} <= set(CONFIG["checks"])
    # private names are left out, public ones are not
    assert CONFIG["exclude"].search("deepdispatch.plans._helper")
    assert not CONFIG["exclude"].search("deepdispatch.plans.write_plan")


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(REPO / "src")))
def test_numpydoc(path: Path):
    properties = _property_lines(path)
    findings = []
    for location, name, check, message in process_file(path, CONFIG):
        line = int(location.rsplit(":", 1)[1])
        if check == "RT01" and line in properties:
            continue
        findings.append(f"{path.relative_to(REPO)}:{line}: {name}: {check} {message}")
    assert not findings, "\n".join(findings)
