"""deepdispatch.report.rst: escaping, and the templates the report's pages are rendered from."""

from __future__ import annotations

from pathlib import Path

import jinja2
import pytest

from deepdispatch.report import rst

TEMPLATES = Path(rst.__file__).parent / "templates"


def test_cell_escapes_markup_and_block_starts():
    assert rst.cell("ma_dqn *best*") == r"ma\_dqn \*best\*"
    assert rst.cell("1. first") == r"\1. first"
    assert rst.cell("two\n  lines") == "two lines"


def test_template_helpers_return_text():
    env = rst._templates()
    out = env.from_string("{{ section('Title') }}\n{{ 'a_b' | cell }}\n"
                          "{{ list_table(['x', 'y'], [['1', '2']]) }}\n{{ bullets([]) }}").render()
    assert "\nTitle\n-----\n" in out
    assert r"a\_b" in out
    assert ".. list-table::\n   :header-rows: 1\n\n   * - x\n     - y\n   * - 1\n     - 2\n" in out
    assert out.rstrip().endswith("- (none)")


def test_undefined_name_in_a_template_is_an_error():
    with pytest.raises(jinja2.UndefinedError, match="missing"):
        rst._templates().from_string("{{ missing }}").render()


@pytest.mark.parametrize("name", sorted(p.name for p in TEMPLATES.glob("*.j2")))
def test_every_template_parses(name):
    rst._templates().get_template(name)


def test_render_closes_up_blank_lines(tmp_path, monkeypatch):
    env = jinja2.Environment(loader=jinja2.DictLoader({"t.rst.j2": "\n\nA\n\n\n\nB\n\n\n"}))
    monkeypatch.setattr(rst, "_templates", lambda: env)
    assert rst.render("t.rst.j2") == "A\n\nB\n"
