"""Figures of the stochastic stage (style: :mod:`deepdispatch.style`).

- :func:`pct_hindsight_figure`: mean % of hindsight per method on every case, with 95% CIs;
- :func:`compute_figure`: % of hindsight vs decision time per step (log x), per method;
- :func:`sweep_figure`: regret (100 - % of hindsight) vs the demand's dispersion, one
  panel per case of the sweep.

Inputs are :func:`deepdispatch.stochastic.summary.summary_frame` /
:func:`~deepdispatch.stochastic.summary.sweep_frame` frames.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from deepdispatch import registry
from deepdispatch.palette import OKABE_ITO
from deepdispatch.style import figure_style

__all__ = ["pct_hindsight_figure", "compute_figure", "sweep_figure"]

MIN_SECONDS = 1e-6  # a decision faster than this (a fixed plan) is drawn at 1 microsecond


def _methods(frame: pd.DataFrame) -> list[str]:
    """The frame's online methods (hindsight, the reference, left out) in the registry's order."""
    bounds = set(registry.names(online=False))
    return [m for m in sorted(dict.fromkeys(frame["method"]), key=registry.rank) if m not in bounds]


def pct_hindsight_figure(summary: pd.DataFrame) -> plt.Figure:
    """Mean % of hindsight (95% CI) per method across the cases (x: cases in grid order).

    Parameters
    ----------
    summary : pandas.DataFrame
        A :func:`deepdispatch.stochastic.summary.summary_frame` frame (its ``all`` rows
        left out).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    f = summary[summary["case"] != "all"]
    cases = list(dict.fromkeys(f["case"]))
    x = np.arange(len(cases))
    with figure_style():
        fig, ax = plt.subplots(figsize=(max(6.0, 0.28 * len(cases) + 2), 3.4))
        methods = _methods(f)
        width = 0.6 / max(len(methods), 1)
        for i, m in enumerate(methods):
            g = f[f["method"] == m].set_index("case").reindex(cases)
            st = registry.style(m)
            ax.errorbar(x + (i - (len(methods) - 1) / 2) * width, g["pct_hindsight_mean"],
                        yerr=g["pct_hindsight_ci95"], fmt=st["marker"], color=st["color"],
                        label=st["label"], markersize=4, capsize=1.5, linewidth=0.8)
        ax.axhline(100, color=OKABE_ITO["black"], linewidth=0.8, linestyle=":")
        ax.set_xticks(x, cases, rotation=90)
        ax.set_ylabel("profit, % of the day's hindsight optimum")
        ax.set_title("Online dispatch on sampled days (mean over days, 95% CI)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        fig.tight_layout()
    return fig


def compute_figure(summary: pd.DataFrame) -> plt.Figure:
    """% of hindsight vs decision seconds per step (log x): small points per case, large
    points the mean over cases.

    Parameters
    ----------
    summary : pandas.DataFrame
        A :func:`deepdispatch.stochastic.summary.summary_frame` frame (its ``all`` rows
        left out); a decision faster than :data:`MIN_SECONDS` is drawn at it.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    f = summary[summary["case"] != "all"]
    with figure_style():
        fig, ax = plt.subplots(figsize=(5.2, 3.6))
        for m in _methods(f):
            g = f[f["method"] == m]
            st = registry.style(m)
            sec = np.maximum(g["decision_seconds_mean"].to_numpy(dtype=float), MIN_SECONDS)
            ax.scatter(sec, g["pct_hindsight_mean"], color=st["color"], marker=st["marker"], s=10,
                       alpha=0.45)
            ax.scatter([np.exp(np.log(sec).mean())], [g["pct_hindsight_mean"].mean()],
                       color=st["color"], marker=st["marker"], s=60, edgecolor="black",
                       linewidth=0.6, label=st["label"])
        ax.set_xscale("log")
        ax.set_xlabel("decision time per step (s, log scale; means: geometric)")
        ax.set_ylabel("profit, % of hindsight")
        ax.set_title("Profit vs online compute per decision")
        ax.legend(frameon=False, loc="lower right")
        fig.tight_layout()
    return fig


def sweep_figure(sweep: pd.DataFrame) -> plt.Figure:
    """Regret (100 - mean % of hindsight, 95% CI) vs dispersion: Poisson, then k large to
    small (more uncertain to the right), one panel per case.

    Parameters
    ----------
    sweep : pandas.DataFrame
        A :func:`deepdispatch.stochastic.summary.sweep_frame` frame.

    Returns
    -------
    matplotlib.figure.Figure
        The figure; a placeholder saying no sweep is configured when ``sweep`` is empty.
    """
    if sweep.empty:
        # local: report.figures loads config, evaluate and jsonschema, about 0.3 s, only
        # for the empty-sweep placeholder
        from deepdispatch.report.figures import placeholder_figure

        return placeholder_figure("no dispersion sweep configured")
    cases = list(dict.fromkeys(sweep["case"]))
    order = (sweep[["demand", "dispersion"]].drop_duplicates()
             .sort_values("dispersion", ascending=False))
    labels = order["demand"].tolist()
    names = ["Poisson" if not np.isfinite(k) else f"NB k={k:g}" for k in order["dispersion"]]
    with figure_style():
        fig, axes = plt.subplots(1, len(cases), figsize=(2.6 * len(cases) + 0.6, 3.2), sharey=True,
                                 squeeze=False)
        for ax, case in zip(axes[0], cases, strict=True):
            f = sweep[sweep["case"] == case]
            for m in _methods(f):
                g = f[f["method"] == m].set_index("demand").reindex(labels)
                st = registry.style(m)
                ax.errorbar(np.arange(len(labels)), 100 - g["pct_hindsight_mean"],
                            yerr=g["pct_hindsight_ci95"], color=st["color"], marker=st["marker"],
                            label=st["label"], capsize=2, markersize=4)
            ax.set_xticks(np.arange(len(labels)), names)
            ax.set_title(case)
            ax.set_xlabel("demand (more dispersed to the right)")
        axes[0][0].set_ylabel("regret, % of hindsight")
        axes[0][-1].legend(frameon=False, fontsize=7)
        fig.tight_layout()
    return fig
