"""The reStructuredText pieces of the report's pages: escaped text, list tables, sections,
the pages' templates, and the standalone HTML page docutils makes of a page.

Every page of the report (the reproduction notes, the uncertain-demand stage, the study
regime) is built from these, so that text from results and configs (method names with
underscores, URLs, numbers that start a line) is escaped one way.

A page's wording lives in a Jinja2 template of ``deepdispatch/report/templates/``
(:func:`render`); the module that fills it computes the numbers and the sentences that
depend on them. Templates see :func:`cell`, :func:`literal`, :func:`section`,
:func:`list_table` and :func:`bullets` (the last three return text, one line per line), and
an undefined name in a template is an error, never an empty string.
"""

from __future__ import annotations

import functools
import re
from typing import Any

__all__ = ["escape", "cell", "literal", "bullets", "list_table", "section", "render", "TABLE_CSS",
           "rst_to_html"]

# text that rst would read as the start of a list, field list, directive or doctest
_BLOCK_START = re.compile(r"^([-+*:.>#]|\(?[0-9A-Za-z#]{1,4}[.)](\s|$))")


def escape(text: Any) -> str:
    """Escape the characters rst would read as markup inside running text.

    Parameters
    ----------
    text : Any
        The text (anything is converted with ``str``).

    Returns
    -------
    str
        The text with a backslash before each backslash, ``*``, backquote, ``|`` and ``_``.
    """
    s = str(text)
    for ch in ("\\", "*", "`", "|", "_"):
        s = s.replace(ch, "\\" + ch)
    return s


def cell(text: Any) -> str:
    """One table cell or list item of running text, escaped (one line).

    Parameters
    ----------
    text : Any
        The text; runs of white space (line breaks included) become one space.

    Returns
    -------
    str
        The escaped text; a backslash first where it would start a list, field list,
        directive or doctest.
    """
    s = escape(" ".join(str(text).split()))
    return "\\" + s if _BLOCK_START.match(s) else s


def literal(key: Any) -> str:
    """``key`` as inline literal text.

    Parameters
    ----------
    key : Any
        The text to show literally (a config key, a file name).

    Returns
    -------
    str
        ``key`` between double backquotes.
    """
    return f"``{key}``"


def bullets(items: list[str]) -> list[str]:
    """A bullet list of rst items (``- (none)`` when empty).

    Parameters
    ----------
    items : list[str]
        The items, rst already (see :func:`cell`).

    Returns
    -------
    list[str]
        One line per item.
    """
    return [f"- {x}" for x in items] if items else ["- (none)"]


def list_table(header: list[str], rows: list[list[str]],
               widths: list[int] | None = None) -> list[str]:
    """A ``list-table`` directive; cells are rst already (see :func:`cell`).

    Parameters
    ----------
    header : list[str]
        The header row.
    rows : list[list[str]]
        The body rows.
    widths : list[int], optional
        The columns' relative widths (the directive's ``:widths:``).

    Returns
    -------
    list[str]
        The directive's lines, ending in a blank one.
    """
    lines = [".. list-table::", "   :header-rows: 1"]
    if widths:
        lines.append("   :widths: " + " ".join(map(str, widths)))
    lines.append("")
    for row in [header, *rows]:
        for i, c in enumerate(row):
            mark = "   * -" if i == 0 else "     -"
            lines.append(f"{mark} {c}" if c else mark)
    return lines + [""]


def section(title: str, char: str = "-") -> list[str]:
    """A section title underlined with ``char``, blank lines around.

    Parameters
    ----------
    title : str
        The title.
    char : str, default "-"
        The underline character (its level in the page).

    Returns
    -------
    list[str]
        The lines.
    """
    return ["", title, char * len(title), ""]


@functools.cache
def _templates():
    # jinja2 and docutils are imported where a page is rendered: most report jobs write
    # tables and figures only and never load them
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.PackageLoader("deepdispatch.report", "templates"),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
        keep_trailing_newline=True, autoescape=False,
    )
    env.filters.update(cell=cell, literal=literal)
    env.globals.update(
        cell=cell, literal=literal,
        section=lambda title, char="-": "\n".join(section(title, char)),
        list_table=lambda header, rows, widths=None: "\n".join(list_table(header, rows, widths)),
        bullets=lambda items: "\n".join(bullets(list(items))),
    )
    return env


def render(template: str, **context: Any) -> str:
    """The page ``template`` filled with ``context``.

    Runs of blank lines are closed up to one and the page ends with one newline.

    Parameters
    ----------
    template : str
        A file of ``deepdispatch/report/templates/``: ``*.rst.j2`` for pages, ``*.md.j2`` for
        README blocks.
    **context : Any
        The names the template uses; an undefined one is an error.

    Returns
    -------
    str
        The page.
    """
    text = _templates().get_template(template).render(**context)
    return re.sub(r"\n{3,}", "\n\n", text).strip("\n") + "\n"


# Added to docutils' stylesheet: the tables take the page's width and their columns the
# list-table's widths, and long cells (URLs in the inputs' notes) wrap instead of running
# off the page.
TABLE_CSS = ("<style>table { width: 100%; table-layout: fixed; } "
             "td { overflow-wrap: anywhere; }</style>")


def rst_to_html(text: str) -> str:
    """A standalone HTML page from reStructuredText (docutils, embedded stylesheet).

    Parameters
    ----------
    text : str
        The page's reStructuredText.

    Returns
    -------
    str
        The HTML page, with :data:`TABLE_CSS` added to its head.
    """
    from docutils.core import publish_string  # only where a page is rendered (_templates)

    out = publish_string(
        text,
        writer="html5",
        settings_overrides={"embed_stylesheet": True, "report_level": 3, "halt_level": 4,
                            "output_encoding": "unicode"},
    )
    page = out if isinstance(out, str) else out.decode("utf-8")
    return page.replace("</head>", TABLE_CSS + "\n</head>", 1)
