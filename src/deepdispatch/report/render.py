"""The table renderer: one :class:`Table` written as CSV, Markdown, LaTeX (booktabs) and HTML.

A table holds two frames: ``data`` (numbers, written to CSV for other tools) and ``body``
(display strings; row index and up to two column levels) rendered to the three text
formats. Rows whose first index level changes are separated by a rule, as in the study's
tables (one group per M). :func:`fmt_number` formats the cells; :func:`write_table`
writes a table's files.

The builders that fill tables from results live in :mod:`deepdispatch.report.tables`
(and :mod:`deepdispatch.stochastic.summary`); this module knows nothing of the study.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

__all__ = [
    "Table",
    "DASH",
    "PM",
    "FORMATS",
    "HTML_PAGE",
    "fmt_number",
    "latex_escape",
    "write_table",
]

DASH = "\u2013"  # shown for a missing value
PM = " \u00b1 "


def fmt_number(x: Any, digits: int = 2, std: Any = None) -> str:
    """A number with ``digits`` decimals, ``mean ± std`` when std is finite, or a dash.

    Parameters
    ----------
    x : Any
        The number; None, NaN, NA or an infinite value gives the dash, a value that is not a
        number its ``str``.
    digits : int, default 2
        Decimals of the number and of the std.
    std : Any, optional
        The standard deviation to append; None, NA or not finite: none.

    Returns
    -------
    str
        The cell's text.
    """
    if x is None or (isinstance(x, float) and math.isnan(x)) or x is pd.NA:
        return DASH
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(v):
        return DASH
    s = f"{v:.{digits}f}"
    if std is not None and std is not pd.NA:
        try:
            sd = float(std)
        except (TypeError, ValueError):
            sd = float("nan")
        if math.isfinite(sd):
            s += f"{PM}{sd:.{digits}f}"
    return s


@dataclass
class Table:
    """One table: numbers for CSV, display strings for Markdown/LaTeX/HTML.

    Attributes
    ----------
    name : str
        File stem under results/tables.
    title : str
        Caption first sentence.
    data : pandas.DataFrame
        The numbers, written to CSV for other tools.
    body : pandas.DataFrame
        Index = row labels (1 or more levels), columns = 1 or 2 levels of header labels;
        every cell a string.
    notes : list[str], default []
        Lines printed under the table (sources, units).
    label : str, optional
        The LaTeX label; None: ``tab:{name}``.
    """

    name: str
    title: str
    data: pd.DataFrame
    body: pd.DataFrame
    notes: list[str] = field(default_factory=list)
    label: str | None = None

    # --- header helpers -------------------------------------------------------------
    def _index_names(self) -> list[str]:
        return [str(n) if n is not None else "" for n in self.body.index.names]

    def _index_rows(self) -> list[list[str]]:
        """Row labels, with a repeated leading level blanked (group style)."""
        rows = []
        prev = None
        for idx in self.body.index:
            t = list(idx) if isinstance(idx, tuple) else [idx]
            labels = [str(x) for x in t]
            if len(labels) > 1 and prev is not None and labels[0] == prev:
                shown = [""] + labels[1:]
            else:
                shown = labels
            prev = labels[0]
            rows.append(shown)
        return rows

    def _groups_start(self) -> list[bool]:
        """True for the first row of each group of the leading index level (after row 0)."""
        first = [idx[0] if isinstance(idx, tuple) else idx for idx in self.body.index]
        return ([i > 0 and first[i] != first[i - 1] for i in range(len(first))]
                if self.body.index.nlevels > 1 else [False] * len(first))

    def _header_levels(self) -> list[list[tuple[str, int]]]:
        """Column header rows as (text, span) runs."""
        cols = self.body.columns
        if cols.nlevels == 1:
            return [[(str(c), 1) for c in cols]]
        top: list[tuple[str, int]] = []
        for c in cols:
            t = str(c[0])
            if top and top[-1][0] == t:
                top[-1] = (t, top[-1][1] + 1)
            else:
                top.append((t, 1))
        bottom = [(str(c[1]), 1) for c in cols]
        return [top, bottom]

    def flat_columns(self) -> list[str]:
        """The column headers as one row: two levels joined by a space.

        Returns
        -------
        list[str]
            One header per column of ``body``.
        """
        cols = self.body.columns
        if cols.nlevels == 1:
            return [str(c) for c in cols]
        return [f"{a} {b}".strip() if b else str(a) for a, b in cols]

    # --- renderers -------------------------------------------------------------------------
    def to_markdown(self) -> str:
        """The table as Markdown: bold title, a pipe table, the notes under it.

        Returns
        -------
        str
            The Markdown, ending in a newline.
        """
        header = self._index_names() + self.flat_columns()
        lines = [f"**{self.title}**", ""]
        lines.append("| " + " | ".join(_md(h) for h in header) + " |")
        n_idx = len(self._index_names())
        lines.append("|" + "|".join([":---"] * n_idx + ["---:"] * (len(header) - n_idx)) + "|")
        for labels, (_, row) in zip(self._index_rows(), self.body.iterrows(), strict=True):
            lines.append("| " + " | ".join(_md(x) for x in [*labels, *map(str, row.tolist())])
                         + " |")
        if self.notes:
            lines.append("")
            lines += [f"{_md_text(n)}  " for n in self.notes]
        return "\n".join(lines) + "\n"

    def to_latex(self) -> str:
        """The table as a LaTeX ``table`` float (booktabs rules, a rule between row groups).

        The notes follow in a footnote-size minipage under the tabular.

        Returns
        -------
        str
            The LaTeX, ending in a newline.
        """
        n_idx = len(self._index_names())
        n_cols = n_idx + self.body.shape[1]
        spec = "@{}" + "l" * n_idx + "r" * self.body.shape[1] + "@{}"
        out = ["\\begin{table}[htbp]", "\\centering", f"\\caption{{{latex_escape(self.title)}}}"]
        out.append(f"\\label{{{self.label or 'tab:' + self.name}}}")
        out.append(f"\\begin{{tabular}}{{{spec}}}")
        out.append("\\toprule")
        levels = self._header_levels()
        for li, level in enumerate(levels):
            last = li == len(levels) - 1
            cells = [latex_escape(n) if last else "" for n in self._index_names()]
            rules = []
            col = n_idx + 1
            for text, span in level:
                if span > 1:
                    cells.append(f"\\multicolumn{{{span}}}{{c}}{{{latex_escape(text)}}}")
                    rules.append(f"\\cmidrule(lr){{{col}-{col + span - 1}}}")
                else:
                    cells.append(latex_escape(text))
                col += span
            out.append(" & ".join(cells) + " \\\\")
            if rules and not last:
                out.append(" ".join(rules))
        out.append("\\midrule")
        for labels, new_group, (_, row) in zip(
            self._index_rows(), self._groups_start(), self.body.iterrows(), strict=True
        ):
            if new_group:
                out.append("\\midrule")
            cells = [latex_escape(x) for x in [*labels, *map(str, row.tolist())]]
            assert len(cells) == n_cols
            out.append(" & ".join(cells) + " \\\\")
        out.append("\\bottomrule")
        out.append("\\end{tabular}")
        if self.notes:
            out.append("\\par\\smallskip")
            out.append("\\begin{minipage}{0.95\\linewidth}\\footnotesize")
            out += [latex_escape(n) + "\\par" for n in self.notes]
            out.append("\\end{minipage}")
        out.append("\\end{table}")
        return "\n".join(out) + "\n"

    def to_html(self, standalone: bool = True) -> str:
        """The table as HTML (a rule above each row group, the notes under it).

        Parameters
        ----------
        standalone : bool, default True
            A whole page (:data:`HTML_PAGE`, with its style); False: the table element and the
            notes only.

        Returns
        -------
        str
            The HTML.
        """
        e = html.escape
        n_idx = len(self._index_names())
        levels = self._header_levels()
        parts = ["<table class=\"dd\">", f"<caption>{e(self.title)}</caption>", "<thead>"]
        for li, level in enumerate(levels):
            last = li == len(levels) - 1
            cells = [f"<th>{e(n) if last else ''}</th>" for n in self._index_names()]
            for text, span in level:
                cs = f" colspan=\"{span}\"" if span > 1 else ""
                cells.append(f"<th{cs}>{e(text)}</th>")
            parts.append("<tr>" + "".join(cells) + "</tr>")
        parts.append("</thead>")
        parts.append("<tbody>")
        for labels, new_group, (_, row) in zip(
            self._index_rows(), self._groups_start(), self.body.iterrows(), strict=True
        ):
            cls = " class=\"group\"" if new_group else ""
            cells = [f"<th>{e(x)}</th>" for x in labels[:n_idx]]
            cells += [f"<td>{e(str(x))}</td>" for x in row.tolist()]
            parts.append(f"<tr{cls}>" + "".join(cells) + "</tr>")
        parts.append("</tbody></table>")
        if self.notes:
            parts += [f"<p class=\"note\">{e(n)}</p>" for n in self.notes]
        body = "\n".join(parts)
        if not standalone:
            return body
        return HTML_PAGE.format(title=e(self.title), body=body)

    def to_csv(self, path: str | Path) -> None:
        """Write ``data`` (the numbers, not the display strings) as CSV without its index.

        Parameters
        ----------
        path : str or Path
            The file to write.
        """
        self.data.to_csv(path, index=False)


HTML_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font-family: sans-serif; font-size: 14px; margin: 1em; }}
table.dd {{ border-collapse: collapse; }}
table.dd caption {{ font-weight: bold; text-align: left; padding-bottom: .5em; }}
table.dd th, table.dd td {{ padding: 2px 8px; }}
table.dd thead tr:last-child th {{ border-bottom: 1px solid #000; }}
table.dd thead tr:first-child th {{ border-top: 2px solid #000; }}
table.dd tbody tr:last-child td, table.dd tbody tr:last-child th {{ border-bottom: 2px solid #000; }}
table.dd tr.group td, table.dd tr.group th {{ border-top: 1px solid #000; }}
table.dd td {{ text-align: right; font-variant-numeric: tabular-nums; }}
table.dd tbody th {{ text-align: left; font-weight: normal; }}
p.note {{ font-size: 12px; color: #333; margin: .2em 0; }}
</style></head>
<body>
{body}
</body></html>
"""  # noqa: E501 (a CSS rule of the page; a line break would change the page written)

_LATEX_SPECIAL = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "\u00b1": r"$\pm$",
    "\u2013": "--",
    "\u2264": r"$\leq$",
    "\u2248": r"$\approx$",
    "\u2265": r"$\geq$",
    "\u00d7": r"$\times$",
    "\u0302": "",
}


def latex_escape(text: str) -> str:
    """Escape LaTeX's special characters (and map ± – ≤ ≥ × to math).

    Parameters
    ----------
    text : str
        The text (anything is converted with ``str``).

    Returns
    -------
    str
        The escaped text.
    """
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in str(text))


def _md(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _md_text(text: str) -> str:
    return str(text).replace("\n", " ")


FORMATS = ("csv", "md", "tex", "html")


def write_table(table: Table, folder: str | Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Write ``{name}.{csv,md,tex,html}`` (or the given ``formats``) under ``folder``.

    Parameters
    ----------
    table : Table
        The table.
    folder : str or Path
        Where to write; created if missing.
    formats : Sequence[str], default FORMATS
        The extensions to write, of ``csv``, ``md``, ``tex``, ``html``.

    Returns
    -------
    list[Path]
        The files written, in the order of ``formats``.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    writers = {
        "csv": table.to_csv,
        "md": lambda p: p.write_text(table.to_markdown()),
        "tex": lambda p: p.write_text(table.to_latex()),
        "html": lambda p: p.write_text(table.to_html()),
    }
    paths = []
    for ext in formats:
        path = folder / f"{table.name}.{ext}"
        writers[ext](path)
        paths.append(path)
    return paths
