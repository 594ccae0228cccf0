"""Tables: one :class:`Table` written as CSV, Markdown, LaTeX (booktabs) and HTML.

A table holds two frames: ``data`` (numbers, written to CSV for other tools) and ``body``
(display strings; row index and up to two column levels) rendered to the three text
formats. Rows whose first index level changes are separated by a rule, as in the study's
tables (one group per M).

Builders (``*_table``) turn the evaluation frames of :mod:`deepdispatch.evaluate` into
tables; every number in them comes from results or from the study's transcribed figures.
"""

from __future__ import annotations

import html
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from deepdispatch.agents.profiles import PAPER_SUFFIX
from deepdispatch.evaluate import (
    StudyFigures,
    block_rank,
    study_layout,
    study_values,
)
from deepdispatch.results import study_method

__all__ = [
    "Table",
    "METHOD_LABELS",
    "method_label",
    "fmt_number",
    "latex_escape",
    "write_table",
    "action_space_table",
    "hyperparameter_table",
    "profit_layout_table",
    "gap_layout_table",
    "recipe_gap_table",
    "m3n5_table",
    "cost_table",
    "gap_summary_table",
    "replay_table",
]

METHOD_LABELS = {
    "opt": "OPT",
    "ma_dqn": "MA-DQN",
    "sa_dqn": "SA-DQN",
    "ma_dqn_rollout": "MA-DQN + rollout",
    "sa_dqn_rollout": "SA-DQN + rollout",
    "ma_dqn_paper": "MA-DQN, study's recipe",
    "sa_dqn_paper": "SA-DQN, study's recipe",
    "greedy": "Greedy",
    "random": "Random",
}
DASH = "\u2013"  # shown for a missing value
PM = " \u00b1 "


def method_label(method: str) -> str:
    return METHOD_LABELS.get(method, method)


def fmt_number(x: Any, digits: int = 2, std: Any = None) -> str:
    """A number with ``digits`` decimals, ``mean ± std`` when std is finite, or a dash."""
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

    name: file stem under results/tables; title: caption first sentence; notes: lines
    printed under the table (sources, units). body: index = row labels (1 or more levels),
    columns = 1 or 2 levels of header labels; every cell a string.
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
        return [i > 0 and first[i] != first[i - 1] for i in range(len(first))] if self.body.index.nlevels > 1 else [False] * len(first)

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
        cols = self.body.columns
        if cols.nlevels == 1:
            return [str(c) for c in cols]
        return [f"{a} {b}".strip() if b else str(a) for a, b in cols]

    # --- renderers -------------------------------------------------------------------------
    def to_markdown(self) -> str:
        header = self._index_names() + self.flat_columns()
        lines = [f"**{self.title}**", ""]
        lines.append("| " + " | ".join(_md(h) for h in header) + " |")
        n_idx = len(self._index_names())
        lines.append("|" + "|".join([":---"] * n_idx + ["---:"] * (len(header) - n_idx)) + "|")
        for labels, (_, row) in zip(self._index_rows(), self.body.iterrows(), strict=True):
            lines.append("| " + " | ".join(_md(x) for x in [*labels, *map(str, row.tolist())]) + " |")
        if self.notes:
            lines.append("")
            lines += [f"{_md_text(n)}  " for n in self.notes]
        return "\n".join(lines) + "\n"

    def to_latex(self) -> str:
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
"""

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
    """Escape LaTeX's special characters (and map ± – ≤ ≥ × to math)."""
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in str(text))


def _md(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _md_text(text: str) -> str:
    return str(text).replace("\n", " ")


FORMATS = ("csv", "md", "tex", "html")


def write_table(table: Table, folder: str | Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Write ``{name}.{csv,md,tex,html}`` (or the given ``formats``) under ``folder``."""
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


# --- builders ------------------------------------------------------------------------------
def action_space_table(
    decode: Callable[[int, int, int], Sequence[int]], M: int = 2, N: int = 2,
    study: StudyFigures | None = None,
) -> Table:
    """The single-agent joint action space (the study's Table 1), from ``decode``.

    decode(index, M, N) -> (N,) per-aircraft paper codes (0 = recharge, k = vertiport k).
    Actions are numbered a_1.. as in the study; aircraft columns 1..N (study numbering;
    our aircraft i is the study's aircraft i + 1).
    """
    n_actions = (M + 1) ** N
    codes = np.array([np.asarray(decode(i, M, N), dtype=int) for i in range(n_actions)])
    if codes.shape != (n_actions, N):
        raise ValueError(f"decoder returned shape {codes.shape}, expected {(n_actions, N)}")
    data = pd.DataFrame(codes, columns=[f"aircraft_{i + 1}" for i in range(N)])
    data.insert(0, "index", np.arange(n_actions))
    data.insert(1, "action", [f"a_{i + 1}" for i in range(n_actions)])
    body = pd.DataFrame(codes.astype(str), columns=[f"aircraft {i + 1}" for i in range(N)])
    body.index = pd.Index([f"a_{i + 1}" for i in range(n_actions)], name="Action")
    ref = study.table_ref("action_space") if study else "the study's Table 1"
    return Table(
        name="action_space",
        title=f"Action space of the single agent (M = {M}, N = {N})",
        data=data,
        body=body,
        notes=[
            "Generated by the joint-action environment's decoder (deepdispatch.envs.joint."
            "decode_joint_action); aircraft 0 is the most significant base-(M+1) digit.",
            "Codes: 0 = recharge, k = fly to (or wait at) vertiport k. Aircraft are numbered "
            f"from 1 as in {ref}.",
        ],
    )


# Rows of the study's hyperparameter table and the keys under which an agent's
# hyperparameters.json may record the value (stable-baselines3 names first).
HYPERPARAMETER_ROWS: list[tuple[str, str, tuple[str, ...]]] = [
    ("Learning rate", "learning_rate", ("learning_rate",)),
    ("Discount factor", "discount", ("gamma", "discount")),
    ("Exploration policy", "exploration", ("exploration_fraction", "exploration")),
    ("Initial exploration rate", "initial_exploration", ("exploration_initial_eps",)),
    ("Final exploration rate", "final_exploration", ("exploration_final_eps",)),
    ("Replay buffer size", "replay_buffer", ("buffer_size",)),
    ("Minibatch size", "minibatch", ("batch_size",)),
    ("Target Q-network update interval", "target_update_interval", ("target_update_interval",)),
    ("Hidden layers", "hidden_layers", ("policy_kwargs.net_arch", "net_arch", "hidden_layers")),
]


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dict -> {'a.b': value}."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _show(v: Any) -> str:
    if isinstance(v, list | tuple):
        return f"{len(v)} [" + ", ".join(map(str, v)) + "]" if all(isinstance(x, int | float) for x in v) else ", ".join(map(str, v))
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _values(runs: list[dict[str, Any]], keys: Sequence[str]) -> str:
    seen: list[str] = []
    for r in runs:
        for k in keys:
            if k in r:
                s = _show(r[k])
                if k == "exploration_fraction":
                    s = f"linear anneal over {s} of training"
                if s not in seen:
                    seen.append(s)
                break
    if not seen:
        return DASH
    if len(seen) == 1:
        return seen[0]
    try:
        nums = sorted(float(x) for x in seen)
        return f"varies: {nums[0]:g}..{nums[-1]:g} ({len(seen)} values)"
    except ValueError:
        return "varies: " + "; ".join(seen)


# Keys of hyperparameters.json that describe one run rather than a setting.
RUN_KEYS = {"case", "instance", "placement", "profit", "train_seconds", "seed", "best_episode",
            "method", "episodes_trained", "threads"}


def hyperparameter_table(used: dict[str, list[dict[str, Any]]], study: StudyFigures | None) -> Table:
    """Hyperparameters of both agents as used, beside the study's Table 2.

    used: method -> list of hyperparameters.json dicts (one per trained run). A value that
    differs between runs is shown as ``varies: a; b``. Keys the study's table lacks are
    listed after its rows with a dash in the study's column.
    """
    methods = [m for m in ("sa_dqn", "ma_dqn") if m in used] + [m for m in used if m not in ("sa_dqn", "ma_dqn")]
    flat = {m: [flatten(r) for r in used[m]] for m in methods}
    pub = (study.meta.get("hyperparameters", {}) if study else {}) or {}
    known = {k for _, _, keys in HYPERPARAMETER_ROWS for k in keys}
    rows, index = [], []
    for label, study_key, keys in HYPERPARAMETER_ROWS:
        row = []
        for m in methods:
            sm = study_method(m)
            row.append(_show(pub[sm][study_key]) if sm in pub and study_key in pub[sm] else DASH)
            row.append(_values(flat[m], keys))
        rows.append(row)
        index.append(label)
    extra = sorted({k for m in methods for r in flat[m] for k in r} - known - RUN_KEYS)
    for k in extra:
        row = []
        for m in methods:
            row += [DASH, _values(flat[m], (k,))]
        rows.append(row)
        index.append(k)
    cols = pd.MultiIndex.from_tuples(
        [(method_label(m), q) for m in methods for q in ("study", "ours")]
    )
    body = pd.DataFrame(rows, index=pd.Index(index, name="Hyperparameter"), columns=cols)
    data = body.copy()
    data.columns = [f"{m}_{q}" for m in methods for q in ("study", "ours")]
    data.insert(0, "hyperparameter", index)
    n_runs = ", ".join(f"{method_label(m)}: {len(used[m])} run(s)" for m in methods)
    return Table(
        name="hyperparameters",
        title="Hyperparameters of the DQN agents, as used, beside the study's",
        data=data.reset_index(drop=True),
        body=body,
        notes=[
            f"Ours: read from results/train/<method>/seed<seed>/<case>/hyperparameters.json ({n_runs}).",
            f"Study: {study.table_ref('hyperparameters') if study else 'not available'}.",
        ],
    )


def _layout_body(wide: pd.DataFrame, digits: int, std_shown: bool) -> pd.DataFrame:
    """Display strings of a :func:`study_layout` frame (N, quantity) -> 'N = n' / 'ours'."""
    Ns = list(dict.fromkeys(n for n, _ in wide.columns))
    qs = [q for q in dict.fromkeys(q for _, q in wide.columns) if q != "ours_std"]
    cols, data = [], {}
    for n in Ns:
        for q in qs:
            if q == "ours":
                std = wide[(n, "ours_std")] if std_shown and (n, "ours_std") in wide.columns else None
                vals = [fmt_number(v, digits, None if std is None else std.iloc[i]) for i, v in enumerate(wide[(n, q)])]
            else:
                vals = [fmt_number(v, digits) for v in wide[(n, q)]]
            cols.append((f"N = {n}", q))
            data[(f"N = {n}", q)] = vals
    body = pd.DataFrame(data, index=wide.index)
    body.columns = pd.MultiIndex.from_tuples(cols)
    body.index = pd.MultiIndex.from_tuples(
        [(f"M = {m}", b) for m, b in wide.index], names=["", "block"]
    ) if len(wide.index) else body.index
    return body


def _layout_data(wide: pd.DataFrame) -> pd.DataFrame:
    data = wide.copy()
    data.columns = [f"N{n}_{q}" for n, q in wide.columns]
    return data.reset_index()


def profit_layout_table(stats: pd.DataFrame, method: str, study: StudyFigures | None = None) -> Table:
    """Operating profit of one method in the study's layout, the study's values beside.

    stats: :func:`deepdispatch.evaluate.run_stats` output.
    """
    s = stats[stats["method"] == method]
    sv = study_values(study, "profit", method)
    multi = bool((s["n_runs"] > 1).any())
    wide = study_layout(s, "profit_mean", sv, std="profit_std" if multi else None)
    key = f"profit_{method}"
    ref = study.table_ref(key) if study is not None and key in study.meta.get("tables", {}) else None
    notes = ["Operating profit in dollars per episode (SPEC section 4)."]
    if multi:
        notes.append("Ours: mean \u00b1 sample standard deviation over seeds.")
    if sv is not None:
        notes.append(f"Study: {ref or study.citation}. Our demand and price inputs differ from the study's, "
                     "so absolute profits differ; compare gaps.")
    else:
        notes.append("The study published no figures for this method.")
    return Table(
        name=key,
        title=f"Operating profit ($) of {method_label(method)}",
        data=_layout_data(wide),
        body=_layout_body(wide, 2, multi),
        notes=notes,
    )


def gap_layout_table(gaps: pd.DataFrame, method: str, study: StudyFigures | None = None) -> Table:
    """Optimality gap (percent) of one method in the study's layout, the study's beside."""
    g = gaps[gaps["method"] == method]
    sv = study_values(study, "gap", method)
    multi = bool((g["n_runs"] > 1).any())
    wide = study_layout(g, "gap_percent_mean", sv, std="gap_percent_std" if multi else None)
    key = f"gap_{method}"
    ref = study.table_ref(key) if study is not None and key in study.meta.get("tables", {}) else None
    notes = ["Optimality gap (OPT - method) / OPT in percent, per case."]
    if len(g):
        notes.append(
            f"Ours over {int(g['gap_percent_mean'].notna().sum())} case(s): mean "
            f"{fmt_number(g['gap_percent_mean'].mean())}%, max {fmt_number(g['gap_percent_mean'].max())}%."
        )
    if multi:
        notes.append("Ours: mean \u00b1 sample standard deviation over seeds.")
    if sv is not None:
        notes.append(f"Study: {ref or study.citation}.")
    return Table(
        name=key,
        title=f"Optimality gap (%) of {method_label(method)} with respect to OPT",
        data=_layout_data(wide),
        body=_layout_body(wide, 2, multi),
        notes=notes,
    )


def recipe_gap_table(gaps: pd.DataFrame, method: str, study: StudyFigures | None = None) -> Table:
    """The study's published gap | the study's recipe run here (``{method}_paper``) | our
    profile (``method``), per case in the study's layout (mean over seeds)."""
    recipe = f"{method}{PAPER_SUFFIX}"
    keys = ["M", "block", "N"]
    cases = gaps[gaps["method"].isin([method, recipe])][keys].drop_duplicates()
    sv = study_values(study, "gap", method)
    cols = {"study": sv.set_index(keys)["value"] if sv is not None else pd.Series(dtype=float)}
    for label, m in (("study's recipe", recipe), ("ours", method)):
        cols[label] = gaps[gaps["method"] == m].set_index(keys)["gap_percent_mean"]
    long = pd.DataFrame({k: v.reindex(pd.MultiIndex.from_frame(cases)) for k, v in cols.items()})
    wide = long.unstack("N").swaplevel(0, 1, axis=1)
    Ns = sorted({n for n, _ in wide.columns})
    quantities = list(cols)
    wide = wide.reindex(columns=pd.MultiIndex.from_product([Ns, quantities], names=["N", "quantity"]))
    order = sorted(wide.index, key=lambda mb: (mb[0], block_rank(mb[1])))
    wide = wide.reindex(pd.MultiIndex.from_tuples(order, names=["M", "block"])) if order else wide
    body = pd.DataFrame({(f"N = {n}", q): [fmt_number(v) for v in wide[(n, q)]] for n in Ns for q in quantities},
                        index=pd.MultiIndex.from_tuples([(f"M = {m}", b) for m, b in wide.index],
                                                        names=["", "block"]) if len(wide.index) else None)
    key = f"gap_{method}"
    ref = study.table_ref(key) if study is not None and key in study.meta.get("tables", {}) else "not published"
    notes = ["Optimality gap (OPT - method) / OPT in percent.",
             f"study: the study's published gap of {method_label(method)} ({ref}).",
             f"study's recipe: {method_label(recipe)} run here (profile paper: the study's hyperparameter "
             "table, our choices where it is silent).",
             f"ours: {method_label(method)} with the configured profile."]
    for label, m in (("study's recipe", recipe), ("ours", method)):
        g = gaps[gaps["method"] == m]["gap_percent_mean"].dropna()
        if len(g):
            notes.append(f"{label}: mean {fmt_number(g.mean())}%, max {fmt_number(g.max())}% over {len(g)} case(s)"
                         + (" (mean over seeds)." if (gaps[gaps["method"] == m]["n_runs"] > 1).any() else "."))
    if sv is not None and len(sv):
        notes.append(f"study: mean {fmt_number(sv['value'].mean())}%, max {fmt_number(sv['value'].max())}% "
                     f"over {len(sv)} case(s).")
    return Table(name=f"gap_recipes_{method}",
                 title=f"Optimality gap (%) of {method_label(method)}: the study's, its recipe here, ours",
                 data=_layout_data(wide), body=body, notes=notes)


def m3n5_table(stats: pd.DataFrame, gaps: pd.DataFrame, study: StudyFigures | None = None,
               M: int = 3, N: int = 5) -> Table:
    """Single-agent vs multi-agent vs optimiser at one (M, N): profits and gaps, study beside."""
    methods = [m for m in ("sa_dqn", "ma_dqn", "opt") if m in set(stats["method"])]
    s = stats[(stats["M"] == M) & (stats["N"] == N)]
    g = gaps[(gaps["M"] == M) & (gaps["N"] == N)]
    blocks = sorted(set(s["block"]), key=block_rank)
    sp = study.profits if study is not None else pd.DataFrame(columns=["method", "M", "N", "block", "profit_usd"])
    sg = study.gaps if study is not None else pd.DataFrame(columns=["method", "M", "N", "block", "gap_percent"])

    def one(df, method, block, col):
        v = df[(df["method"] == method) & (df["block"] == block)]
        if "M" in v.columns:
            v = v[(v["M"] == M) & (v["N"] == N)]
        return float(v[col].iloc[0]) if len(v) else np.nan

    data_rows, body_rows = [], []
    for b in blocks:
        d: dict[str, Any] = {"block": b}
        cells = []
        for m in methods:
            ours, pub = one(s, m, b, "profit_mean"), one(sp, m, b, "profit_usd")
            std = one(s, m, b, "profit_std")
            d[f"{m}_profit"], d[f"{m}_profit_std"], d[f"{m}_profit_study"] = ours, std, pub
            cells += [fmt_number(ours, 2, std), fmt_number(pub)]
        for m in methods:
            if m == "opt":
                continue
            ours, pub = one(g, m, b, "gap_percent_mean"), one(sg, m, b, "gap_percent")
            d[f"{m}_gap_percent"], d[f"{m}_gap_percent_study"] = ours, pub
            cells += [fmt_number(ours, 2, one(g, m, b, "gap_percent_std")), fmt_number(pub)]
        data_rows.append(d)
        body_rows.append(cells)
    cols = [(f"{method_label(m)} profit ($)", q) for m in methods for q in ("ours", "study")]
    cols += [(f"{method_label(m)} gap (%)", q) for m in methods if m != "opt" for q in ("ours", "study")]
    body = pd.DataFrame(body_rows, index=pd.Index(blocks, name="block"),
                        columns=pd.MultiIndex.from_tuples(cols) if cols else None)
    notes = [f"M = {M} vertiports, N = {N} aircraft; gap = (OPT - method) / OPT."]
    if study is not None:
        notes.append(f"Study: {study.table_ref('profit_m3_n5')} (profits) and {study.table_ref('gap_m3_n5')} (gaps).")
    if "sa_dqn" not in methods:
        notes.append("SA-DQN is not configured or produced no result for this case.")
    return Table(
        name=f"m{M}_n{N}_methods",
        title=f"Single-agent vs multi-agent DQN vs optimiser (M = {M}, N = {N})",
        data=pd.DataFrame(data_rows),
        body=body,
        notes=notes,
    )


def cost_table(stats: pd.DataFrame, study: StudyFigures | None = None) -> Table:
    """Computational cost per case: optimiser solve seconds vs agent training seconds.

    stats: run_stats (train_seconds_mean, solve_seconds_mean). Where rollout rows exist, a
    column gives their rollout + local search seconds (spent after, and on top of, the
    training of the same network). Summary rows give the total
    and the mean per case, and the study's reported cost per case (no per-case times were
    published).
    """
    cols = [("opt", "solve_seconds_mean", "OPT solve (s)")]
    present = set(stats["method"])
    for m in ("ma_dqn", "sa_dqn"):
        if m in present:
            cols.append((m, "train_seconds_mean", f"{method_label(m)} train (s)"))
        # a rollout row's solve_seconds are its rollout and local search, after training
        if f"{m}_rollout" in present:
            cols.append((f"{m}_rollout", "solve_seconds_mean", f"{method_label(m)} rollout + search (s)"))
    case_rows = stats[CASE_COLS].drop_duplicates()
    case_rows = case_rows.assign(_b=case_rows["block"].map(lambda b: "{}{}".format(*block_rank(b))))
    case_rows = case_rows.sort_values(["M", "N", "_b"]).drop(columns="_b")
    data = case_rows.reset_index(drop=True).copy()
    for m, col, _ in cols:
        v = stats[stats["method"] == m].set_index("case")[col]
        data[f"{m}_{col.replace('_mean', '')}"] = data["case"].map(v)
    value_cols = [f"{m}_{c.replace('_mean', '')}" for m, c, _ in cols]
    body_rows = [[fmt_number(r[c], 1) for c in value_cols] for _, r in data.iterrows()]
    index = [(f"M = {r.M}", f"N = {r.N}", r.block) for r in data.itertuples()]
    totals = [fmt_number(data[c].sum(min_count=1), 1) for c in value_cols]
    means = [fmt_number(data[c].mean(), 1) for c in value_cols]
    body_rows += [totals, means]
    index += [("all cases", "", "total"), ("all cases", "", "mean per case")]
    notes = []
    if study is not None:
        costs = study.meta.get("costs", {})
        pub = []
        for m, _, _ in cols:
            c = costs.get(m)
            if c:
                secs = c.get("seconds_per_case")
                sign = {"about": "\u2248 ", "under": "< "}.get(c.get("relation"), "")
                pub.append(sign + fmt_number(secs, 0) if secs is not None else DASH)
                notes.append(f"Study, {method_label(m)}: {c.get('qualifier')} ({c.get('hardware')}; {c.get('software')}).")
            else:
                pub.append(DASH)
        body_rows.append(pub)
        index.append(("study", "", "reported per case"))
        notes.append(f"Study: {study.citation}, section 'Experimental Configuration' and Conclusion; "
                     "it published no per-case times.")
    notes.insert(0, "Wall-clock seconds per run (mean over seeds for seeded methods), measured by the producing rules.")
    if any(m.endswith("_rollout") for m, _, _ in cols):
        notes.insert(1, "Rollout + search: the rollout and local search of a trained network's plan "
                        "(rows 'DQN + rollout'), on top of that network's training time.")
    body = pd.DataFrame(body_rows, index=pd.MultiIndex.from_tuples(index, names=["", "", "block"]),
                        columns=[label for _, _, label in cols])
    return Table(name="compute_cost", title="Computational cost: optimiser solve time vs agent training time",
                 data=data, body=body, notes=notes)


CASE_COLS = ["case", "M", "N", "block"]


def gap_summary_table(summary: pd.DataFrame, study: StudyFigures | None = None) -> Table:
    """Mean (with its 95% bootstrap interval over the runs), max and min optimality gap
    per method, the worst single run, the study's figures beside."""
    rows = []
    has_runs = "gap_percent_ci_low" in summary.columns
    for r in summary.itertuples():
        sc = getattr(r, "study_cases", np.nan)
        row = [
            str(r.cases), DASH if pd.isna(sc) else str(int(sc)),
            fmt_number(r.gap_percent_mean), fmt_number(getattr(r, "study_gap_percent_mean", np.nan)),
        ]
        if has_runs:
            lo, hi = r.gap_percent_ci_low, r.gap_percent_ci_high
            row += [str(r.runs), str(r.seeds),
                    DASH if pd.isna(lo) else f"{fmt_number(lo)}\u2013{fmt_number(hi)}",
                    fmt_number(r.gap_percent_seed_std)]
        row += [
            fmt_number(r.gap_percent_max) + (f" ({r.case_max})" if isinstance(r.case_max, str) else ""),
            fmt_number(getattr(r, "study_gap_percent_max", np.nan)),
            fmt_number(r.gap_percent_min) + (f" ({r.case_min})" if isinstance(r.case_min, str) else ""),
            fmt_number(getattr(r, "study_gap_percent_min", np.nan)),
        ]
        if has_runs:
            worst = getattr(r, "case_run_max", None)
            seed = getattr(r, "seed_run_max", None)
            where = f" ({worst}" + (f", seed {int(seed)})" if pd.notna(seed) else ")") if isinstance(worst, str) else ""
            row.append(fmt_number(getattr(r, "gap_percent_run_max", np.nan)) + where)
        rows.append(row)
    cols = [("cases", "ours"), ("cases", "study"), ("mean gap (%)", "ours"), ("mean gap (%)", "study")]
    if has_runs:
        cols += [("runs", "ours"), ("seeds per case", "ours"), ("mean gap 95% CI (%)", "ours"),
                 ("std over seeds (%)", "ours")]
    cols += [("max gap (%)", "ours"), ("max gap (%)", "study"), ("min gap (%)", "ours"), ("min gap (%)", "study")]
    if has_runs:
        cols += [("worst run (%)", "ours")]
    body = pd.DataFrame(rows, index=pd.Index([method_label(m) for m in summary["method"]], name="method"),
                        columns=pd.MultiIndex.from_tuples(cols))
    notes = ["Gap = (OPT - method) / OPT per case (mean over seeds), then mean / max / min over the cases."]
    if has_runs:
        notes.append("95% CI: percentile bootstrap (scipy.stats.bootstrap, 10,000 resamples, seed 0) of the "
                     "mean gap over the (case, seed) runs; std over seeds: the mean over cases of each case's "
                     "sample standard deviation over seeds (a dash with one seed); worst run: the largest "
                     "gap of a single (case, seed).")
    if study is not None:
        notes.append(f"Study: {study.citation}, text of section 'Multi-agent Deep Q-learning eVTOL Dispatch "
                     f"Algorithm' (MA-DQN, 36 cases) and {study.table_ref('gap_m3_n5')} (SA-DQN, 3 cases); "
                     "its figures are single runs. A study's-recipe row is compared with the study's own "
                     "figures of that method.")
    return Table(name="gap_summary", title="Optimality gap per method: mean, max and min over the cases",
                 data=summary, body=body, notes=notes)


def replay_table(check: pd.DataFrame) -> Table:
    """The plan replay check as a table."""
    body = pd.DataFrame(
        {
            "seed": [DASH if pd.isna(s) else str(s) for s in check["seed"]],
            "replayed ($)": [fmt_number(v) for v in check["replayed_profit"]],
            "reported ($)": [fmt_number(v) for v in check["row_profit"]],
            "max diff ($)": [fmt_number(v, 6) for v in check["max_abs_diff"]],
            "ok": ["yes" if ok else "NO" for ok in check["ok"]],
        }
    )
    body.index = pd.MultiIndex.from_arrays([check["case"], [method_label(m) for m in check["method"]]],
                                           names=["case", "method"])
    return Table(name="replay_check", title="Every plan replayed through the dynamics (SPEC section 4)",
                 data=check, body=body,
                 notes=["A plan passes when its replayed profit, the sum of its profit column and its "
                        "profit row agree to within a cent."])
