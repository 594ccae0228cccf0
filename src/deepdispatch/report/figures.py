"""Figures of the report. Each ``*_figure`` function returns a matplotlib Figure.

Inputs are the pipeline's own files: plans (SPEC section 8 columns), training curves
(episode, timesteps, episode_reward, episode_profit, exploration_rate), the evaluation
frames of :mod:`deepdispatch.evaluate` and the instance. Save with
:func:`deepdispatch.style.save_figure` (PNG at 300 dpi and PDF).
"""

from __future__ import annotations

import textwrap

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.colors import ListedColormap
from matplotlib.patches import Patch

from deepdispatch.dynamics import paper_reward, simulate
from deepdispatch.evaluate import StudyFigures, study_values
from deepdispatch.plans import PLAN_COLUMNS
from deepdispatch.registry import block_rank
from deepdispatch.registry import rank as method_rank
from deepdispatch.registry import style as method_style
from deepdispatch.style import (
    RECHARGE_SYMBOL,
    SEQUENTIAL_CMAP,
    STUDY_STYLE,
    figure_style,
    vertiport_colour,
)

__all__ = [
    "PlanArrays",
    "optimum_reward",
    "training_curve_figure",
    "dispatch_figure",
    "passengers_figure",
    "financial_figure",
    "gap_heatmap_figure",
    "profit_vs_n_figure",
    "cost_figure",
]

class PlanArrays:
    """A plan file as arrays. Shapes: (T, N) unless noted; money in dollars.

    Parameters
    ----------
    df : pandas.DataFrame
        The plan, with the columns of docs/spec.md section 8 and T x N rows (any order).

    Attributes
    ----------
    T, N : int
        Time steps and aircraft.
    location : numpy.ndarray
        (T + 1, N) vertiport ids at the start of each step, then the final one.
    next_location : numpy.ndarray
        Vertiport ids at the end of each step.
    action : numpy.ndarray
        Requested paper codes.
    passengers, revenue, operating_cost, charging_cost, profit : numpy.ndarray
        Per aircraft and step, as in the plan.
    recharge : numpy.ndarray
        The requested action was a recharge (code 0).
    flew : numpy.ndarray
        The aircraft flew in step t (as applied).

    Raises
    ------
    ValueError
        When the plan lacks a column or does not have T x N rows.
    """

    def __init__(self, df: pd.DataFrame):
        missing = [c for c in PLAN_COLUMNS if c not in df.columns]
        if missing:
            raise ValueError(f"plan lacks columns {missing} (docs/spec.md section 8)")
        df = df.sort_values(["t", "aircraft"])
        self.T = int(df["t"].max()) + 1
        self.N = int(df["aircraft"].max()) + 1
        if len(df) != self.T * self.N:
            raise ValueError(f"plan has {len(df)} rows, expected T x N = {self.T} x {self.N}")

        def grid(col, dtype=float):
            return df[col].to_numpy(dtype=dtype).reshape(self.T, self.N)

        loc = grid("location", int)
        nxt = grid("next_location", int)
        self.location = np.vstack([loc, nxt[-1:]])
        self.next_location = nxt
        self.action = grid("action", int)
        self.passengers = grid("passengers", int)
        self.revenue = grid("revenue")
        self.operating_cost = grid("operating_cost")
        self.charging_cost = grid("charging_cost")
        self.profit = grid("profit")
        self.recharge = self.action == 0
        self.flew = nxt != loc

    def per_step(self) -> pd.DataFrame:
        """Money per step: t, revenue, operating_cost, charging_cost, profit.

        Returns
        -------
        pandas.DataFrame
            One row per step t, each amount summed over the aircraft.
        """
        return pd.DataFrame({
            "t": np.arange(self.T),
            "revenue": self.revenue.sum(axis=1),
            "operating_cost": self.operating_cost.sum(axis=1),
            "charging_cost": self.charging_cost.sum(axis=1),
            "profit": self.profit.sum(axis=1),
        })


def optimum_reward(inst, opt_plan: pd.DataFrame, reward: str = "paper") -> float:
    """The episode reward the optimal plan earns under the agents' training reward.

    Parameters
    ----------
    inst : Instance
        The instance of the plan.
    opt_plan : pandas.DataFrame
        The optimal plan (docs/spec.md section 8 columns).
    reward : str, default "paper"
        ``paper``: the study's Eq. 7/10, summed over aircraft and steps, replayed through
        :mod:`deepdispatch.dynamics`; ``dollar``: profit / (C * l_max) (the agents'
        dollar-proportional reward, see deepdispatch.agents.profiles).

    Returns
    -------
    float
        The episode reward; NaN for other rewards.
    """

    p = PlanArrays(opt_plan)
    if reward == "dollar":
        return float(p.profit.sum()) / (inst.capacity * inst.l_max)
    if reward != "paper":
        return float("nan")
    traj = simulate(inst, p.location[0], p.action)
    return float(sum(paper_reward(inst, o, t).sum() for t, o in enumerate(traj.outcomes)))


def _rolling(y: pd.Series, window: int) -> pd.Series:
    return y.rolling(window, min_periods=1).mean()


def training_curve_figure(
    curves: dict[int, pd.DataFrame],
    *,
    case: str,
    opt_reward: float | None,
    opt_profit: float | None,
    reward_label: str = "paper reward (Eq. 7, 10)",
    window: int = 0,
    study_note: str | None = None,
) -> plt.Figure:
    """Episode reward (and profit in dollars) over training episodes, one line per seed.

    The optimum's reward and profit are dashed reference lines.

    Parameters
    ----------
    curves : dict[int, pandas.DataFrame]
        Seed -> curve.csv frame.
    case : str
        The case, for the title.
    opt_reward : float or None
        The optimum's episode reward (:func:`optimum_reward`); None or NaN: no line.
    opt_profit : float or None
        The optimum's profit in dollars; None or NaN: no line.
    reward_label : str, default "paper reward (Eq. 7, 10)"
        The reward's name on the y axis.
    window : int, default 0
        Rolling-mean episodes (0: about 1/50 of the run).
    study_note : str, optional
        A note under the title (wrapped to the figure's width).

    Returns
    -------
    matplotlib.figure.Figure
        Two panels: episode reward and episode operating profit.
    """
    with figure_style():
        fig, axes = plt.subplots(1, 2, figsize=(8.5, 3.2), constrained_layout=True)
        style = method_style("ma_dqn")
        shades = [0.0, 0.35, 0.55, 0.7]
        for i, (seed, c) in enumerate(sorted(curves.items())):
            w = window or max(1, len(c) // 50)
            alpha = 1.0 - shades[min(i, len(shades) - 1)]
            for ax, col in zip(axes, ("episode_reward", "episode_profit"), strict=True):
                ax.plot(c["episode"], c[col], color=style["color"], alpha=0.15, linewidth=0.6)
                ax.plot(c["episode"], _rolling(c[col], w), color=style["color"], alpha=alpha,
                        label=f"MA-DQN seed {seed} (mean of {w} episodes)")
        opt_style = method_style("opt")
        if opt_reward is not None and np.isfinite(opt_reward):
            axes[0].axhline(opt_reward, color=opt_style["color"], linestyle="--",
                            label=f"optimum {opt_reward:.2f}")
        if opt_profit is not None and np.isfinite(opt_profit):
            axes[1].axhline(opt_profit, color=opt_style["color"], linestyle="--",
                            label=f"optimum ${opt_profit:,.2f}")
        axes[0].set(xlabel="episode", ylabel=f"episode reward ({reward_label})",
                    title="Episode reward")
        axes[1].set(xlabel="episode", ylabel="episode profit ($)", title="Episode operating profit")
        for ax in axes:
            ax.legend(loc="lower right")
        title = f"Training of MA-DQN, {case}"
        if study_note:  # wrapped: the figure is narrower than the note
            title += "\n" + "\n".join(textwrap.wrap(study_note, 110))
        fig.suptitle(title)
    return fig


def dispatch_figure(inst, plan: pd.DataFrame, *, case: str, method_label: str) -> plt.Figure:
    """Each aircraft's vertiport per time step (cells), recharges marked with a bolt.

    Columns t = 0..T-1 give the location at the start of step t, and the last column the
    final location; a bolt in cell (i, t) means aircraft i recharged during step t, an
    arrow that it flew.

    Parameters
    ----------
    inst : Instance
        The instance of the plan.
    plan : pandas.DataFrame
        The plan (docs/spec.md section 8 columns).
    case : str
        The case, for the title.
    method_label : str
        The method's name, for the title.

    Returns
    -------
    matplotlib.figure.Figure
        The grid of aircraft (rows) by time step (columns).
    """
    p = PlanArrays(plan)
    M = inst.M
    with figure_style():
        fig, ax = plt.subplots(figsize=(1.0 + 0.75 * (p.T + 1), 0.9 + 0.42 * p.N),
                               constrained_layout=True)
        cmap = ListedColormap([vertiport_colour(k) for k in range(1, M + 1)])
        ax.imshow(p.location.T - 1, cmap=cmap, vmin=-0.5, vmax=M - 0.5, aspect="auto")
        for i in range(p.N):
            for t in range(p.T + 1):
                text = str(p.location[t, i])
                if t < p.T and p.recharge[t, i]:
                    text += f" {RECHARGE_SYMBOL}"
                elif t < p.T and p.flew[t, i]:
                    text += f" \u2192{p.next_location[t, i]}"
                ax.text(t, i, text, ha="center", va="center", fontsize=8)
        ax.set_xticks(range(p.T + 1), [str(t) for t in range(p.T)] + ["end"])
        ax.set_yticks(range(p.N), [f"eVTOL {i}" for i in range(p.N)])
        ax.set_xlabel("time step t")
        ax.grid(False)
        ax.set_xticks(np.arange(-0.5, p.T + 1), minor=True)
        ax.set_yticks(np.arange(-0.5, p.N), minor=True)
        ax.grid(which="minor", color="white", linewidth=1.5)
        ax.tick_params(which="minor", length=0)
        handles = [Patch(color=vertiport_colour(k), label=f"vertiport {k}")
                   for k in range(1, M + 1)]
        handles.append(Patch(color="white", label=f"{RECHARGE_SYMBOL} recharge, \u2192k fly to k"))
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        ax.set_title(f"Dispatch decisions of {method_label}, {case}")
    return fig


def passengers_figure(inst, plan: pd.DataFrame, *, case: str, method_label: str) -> plt.Figure:
    """Passengers carried per route (rows, longest first) per time step (columns).

    Parameters
    ----------
    inst : Instance
        The instance of the plan.
    plan : pandas.DataFrame
        The plan (docs/spec.md section 8 columns).
    case : str
        The case, for the title.
    method_label : str
        The method's name, for the title.

    Returns
    -------
    matplotlib.figure.Figure
        The heat map of passengers carried.
    """
    p = PlanArrays(plan)
    routes = sorted(inst.routes, key=lambda r: (-inst.miles[r], r))
    carried = np.zeros((len(routes), p.T), dtype=int)
    pos = {r: i for i, r in enumerate(routes)}
    for t in range(p.T):
        for i in range(p.N):
            if p.flew[t, i]:
                r = (int(p.location[t, i]), int(p.next_location[t, i]))
                if r in pos:
                    carried[pos[r], t] += p.passengers[t, i]
    with figure_style():
        fig, ax = plt.subplots(figsize=(1.8 + 0.7 * p.T, 0.9 + 0.32 * max(len(routes), 1)),
                               constrained_layout=True)
        vmax = max(int(carried.max()), inst.capacity)
        im = ax.imshow(carried, cmap=SEQUENTIAL_CMAP, vmin=0, vmax=vmax, aspect="auto")
        for ri in range(len(routes)):
            for t in range(p.T):
                v = carried[ri, t]
                ax.text(t, ri, str(v), ha="center", va="center", fontsize=8,
                        color="black" if v > 0.55 * vmax else "white")
        ax.set_xticks(range(p.T), [str(t) for t in range(p.T)])
        ax.set_yticks(range(len(routes)),
                      [f"r{j}{k} ({inst.miles[j, k]:.1f} mi)" for j, k in routes])
        ax.set_xlabel("time step t")
        ax.grid(False)
        fig.colorbar(im, ax=ax, label="passengers carried")
        ax.set_title(f"Passengers per route and step, {method_label}, {case}")
    return fig


def financial_figure(plans: dict[str, pd.DataFrame], *, case: str) -> plt.Figure:
    """2 x 2 panels: recharging cost, operating cost, revenue, operating profit per step.

    Parameters
    ----------
    plans : dict[str, pandas.DataFrame]
        Method -> plan frame (e.g. the agent's and the optimum's), bars side by side.
    case : str
        The case, for the title.

    Returns
    -------
    matplotlib.figure.Figure
        The four panels, each method's total in its legend.
    """
    steps = {m: PlanArrays(df).per_step() for m, df in plans.items()}
    panels = [("charging_cost", "Recharging cost ($)"), ("operating_cost", "Operating cost ($)"),
              ("revenue", "Revenue ($)"), ("profit", "Operating profit ($)")]
    with figure_style():
        fig, axes = plt.subplots(2, 2, figsize=(8.0, 5.2), sharex=True, constrained_layout=True)
        width = 0.8 / max(len(steps), 1)
        for ax, (col, title) in zip(axes.flat, panels, strict=True):
            for j, (m, s) in enumerate(steps.items()):
                st = method_style(m)
                ax.bar(s["t"] + (j - (len(steps) - 1) / 2) * width, s[col], width=width,
                       color=st["color"], label=f"{st['label']} (total ${s[col].sum():,.0f})")
            ax.set_title(title)
            ax.axhline(0, color="black", linewidth=0.6)
            ax.legend(loc="best")
        for ax in axes[1]:
            ax.set_xlabel("time step t")
        T = max(len(s) for s in steps.values()) if steps else 0
        for ax in axes.flat:
            ax.set_xticks(range(T))
        fig.suptitle(f"Financial profile per time step, {case}")
    return fig


def _layout_matrix(df: pd.DataFrame, value: str) -> tuple[np.ndarray, list[str], list[int]]:
    rows = sorted({(m, b) for m, b in zip(df["M"], df["block"], strict=True)},
                  key=lambda mb: (mb[0], block_rank(mb[1])))
    Ns = sorted(set(df["N"]))
    mat = np.full((len(rows), len(Ns)), np.nan)
    for r in df.itertuples():
        mat[rows.index((r.M, r.block)), Ns.index(r.N)] = getattr(r, value)
    return mat, [f"M={m} {b}" for m, b in rows], Ns


def gap_heatmap_figure(gaps: pd.DataFrame, method: str, *,
                       study: StudyFigures | None = None) -> plt.Figure:
    """Optimality gap (%) of one method over the cases: rows M x block, columns N.

    Cells show our gap; where the study published one, it follows in brackets.

    Parameters
    ----------
    gaps : pandas.DataFrame
        The per-case gaps (:func:`deepdispatch.evaluate.gap_table`).
    method : str
        The method to show.
    study : StudyFigures, optional
        The study's figures, for its published gaps.

    Returns
    -------
    matplotlib.figure.Figure
        The heat map; a figure saying "no ... results" when the method has no gaps.
    """
    g = gaps[gaps["method"] == method]
    st = method_style(method)
    with figure_style():
        if g.empty:
            fig, ax = plt.subplots(figsize=(4, 2))
            ax.text(0.5, 0.5, f"no {st['label']} results", ha="center", va="center")
            ax.axis("off")
            return fig
        mat, rows, Ns = _layout_matrix(g, "gap_percent_mean")
        sv = study_values(study, "gap", method)
        pub = {}
        if sv is not None:
            pub = {(r.M, r.block, r.N): r.value for r in sv.itertuples()}
        fig, ax = plt.subplots(figsize=(1.8 + 1.1 * len(Ns), 0.9 + 0.38 * len(rows)),
                               constrained_layout=True)
        finite = mat[np.isfinite(mat)]
        vmax = max(float(finite.max()) if finite.size else 1.0, 1e-9)
        vmin = min(0.0, float(finite.min()) if finite.size else 0.0)
        cmap = plt.get_cmap(SEQUENTIAL_CMAP).with_extremes(bad="#DDDDDD")
        im = ax.imshow(np.ma.masked_invalid(mat), cmap=cmap, vmin=vmin, vmax=vmax, aspect="auto")
        for ri, label in enumerate(rows):
            m = int(label.split()[0][2:])
            b = label.split()[1]
            for ci, n in enumerate(Ns):
                v = mat[ri, ci]
                text = "n/a" if not np.isfinite(v) else f"{v:.2f}"
                if (m, b, n) in pub:
                    text += f"\n({pub[(m, b, n)]:.2f})"
                dark = np.isfinite(v) and (v - vmin) > 0.55 * (vmax - vmin)
                ax.text(ci, ri, text, ha="center", va="center", fontsize=7,
                        color="black" if dark or not np.isfinite(v) else "white")
        ax.set_xticks(range(len(Ns)), [f"N={n}" for n in Ns])
        ax.set_yticks(range(len(rows)), rows)
        ax.grid(False)
        fig.colorbar(im, ax=ax, label="optimality gap (%)")
        title = f"Optimality gap of {st['label']} (%)"
        if pub:
            title += "\n(study's value in brackets)"
        ax.set_title(title)
    return fig


def profit_vs_n_figure(stats: pd.DataFrame, *, study: StudyFigures | None = None,
                       methods: list[str] | None = None) -> plt.Figure:
    """Profit vs fleet size N, one panel per (M, block), one line per method.

    Error bars: standard deviation over seeds. The study's OPT and MA-DQN profits are
    grey dashed lines (its inputs differ from ours, so levels differ).

    Parameters
    ----------
    stats : pandas.DataFrame
        The per-case statistics (:func:`deepdispatch.evaluate.run_stats`).
    study : StudyFigures, optional
        The study's figures, for its published profits.
    methods : list[str], optional
        The methods in the order to draw them; the other methods of ``stats`` follow in the
        registry's order (all of them in that order when None).

    Returns
    -------
    matplotlib.figure.Figure
        The panels, with one legend under them.
    """
    methods = list(methods) if methods else sorted(set(stats["method"]), key=method_rank)
    methods += [m for m in sorted(set(stats["method"]), key=method_rank) if m not in methods]
    Ms = sorted(set(stats["M"]))
    blocks = sorted(set(stats["block"]), key=block_rank)
    with figure_style():
        fig, axes = plt.subplots(len(Ms), len(blocks),
                                 figsize=(2.9 * len(blocks) + 0.6, 2.3 * len(Ms) + 0.6),
                                 squeeze=False, sharex=True, constrained_layout=True)
        for i, m_ in enumerate(Ms):
            for j, b in enumerate(blocks):
                ax = axes[i, j]
                sel = stats[(stats["M"] == m_) & (stats["block"] == b)]
                for meth in methods:
                    s = sel[sel["method"] == meth].sort_values("N")
                    if s.empty:
                        continue
                    st = method_style(meth)
                    yerr = s["profit_std"].fillna(0.0).to_numpy()
                    ax.errorbar(s["N"], s["profit_mean"], yerr=yerr if yerr.any() else None,
                                color=st["color"], marker=st["marker"], label=st["label"],
                                capsize=2)
                if study is not None:
                    for meth, marker in (("opt", "o"), ("ma_dqn", "s")):
                        sv = study_values(study, "profit", meth)
                        if sv is None:
                            continue
                        s = sv[(sv["M"] == m_) & (sv["block"] == b)
                               & sv["N"].isin(set(sel["N"]))].sort_values("N")
                        if len(s):
                            ax.plot(s["N"], s["value"], marker=marker,
                                    label=f"study {method_style(meth)['label']}",
                                    **STUDY_STYLE, alpha=0.8 if meth == "opt" else 0.55)
                ax.set_title(f"M = {m_}, {b}")
                if i == len(Ms) - 1:
                    ax.set_xlabel("fleet size N")
                if j == 0:
                    ax.set_ylabel("operating profit ($)")
                Ns = sorted(set(stats["N"]))
                ax.set_xticks(Ns)
        handles, labels = {}, {}
        for ax in axes.flat:
            for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
                handles.setdefault(lab, h)
                labels[lab] = lab
        fig.legend(list(handles.values()), list(handles), loc="outside lower center",
                   ncol=min(len(handles), 4), frameon=False)
        fig.suptitle("Operating profit vs fleet size")
    return fig


def cost_figure(stats: pd.DataFrame, *, study: StudyFigures | None = None) -> plt.Figure:
    """Seconds per case vs problem size: optimiser solve time and agents' training time.

    x: fleet size N (markers shifted by M); y: wall-clock seconds, log scale. The study's
    reported ~1 hour per case is a dotted reference line.

    Parameters
    ----------
    stats : pandas.DataFrame
        The per-case statistics (:func:`deepdispatch.evaluate.run_stats`).
    study : StudyFigures, optional
        The study's figures, for its reported seconds per case (study.yaml ``costs``).

    Returns
    -------
    matplotlib.figure.Figure
        The scatter plot.
    """
    series = [("opt", "solve_seconds_mean", "OPT solve"),
              ("ma_dqn", "train_seconds_mean", "MA-DQN training"),
              ("sa_dqn", "train_seconds_mean", "SA-DQN training")]
    Ms = sorted(set(stats["M"]))
    m_markers = ["o", "s", "^", "D", "v"]
    with figure_style():
        fig, ax = plt.subplots(figsize=(6.0, 4.2), constrained_layout=True)
        plotted = False
        groups = [(meth, m_) for meth, _, _ in series for m_ in Ms]
        for meth, col, label in series:
            s = stats[stats["method"] == meth]
            s = s[pd.to_numeric(s[col], errors="coerce") > 0]
            if s.empty:
                continue
            st = method_style(meth)
            for k, m_ in enumerate(Ms):
                sm = s[s["M"] == m_]
                if sm.empty:
                    continue
                shift = (groups.index((meth, m_)) - (len(groups) - 1) / 2) * 0.25
                ax.scatter(sm["N"] + shift, sm[col], color=st["color"],
                           marker=m_markers[k % len(m_markers)], s=22, alpha=0.85,
                           label=f"{label}, M = {m_}")
                plotted = True
        if study is not None:
            secs = (study.meta.get("costs", {}).get("opt", {}) or {}).get("seconds_per_case")
            if secs:
                ax.axhline(secs, color=STUDY_STYLE["color"], linestyle=":",
                           label="study: about 1 h per case")
        if plotted:
            ax.set_yscale("log")
        ax.set(xlabel="fleet size N (points spread by method and M)",
               ylabel="wall-clock seconds per case", title="Computational cost vs problem size")
        ax.set_xticks(sorted(set(stats["N"])))
        fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncol=3,
                   frameon=False)
    return fig


def placeholder_figure(message: str) -> plt.Figure:
    """A figure that says why the real one could not be drawn (e.g. no training curve).

    Parameters
    ----------
    message : str
        The reason, shown in the figure.

    Returns
    -------
    matplotlib.figure.Figure
        A small figure with the message.
    """
    with figure_style():
        fig, ax = plt.subplots(figsize=(5, 1.5))
        ax.text(0.5, 0.5, message, ha="center", va="center", wrap=True)
        ax.axis("off")
    return fig
