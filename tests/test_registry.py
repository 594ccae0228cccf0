"""The registry of methods and blocks (deepdispatch.registry): its invariants, the config
schema and defaults it feeds, and that no other module spells out what it defines."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from deepdispatch import registry
from deepdispatch.agents.profiles import DEFAULT_TRAIN
from deepdispatch.config import METHOD_ENUMS, config_schema
from deepdispatch.stochastic.defaults import DEFAULTS as STOCHASTIC_DEFAULTS

ROOT = Path(__file__).resolve().parents[1]
NAMES = {m.name for m in registry.METHODS}
LABELS = {m.label for m in registry.METHODS}


def test_names_and_labels_are_unique():
    assert len(NAMES) == len(registry.METHODS)
    assert len(LABELS) == len(registry.METHODS)


@pytest.mark.parametrize("stage", sorted(registry.STAGES))
def test_methods_of_a_stage_are_told_apart_in_a_figure(stage):
    looks = [(registry.style(m)["color"], registry.style(m)["marker"])
             for m in registry.names(stage)]
    assert len(set(looks)) == len(looks)
    colours = [c for c, _ in looks]
    # with at most eight methods (the palette), no two share a colour
    if len(looks) <= 8:
        assert len(set(colours)) == len(colours)


def test_derived_methods_name_registered_bases():
    for m in registry.METHODS:
        if m.base is not None:
            assert m.base in NAMES, m.name
            assert set(m.stages) <= set(registry.method(m.base).stages) | {"stochastic"}, m.name


def test_rollout_bases_are_trained_methods():
    assert set(registry.config_methods("train.rollout.methods")) \
        <= set(registry.config_methods("train.methods"))


def test_a_method_must_have_a_known_family_and_stage():
    with pytest.raises(ValueError, match="family 'oracle'"):
        registry.Method("x", "X", "oracle", ("grid",), False, "#000000", "o", "x")
    with pytest.raises(ValueError, match="stages"):
        registry.Method("x", "X", "baseline", ("nowhere",), False, "#000000", "o", "x")
    with pytest.raises(ValueError, match="unknown method 'nope'"):
        registry.method("nope")
    with pytest.raises(ValueError, match="unknown stage"):
        registry.names("nowhere")


def test_order_label_style_and_seeding_of_unregistered_methods():
    assert sorted(["random", "mine", "opt", "ma_dqn", "aaa"], key=registry.rank) == [
        "opt", "ma_dqn", "random", "aaa", "mine"]
    assert registry.label("mine") == "mine"
    assert registry.style("mine")["marker"] == "x" and registry.style("mine")["color"] not in {
        registry.style(m)["color"] for m in ("opt", "ma_dqn", "greedy")}
    assert not registry.seeded("mine") and registry.seeded("random") \
        and not registry.seeded("greedy")
    assert sorted(["LDB", "XDB", "HDB", "MDB"], key=registry.block_rank) \
        == ["HDB", "MDB", "LDB", "XDB"]


def test_hindsight_is_the_one_method_that_is_not_online():
    assert registry.names(online=False) == ("hindsight",)


def test_config_schema_accepts_exactly_the_registry_s_methods():
    schema = config_schema()["properties"]
    for (section, path), allowed in METHOD_ENUMS.items():
        node = schema[section]
        for key in path:
            node = node["properties"][key]
        assert (node["items"] if "items" in node else node)["enum"] == list(allowed)
    assert METHOD_ENUMS[("stochastic", ("methods",))] == registry.names("stochastic")
    assert METHOD_ENUMS[("scale", ("methods",))] == registry.names("scale")
    assert set(METHOD_ENUMS[("baselines", ("methods",))]) == set(registry.names(family="baseline"))


def test_defaults_list_every_method_their_lists_accept():
    assert DEFAULT_TRAIN["methods"] == list(registry.config_methods("train.methods"))
    assert DEFAULT_TRAIN["rollout"]["methods"] \
        == list(registry.config_methods("train.rollout.methods"))
    assert STOCHASTIC_DEFAULTS["methods"] == list(registry.names("stochastic"))


# --- nothing else spells out a label or a list of methods ------------------------------
def _python_files():
    files = (sorted((ROOT / "src" / "deepdispatch").rglob("*.py"))
             + sorted((ROOT / "workflow" / "scripts").glob("*.py")))
    return [p for p in files if p.name != "registry.py"]


# Modules that define something per trained algorithm: their dicts keyed by method are those
# definitions (the hyperparameter classes and profiles), not lists of methods.
_KEYED_DEFINITIONS = {"src/deepdispatch/agents/profiles.py"}


def _spelled_out(tree: ast.AST, keyed_definitions: bool = False) -> list[str]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in LABELS:
            found.append(f"line {node.lineno}: the label {node.value!r}")
        elements = None
        if isinstance(node, (ast.List, ast.Tuple, ast.Set)):
            elements = node.elts
        elif isinstance(node, ast.Dict) and not keyed_definitions:
            elements = [k for k in node.keys if k is not None]
        if elements and len(elements) >= 2 and all(
                isinstance(e, ast.Constant) and isinstance(e.value, str) and e.value in NAMES
                for e in elements):
            found.append(f"line {node.lineno}: a list of methods {[e.value for e in elements]}")
    return found


def test_no_python_module_outside_the_registry_spells_out_labels_or_method_lists():
    problems = []
    for path in _python_files():
        rel = path.relative_to(ROOT).as_posix()
        tree = ast.parse(path.read_text(), filename=str(path))
        for where in _spelled_out(tree, keyed_definitions=rel in _KEYED_DEFINITIONS):
            problems.append(f"{rel} {where}")
    assert not problems, "\n".join(problems)


_QUOTED = "|".join(re.escape(n) for n in sorted(NAMES, key=len, reverse=True))
_LIST_OF_NAMES = re.compile(rf"[\[({{]\s*[\"']?(?:{_QUOTED})[\"']?\s*,"
                            rf"\s*[\"']?(?:{_QUOTED})[\"']?\s*[,\])}}]")


def test_no_rule_or_schema_spells_out_labels_or_method_lists():
    files = (sorted((ROOT / "workflow").rglob("*.smk"))
             + sorted((ROOT / "src" / "deepdispatch" / "schemas").rglob("*.yaml")))
    problems = []
    for path in files:
        for i, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#", 1)[0]
            if path.suffix == ".yaml" and "enum:" not in code:  # prose may name methods
                code = ""
            if _LIST_OF_NAMES.search(code):
                problems.append(f"{path.relative_to(ROOT)} line {i}: "
                                f"a list of methods: {line.strip()}")
            for lab in LABELS:
                if re.search(rf"[\"']{re.escape(lab)}[\"']", code):
                    problems.append(f"{path.relative_to(ROOT)} line {i}: the label {lab!r}")
    assert not problems, "\n".join(problems)


def test_the_scan_finds_what_it_looks_for():
    tree = ast.parse('A = ("greedy", "random")\nB = {"opt": 1, "mpc": 2}\n'
                     'C = "MPC-SAA"\nD = ["greedy", "x"]\n')
    found = _spelled_out(tree)
    assert [f.split(":")[0] for f in found] == ["line 1", "line 2", "line 3"]
    assert _LIST_OF_NAMES.search("methods=[ma_dqn, sa_dqn]") \
        and not _LIST_OF_NAMES.search("[ma_dqn]")


def test_spec_holds_the_generated_method_table():
    text = (ROOT / "docs" / "spec.md").read_text()
    start, end = "<!-- methods:start -->\n", "<!-- methods:end -->"
    assert start in text and end in text
    assert text[text.index(start) + len(start):text.index(end)] == registry.methods_markdown(), \
        "run: python scripts/update_docs.py"


def test_each_method_names_the_module_that_builds_it():
    import importlib.util

    for m in registry.METHODS:
        assert m.built_by.startswith("deepdispatch.") and importlib.util.find_spec(m.built_by), \
            m.name
