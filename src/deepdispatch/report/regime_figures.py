"""The study regime's figures (matplotlib, in the report's one style).

- :func:`regime_profit_figure`: OPT profit vs fleet size, the study's and ours on both
  instance sets;
- :func:`regime_fit_figure`: the fit itself, its residuals per case and the parameters it
  implies.

The frames plotted come from :mod:`.regime_frames`.
"""

from __future__ import annotations

from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from deepdispatch.evaluate import StudyFigures, run_stats, study_values
from deepdispatch.palette import OKABE_ITO
from deepdispatch.registry import block_rank
from deepdispatch.registry import style as method_style
from deepdispatch.report.regime_frames import (
    KIND_LABELS,
    fit_residuals,
    group_label,
    regime_parameters,
    value_text,
)
from deepdispatch.style import STUDY_STYLE, figure_style

__all__ = ["regime_profit_figure", "regime_fit_figure"]

IMPLIED_COLOUR = OKABE_ITO["orange"]
DEFAULT_COLOUR = method_style("opt")["color"]
GROUP_COLOURS = [
    OKABE_ITO["blue"],
    OKABE_ITO["orange"],
    OKABE_ITO["bluish_green"],
    OKABE_ITO["reddish_purple"],
    OKABE_ITO["sky_blue"],
    OKABE_ITO["vermillion"],
]
# Our two OPT series of the profit figure: regime, label, line style.
OPT_SERIES = [
    ("default", "our OPT, our demand", {"color": DEFAULT_COLOUR, "marker": "o", "linestyle": "-"}),
    ("implied", "our OPT, implied demand",
     {"color": IMPLIED_COLOUR, "marker": "D", "linestyle": "-"}),
]  # fmt: skip


def _opt_stats(profit: pd.DataFrame) -> pd.DataFrame:
    return run_stats(profit[profit["method"] == "opt"])


def _profit_panel(ax: plt.Axes, ours: dict[str, pd.DataFrame], both: pd.DataFrame,
                  sv: pd.DataFrame | None, m_: int, b: str) -> None:  # fmt: skip
    """The lines of one (M, block) panel: the study's published OPT over the panel's fleet
    sizes, then ours on each instance set."""
    panel_N = set(both[(both["M"] == m_) & (both["block"] == b)]["N"])
    if sv is not None:
        s = sv[(sv["M"] == m_) & (sv["block"] == b) & sv["N"].isin(panel_N)].sort_values("N")
        if len(s):
            ax.plot(s["N"], s["value"], marker="s", label="study's OPT (published)",
                    **STUDY_STYLE)  # fmt: skip
    for regime, label, st in OPT_SERIES:
        s = ours[regime]
        s = s[(s["M"] == m_) & (s["block"] == b)].sort_values("N")
        if len(s):
            ax.plot(s["N"], s["profit_mean"], label=label, **st, alpha=0.9)


def _figure_legend(fig: plt.Figure, axes: Any) -> None:
    """One legend under the figure, each label once across the panels."""
    handles: dict[str, Any] = {}
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    fig.legend(
        list(handles.values()),
        list(handles),
        loc="outside lower center",
        ncol=len(handles) or 1,
        frameon=False,
    )


def regime_profit_figure(
    default_profit: pd.DataFrame, regime_profit: pd.DataFrame, study: StudyFigures | None
) -> plt.Figure:
    """OPT profit vs fleet size N, one panel per (M, block).

    The study's published OPT, our OPT with our demand and our OPT with the implied demand
    (one line each).

    Parameters
    ----------
    default_profit : pandas.DataFrame
        The profit rows of our inputs (results/tables/profit.csv).
    regime_profit : pandas.DataFrame
        The profit rows of the study regime (results/tables/study_regime/profit.csv).
    study : StudyFigures or None
        The study's figures, for its published OPT.

    Returns
    -------
    matplotlib.figure.Figure
        The panels; a figure saying "no OPT results" when neither set has an OPT row.
    """
    ours = {"default": _opt_stats(default_profit), "implied": _opt_stats(regime_profit)}
    both = (
        pd.concat([s for s in ours.values() if len(s)])
        if any(len(s) for s in ours.values())
        else None
    )
    sv = study_values(study, "profit", "opt")
    with figure_style():
        if both is None:
            fig, ax = plt.subplots(figsize=(4, 2))
            ax.text(0.5, 0.5, "no OPT results", ha="center", va="center")
            ax.axis("off")
            return fig
        Ms = sorted(set(both["M"]))
        blocks = sorted(set(both["block"]), key=block_rank)
        Ns = sorted(set(both["N"]))
        fig, axes = plt.subplots(
            len(Ms),
            len(blocks),
            figsize=(2.9 * len(blocks) + 0.6, 2.3 * len(Ms) + 0.8),
            squeeze=False,
            sharex=True,
            constrained_layout=True,
        )
        for i, m_ in enumerate(Ms):
            for j, b in enumerate(blocks):
                ax = axes[i, j]
                _profit_panel(ax, ours, both, sv, m_, b)
                ax.set_title(f"M = {m_}, {b}")
                if i == len(Ms) - 1:
                    ax.set_xlabel("fleet size N (aircraft)")
                if j == 0:
                    ax.set_ylabel("operating profit ($)")
                ax.set_xticks(Ns)
        _figure_legend(fig, axes)
        fig.suptitle(
            "OPT profit vs fleet size\nthe study's published OPT, ours with our demand, "
            "ours with the demand implied by the study"
        )
    return fig


def _error_panel(ax: plt.Axes, res: pd.DataFrame, tol: float | None) -> None:
    """Each case's relative error of OPT against the study's, before and after the fit, with
    the tolerance band."""
    x = np.arange(len(res))
    if tol is not None and np.isfinite(float(tol)):
        ax.axhspan(-100 * tol, 100 * tol, color=OKABE_ITO["bluish_green"], alpha=0.18,
                   linewidth=0, label=f"tolerance \u00b1{100 * tol:g}%")  # fmt: skip
    ax.axhline(0, color="black", linewidth=0.6)
    if len(res):
        d = 100 * res["default_rel_error"].astype(float).to_numpy()
        m = 100 * res["implied_rel_error"].astype(float).to_numpy()
        ax.vlines(x, np.fmin(d, m), np.fmax(d, m), color="#BBBBBB", linewidth=0.8)
        ax.plot(x, d, linestyle="none", marker="o", color=DEFAULT_COLOUR,
                markerfacecolor="none", label="before the fit (our demand)")  # fmt: skip
        ax.plot(x, m, linestyle="none", marker="D", color=IMPLIED_COLOUR,
                label="after the fit (implied demand)")  # fmt: skip
        ax.set_xticks(x, list(res["case"]), rotation=90, fontsize=6)
        starts = [k for k in range(1, len(res)) if res["M"].iloc[k] != res["M"].iloc[k - 1]]
        for k in starts:
            ax.axvline(k - 0.5, color="black", linewidth=0.4, alpha=0.5)
    ax.set(
        xlabel="case",
        ylabel="relative error of our OPT vs the study's (%)",
        title="OPT against the study's published OPT",
    )
    ax.legend(loc="best")


def _demand_bars(bx: plt.Axes, params: pd.DataFrame, fit: dict[str, Any]) -> float:
    """The demand multipliers as bars per block, one colour per group, and the line at 1;
    returns the largest multiplier (1 when there is none)."""
    dem = params[params["kind"] == KIND_LABELS["demand"]]
    blocks = list(dict.fromkeys(dem["block"]))
    groups = list(dict.fromkeys(dem["group"]))
    width = 0.8 / max(len(groups), 1)
    for k, g in enumerate(groups):
        vals = [dem[(dem["block"] == b) & (dem["group"] == g)]["value"] for b in blocks]
        y = [float(v.iloc[0]) if len(v) else np.nan for v in vals]
        bars = bx.bar(
            np.arange(len(blocks)) + (k - (len(groups) - 1) / 2) * width,
            y,
            width=width,
            color=GROUP_COLOURS[k % len(GROUP_COLOURS)],
            label=group_label(g, fit.get("base_size")),
        )
        bx.bar_label(bars, fmt="%.2f", fontsize=6, padding=1)
    bx.axhline(1.0, color="black", linestyle="--", linewidth=0.8, label="1 = our demand")
    bx.set_xticks(np.arange(len(blocks)), blocks)
    top = float(np.nanmax(dem["value"])) if len(dem) else 1.0
    return top


def _parameter_panel(bx: plt.Axes, params: pd.DataFrame, fit: dict[str, Any]) -> None:
    """The demand multipliers (bars), annotated with the other parameters' values."""
    top = _demand_bars(bx, params, fit)
    bx.set(
        xlabel="demand block",
        ylabel="demand multiplier (\u00d7 our demand)",
        title="Fitted parameters" if fit.get("source") == "fit" else "Parameters (set in config)",
    )
    bx.set_ylim(0, max(top, 1.0) * 1.45)  # headroom for the annotation
    lines = []
    for r in params[params["kind"] != KIND_LABELS["demand"]].itertuples():
        unit = "" if r.unit.startswith("\u00d7") else f" {r.unit}"
        lines.append(f"{r.parameter}: {value_text(r)}{unit}")
    if lines:
        bx.text(0.02, 0.98, "\n".join(lines), transform=bx.transAxes, ha="left", va="top",
                fontsize=7, bbox={"boxstyle": "round", "facecolor": "white",
                                  "edgecolor": "#999999", "alpha": 0.9})  # fmt: skip
    bx.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=7, frameon=False)


def regime_fit_figure(residuals: pd.DataFrame, fit: dict[str, Any]) -> plt.Figure:
    """The fit itself: its errors per case (left) and the parameters it implies (right).

    Left: each case's relative error of OPT against the study's, before (our demand) and
    after (implied demand) the fit, with the tolerance band. Right: the demand multipliers
    per block and group (bars), annotated with the route-length factor and implied prices.

    Parameters
    ----------
    residuals : pandas.DataFrame
        The fit's residuals CSV (:func:`deepdispatch.report.regime_frames.fit_residuals`).
    fit : dict[str, Any]
        The fit's parameters JSON (tolerance, parameters, label).

    Returns
    -------
    matplotlib.figure.Figure
        The two panels.
    """
    res = fit_residuals(residuals)
    params = regime_parameters(fit)
    with figure_style():
        fig, (ax, bx) = plt.subplots(
            1,
            2,
            figsize=(3.0 + 0.18 * len(res) + 3.8, 4.4),
            gridspec_kw={"width_ratios": [max(1.0, (1.5 + 0.18 * len(res)) / 3.3), 1.0]},
            constrained_layout=True,
        )
        _error_panel(ax, res, fit.get("tolerance"))
        _parameter_panel(bx, params, fit)
        title = "Study regime: parameters implied by the study's OPT profits"
        if fit.get("label"):
            title += f" ({fit['label']})"
        fig.suptitle(title)
    return fig
