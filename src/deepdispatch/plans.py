"""Plan files (SPEC section 8, ``results/plans/...``): export, import, replay, placement.

A plan is one CSV row per (t, aircraft) with the columns :data:`PLAN_COLUMNS`:

============== ======================================================= =========
column         meaning                                                 unit
============== ======================================================= =========
t              step 0..T-1                                             -
aircraft       aircraft number 0..N-1 (lower number has priority)      -
action         the action *as requested* (0 = recharge, k = id k)      -
location       vertiport id at the start of step t                     -
battery_kwh    battery at the start of step t                          kWh
next_location  vertiport id at the end of step t (outcome as applied)  -
next_battery   ``next_battery_kwh``: battery at the end of step t      kWh
passengers     passengers carried in step t                            -
revenue        fare income of the step                                 $
operating_cost seat-mile cost of the step                              $
charging_cost  electricity bought in the step                          $
profit         revenue - operating_cost - charging_cost                $
============== ======================================================= =========

The ``location`` column at t = 0 is the plan's initial placement. Replaying the
``action`` column through :func:`deepdispatch.dynamics.simulate` from that placement
reproduces the recorded outcomes and the profit to the cent (:func:`replay_plan`).

Precision: :func:`write_plan` rounds money to 1e-6 $ (so the sum of N*T rounded row
profits stays within 1e-3 of a cent of the exact total) and writes batteries at full
float precision (shortest round-trip representation), which :func:`read_plan` (pandas'
default float parser) reads back bit for bit.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from deepdispatch.dynamics import Trajectory, simulate
from deepdispatch.instance import Instance

__all__ = [
    "PLAN_COLUMNS",
    "INT_COLUMNS",
    "FLOAT_COLUMNS",
    "MONEY_COLUMNS",
    "MONEY_DECIMALS",
    "MONEY_TOL",
    "BATTERY_TOL_KWH",
    "PlanError",
    "ReplayReport",
    "plan_frame",
    "write_plan",
    "read_plan",
    "read_placement",
    "plan_actions",
    "replay_plan",
    "replay_plans",
    "default_placement",
    "initial_placement",
]

log = logging.getLogger(__name__)

PLAN_COLUMNS = [
    "t", "aircraft", "action", "location", "battery_kwh", "next_location",
    "next_battery_kwh", "passengers", "revenue", "operating_cost", "charging_cost", "profit",
]
INT_COLUMNS = ["t", "aircraft", "action", "location", "next_location", "passengers"]
FLOAT_COLUMNS = ["battery_kwh", "next_battery_kwh", "revenue", "operating_cost", "charging_cost",
                 "profit"]
MONEY_COLUMNS = ["revenue", "operating_cost", "charging_cost", "profit"]

MONEY_DECIMALS = 6  # write_plan rounds dollars to 1e-6
MONEY_TOL = 0.005  # a recorded money cell disagrees when off by half a cent or more
BATTERY_TOL_KWH = 1e-6  # a recorded battery cell disagrees when off by more than this
PROFIT_TOL = 0.005  # replay "to the cent": |replayed - recorded total| < half a cent

# Outcome columns compared on replay (everything but the keys and the requested action).
_COMPARED = [c for c in PLAN_COLUMNS if c not in ("t", "aircraft", "action")]


class PlanError(ValueError):
    """A plan file (or frame) breaks SPEC section 8's plan format."""


# --------------------------------------------------------------------------- export
def plan_frame(inst: Instance, traj: Trajectory) -> pd.DataFrame:
    """The plan of ``traj`` as a frame of T*N rows, ordered by (t, aircraft).

    Values are exact (no rounding); :func:`write_plan` rounds money for the file.

    Parameters
    ----------
    inst : Instance
        The instance the plan is for.
    traj : Trajectory
        The plan's replay (:func:`deepdispatch.dynamics.simulate`).

    Returns
    -------
    pandas.DataFrame
        The :data:`PLAN_COLUMNS` (int64 for :data:`INT_COLUMNS`, float64 otherwise).

    Raises
    ------
    PlanError
        When the trajectory's shape is not the instance's (T, N).
    """
    return pd.DataFrame(_plan_columns(inst, traj), columns=PLAN_COLUMNS)


def _plan_columns(inst: Instance, traj: Trajectory) -> dict[str, np.ndarray]:
    """The plan columns of ``traj`` as arrays of T*N cells in (t, aircraft) order (int64
    for :data:`INT_COLUMNS`, float64 otherwise)."""
    T, N = traj.actions.shape
    if (T, N) != (inst.T, inst.N):
        raise PlanError(f"trajectory has shape {(T, N)}, instance {inst.case} needs "
                        f"{(inst.T, inst.N)}")
    rev = traj.stacked("revenue")
    op = traj.stacked("operating_cost")
    ch = traj.stacked("charging_cost")
    cols = {
        "t": np.repeat(np.arange(T), N),
        "aircraft": np.tile(np.arange(N), T),
        "action": traj.actions.reshape(-1),
        "location": traj.location.reshape(-1),
        "battery_kwh": traj.battery_kwh.reshape(-1),
        "next_location": traj.stacked("next_location").reshape(-1),
        "next_battery_kwh": traj.stacked("next_battery_kwh").reshape(-1),
        "passengers": traj.stacked("passengers").reshape(-1),
        "revenue": rev.reshape(-1),
        "operating_cost": op.reshape(-1),
        "charging_cost": ch.reshape(-1),
        "profit": (rev - op - ch).reshape(-1),
    }
    return {c: v.astype(np.int64 if c in INT_COLUMNS else np.float64) for c, v in cols.items()}


def write_plan(path: str | Path, inst: Instance, traj: Trajectory) -> None:
    """Write ``traj`` as a plan CSV (parents created). Money rounded to 1e-6 $.

    Parameters
    ----------
    path : str or Path
        Where to write; parent folders are created.
    inst : Instance
        The instance the plan is for.
    traj : Trajectory
        The plan's replay (:func:`deepdispatch.dynamics.simulate`).

    Raises
    ------
    PlanError
        When the trajectory's shape is not the instance's (T, N).
    """
    df = plan_frame(inst, traj)
    for c in MONEY_COLUMNS:
        df[c] = df[c].round(MONEY_DECIMALS) + 0.0  # + 0.0 turns -0.0 into 0.0
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(path, index=False)


# --------------------------------------------------------------------------- import
def _fail(source: str, column: str | None, msg: str) -> None:
    where = f"column '{column}'" if column else "plan"
    raise PlanError(f"{source}: {where}: {msg} (docs/spec.md section 8 plan format)")


def _validate_frame(df: pd.DataFrame, source: str, inst: Instance | None,
                    group: str | None = None) -> pd.DataFrame:
    """The checked plan frame, ordered by (t, aircraft). ``group``: an integer column
    (e.g. ``scenario``) whose every value holds one whole plan; kept, and first in the order."""
    columns = [group, *PLAN_COLUMNS] if group else PLAN_COLUMNS
    ints = [group, *INT_COLUMNS] if group else INT_COLUMNS
    missing = [c for c in columns if c not in df.columns]
    if missing:
        _fail(source, missing[0],
              f"missing; a plan needs the columns {columns} (missing {missing})")
    if len(df) == 0:
        _fail(source, None, "has no rows")
    out = df[columns].copy()
    for c in columns:
        values = pd.to_numeric(out[c], errors="coerce")
        bad = values.isna() | ~np.isfinite(values.to_numpy(dtype=np.float64, na_value=np.nan))
        if bad.any():
            i = int(np.nonzero(bad.to_numpy())[0][0])
            _fail(source, c,
                  f"row {i + 2} of the file holds {df[c].iloc[i]!r}, not a finite number")
        if c in ints:
            fv = values.to_numpy(dtype=np.float64)
            frac = fv != np.round(fv)
            if frac.any():
                i = int(np.nonzero(frac)[0][0])
                _fail(source, c, f"row {i + 2} of the file holds {df[c].iloc[i]!r}, not an integer")
            out[c] = np.round(fv).astype(np.int64)
        else:
            out[c] = values.astype(np.float64)

    def check_range(c: str, lo: int, hi: int, what: str) -> None:
        v = out[c].to_numpy()
        bad = (v < lo) | (v > hi)
        if bad.any():
            i = int(np.nonzero(bad)[0][0])
            _fail(source, c,
                  f"row {i + 2} of the file holds {int(v[i])}; {what} must be in {lo}..{hi}")

    if inst is not None:
        check_range("t", 0, inst.T - 1, "steps")
        check_range("aircraft", 0, inst.N - 1, "aircraft numbers")
        check_range("action", 0, inst.M, "actions (0 = recharge, k = vertiport id)")
        check_range("location", 1, inst.M, "vertiport ids")
        check_range("next_location", 1, inst.M, "vertiport ids")
        T, N = inst.T, inst.N
    else:
        check_range("t", 0, 10**9, "steps")
        check_range("aircraft", 0, 10**9, "aircraft numbers")
        T, N = int(out["t"].max()) + 1, int(out["aircraft"].max()) + 1
    check_range("passengers", 0, 10**9, "passengers")
    for c in ("battery_kwh", "next_battery_kwh"):
        if (out[c] < -BATTERY_TOL_KWH).any():
            i = int(np.nonzero((out[c] < -BATTERY_TOL_KWH).to_numpy())[0][0])
            _fail(source, c, f"row {i + 2} of the file holds a negative battery {out[c].iloc[i]}")

    keys = [group, "t", "aircraft"] if group else ["t", "aircraft"]
    dup = out.duplicated(keys)
    if dup.any():
        i = int(np.nonzero(dup.to_numpy())[0][0])
        _fail(source, "t", f"row {i + 2} repeats ({', '.join(keys)}) = "
              f"({', '.join(str(int(out[k].iloc[i])) for k in keys)}); one row per "
              f"({', '.join(keys)})")
    parts = out.groupby(group, sort=True) if group else [(None, out)]
    for g, part in parts:
        if len(part) != T * N:
            have = set(zip(part["t"], part["aircraft"], strict=True))
            gap = next(((t, a) for t in range(T) for a in range(N) if (t, a) not in have), None)
            where = f"{group} {g} " if group else ""
            _fail(source, "t", f"{where}has {len(part)} rows, expected T*N = {T}*{N} = {T * N}; "
                  f"first missing (t, aircraft) is {gap}")
    return out.sort_values(keys, ignore_index=True)


def read_plan(path: str | Path, inst: Instance | None = None) -> pd.DataFrame:
    """Read and validate a plan CSV; return it ordered by (t, aircraft), T*N rows.

    Columns beyond :data:`PLAN_COLUMNS` are dropped.

    Parameters
    ----------
    path : str or Path
        The plan CSV.
    inst : Instance, optional
        With it the plan must cover exactly t = 0..T-1 and aircraft 0..N-1 with actions
        in 0..M and ids in 1..M; without it, a complete (t, aircraft) grid starting at 0
        is required.

    Returns
    -------
    pandas.DataFrame
        The checked plan, T*N rows ordered by (t, aircraft); ``attrs["source"]`` is the
        path.

    Raises
    ------
    PlanError
        Naming the file and the column, for a missing, empty, unreadable or invalid plan.
    """
    path = Path(path)
    try:
        df = pd.read_csv(path)
    except FileNotFoundError:
        raise PlanError(f"{path}: plan file not found") from None
    except pd.errors.EmptyDataError:
        raise PlanError(f"{path}: plan file is empty "
                        "(docs/spec.md section 8 plan format)") from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise PlanError(f"{path}: not a readable CSV ({exc})") from None
    out = _validate_frame(df, str(path), inst)
    out.attrs["source"] = str(path)
    return out


def plan_actions(df: pd.DataFrame, inst: Instance) -> tuple[np.ndarray, np.ndarray]:
    """(initial placement, actions) of a plan frame.

    Parameters
    ----------
    df : pandas.DataFrame
        The plan frame (checked as :func:`read_plan` checks a file).
    inst : Instance
        The instance the plan is for.

    Returns
    -------
    placement : numpy.ndarray
        (N,) vertiport ids, the ``location`` column at t = 0.
    actions : numpy.ndarray
        (T, N) paper codes, as requested.

    Raises
    ------
    PlanError
        For an invalid plan frame.
    """
    df = _validate_frame(df, "<plan frame>", inst)
    return _placement_actions({c: df[c].to_numpy() for c in ("action", "location")}, inst)


def _placement_actions(cols, inst: Instance) -> tuple[np.ndarray, np.ndarray]:
    """(placement, actions) of checked plan columns in (t, aircraft) order."""
    actions = np.asarray(cols["action"], dtype=np.int64).reshape(inst.T, inst.N)
    placement = np.asarray(cols["location"], dtype=np.int64)[: inst.N].copy()
    return placement, actions


def read_placement(path: str | Path, inst: Instance) -> np.ndarray:
    """Initial placement = ``location`` at t = 0 of a plan.

    Checked against the pads with :meth:`Instance.check_placement`. A placement whose
    aircraft are not numbered in increasing vertiport order (SPEC section 4) is used as
    given, with a warning.

    Parameters
    ----------
    path : str or Path
        The plan CSV.
    inst : Instance
        The instance the plan is for.

    Returns
    -------
    numpy.ndarray
        (N,) int64 vertiport ids.

    Raises
    ------
    PlanError
        For an invalid plan file.
    InstanceError
        When the placement does not fit the pads.
    """
    placement, _ = plan_actions(read_plan(path, inst), inst)
    inst.check_placement(placement, what=f"placement from {path} (location at t=0)")
    if np.any(np.diff(placement) < 0):
        log.warning("%s: aircraft are not numbered in increasing vertiport order: %s",
                    path, placement.tolist())
    return placement


def default_placement(inst: Instance) -> np.ndarray:
    """A deterministic initial placement for when no optimiser plan exists.

    Round-robin fill: aircraft are dealt one at a time to vertiports 1, 2, ..., M, 1, 2, ...,
    skipping vertiports whose pads are full, so the fleet is spread as evenly as the pads
    allow; the aircraft are then numbered in increasing vertiport order (SPEC section 4).
    Example: M = 3, N = 5, 3 pads each -> [1, 1, 2, 2, 3].

    Parameters
    ----------
    inst : Instance
        The instance.

    Returns
    -------
    numpy.ndarray
        (N,) int64 vertiport ids, non-decreasing.

    Raises
    ------
    PlanError
        When the pads hold fewer than N aircraft (not for a validated instance).
    """
    counts = np.zeros(inst.M + 1, dtype=np.int64)
    placed = 0
    while placed < inst.N:
        progressed = False
        for k in range(1, inst.M + 1):
            if placed < inst.N and counts[k] < inst.pads[k]:
                counts[k] += 1
                placed += 1
                progressed = True
        if not progressed:  # unreachable for a validated instance (total pads >= N)
            raise PlanError(f"{inst.source}: total pads {inst.total_pads} < N = {inst.N}")
    placement = np.repeat(np.arange(inst.M + 1), counts)
    inst.check_placement(placement)
    return placement


def initial_placement(inst: Instance, placement=None) -> np.ndarray:
    """``placement`` as an int64 array checked against the pads, or, for None, the
    deterministic fill of :func:`default_placement`.

    The pipeline starts every method from the optimiser's placement: its plan's t = 0
    locations.

    Parameters
    ----------
    inst : Instance
        The instance.
    placement : array_like, optional
        N vertiport ids; None: :func:`default_placement`.

    Returns
    -------
    numpy.ndarray
        (N,) int64 vertiport ids.

    Raises
    ------
    InstanceError
        When the placement does not fit the pads.
    """
    out = default_placement(inst) if placement is None else np.asarray(placement, dtype=np.int64)
    inst.check_placement(out)
    return out


# --------------------------------------------------------------------------- replay
@dataclass
class ReplayReport:
    """The result of replaying a plan's actions through the dynamics.

    Attributes
    ----------
    profit : float
        Replayed episode profit ($).
    recorded_profit : float
        Sum of the plan's ``profit`` column ($).
    trajectory : Trajectory
        The replayed :class:`Trajectory`.
    disagreements : list[str]
        One line per recorded cell that differs from the replay (naming t, aircraft,
        column, recorded and replayed values).
    source : str
        The plan's name in messages (its file).
    ok : bool
        No disagreement, and the replayed profit matches the recorded one to the cent.
    """

    profit: float
    recorded_profit: float
    trajectory: Trajectory
    disagreements: list[str] = field(default_factory=list)
    source: str = "<plan>"

    @property
    def ok(self) -> bool:
        """No disagreement, and the replayed profit matches the recorded one to the cent."""
        return not self.disagreements and abs(self.profit - self.recorded_profit) < PROFIT_TOL

    def summary(self, max_lines: int = 20) -> str:
        """A human-readable report: profits, verdict, and the first disagreements.

        Parameters
        ----------
        max_lines : int
            Most disagreements listed; the rest are counted.

        Returns
        -------
        str
            The report, one item per line.
        """
        lines = [
            f"plan: {self.source}",
            f"replayed profit: ${self.profit:,.2f}",
            f"recorded profit: ${self.recorded_profit:,.2f}",
        ]
        if self.ok:
            lines.append("OK: the plan's actions reproduce its recorded outcomes and profit")
        else:
            diff = self.profit - self.recorded_profit
            lines.append(f"DISAGREES: {len(self.disagreements)} recorded cell(s) differ from the "
                         f"replay; profit difference ${diff:,.6f}")
            lines += ["  " + d for d in self.disagreements[:max_lines]]
            if len(self.disagreements) > max_lines:
                lines.append(f"  ... and {len(self.disagreements) - max_lines} more")
        return "\n".join(lines)


def replay_plan(inst: Instance, df: pd.DataFrame, source: str | None = None) -> ReplayReport:
    """Replay a plan's ``action`` column from its t = 0 locations (batteries full).

    Every recorded outcome column is compared with the replay: integer columns exactly,
    batteries within :data:`BATTERY_TOL_KWH`, money within :data:`MONEY_TOL` per cell.

    Parameters
    ----------
    inst : Instance
        The instance the plan is for.
    df : pandas.DataFrame
        The plan (e.g. :func:`read_plan`'s frame).
    source : str, optional
        The plan's name in messages (default: ``df.attrs["source"]``, else ``<plan>``).

    Returns
    -------
    ReplayReport
        The replay and every disagreement with the recorded outcomes.

    Raises
    ------
    PlanError
        For an invalid plan frame.
    """
    source = source or str(df.attrs.get("source", "<plan>"))
    rec = _validate_frame(df, source, inst)
    return _replay_columns(inst, {c: rec[c].to_numpy() for c in PLAN_COLUMNS}, source)


def replay_plans(insts, df: pd.DataFrame, group: str, source: str) -> dict[int, ReplayReport]:
    """:func:`replay_plan` of each plan in one frame.

    The frame is checked once (a bad cell, a repeated or missing (g, t, aircraft) is a
    :class:`PlanError` naming it).

    Parameters
    ----------
    insts : Sequence[Instance]
        Instances of the same T, N, M (e.g. sampled days of one case); plan g is replayed
        on ``insts[g]``.
    df : pandas.DataFrame
        The plans.
    group : str
        The integer column (e.g. ``scenario``) whose rows of each value g are a whole plan.
    source : str
        The frame's name in messages (its file).

    Returns
    -------
    dict[int, ReplayReport]
        The replay of each plan, by g.

    Raises
    ------
    PlanError
        For an invalid frame or a g outside 0..len(insts)-1.
    """
    rec = _validate_frame(df, source, insts[0], group=group)
    values = rec[group].to_numpy()
    cols = {c: rec[c].to_numpy() for c in PLAN_COLUMNS}
    cells = insts[0].T * insts[0].N
    out = {}
    for lo in range(0, len(rec), cells):
        g = int(values[lo])
        if not 0 <= g < len(insts):
            _fail(source, group,
                  f"{group} {g} is not one of the {len(insts)} plans' numbers 0..{len(insts) - 1}")
        out[g] = _replay_columns(insts[g], {c: v[lo:lo + cells] for c, v in cols.items()},
                                 f"{source} {group} {g}")
    return out


def _replay_columns(inst: Instance, rec: dict[str, np.ndarray], source: str) -> ReplayReport:
    """Replay checked plan columns (T*N cells in (t, aircraft) order) and compare them."""
    placement, actions = _placement_actions(rec, inst)
    traj = simulate(inst, placement, actions)
    rep = _plan_columns(inst, traj)
    found: list[tuple[int, int, str]] = []
    for c_i, c in enumerate(_COMPARED):
        r, p = rec[c], rep[c]
        if c in INT_COLUMNS:
            bad = r != p
        else:
            tol = BATTERY_TOL_KWH if "battery" in c else MONEY_TOL
            bad = np.abs(r - p) > tol
        found += [(int(i), c_i, f"t={int(rec['t'][i])} aircraft={int(rec['aircraft'][i])} "
                   f"{c}: recorded {r[i].item()!r}, replayed {p[i].item()!r}")
                  for i in np.nonzero(bad)[0]]
    disagreements = [msg for _, _, msg in sorted(found)]  # in (t, aircraft) order, then column
    return ReplayReport(
        profit=traj.total_profit,
        recorded_profit=float(rec["profit"].sum()),
        trajectory=traj,
        disagreements=disagreements,
        source=source,
    )
