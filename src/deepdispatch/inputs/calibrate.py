"""Fit the study's implied regime: parameters of :mod:`.regime` whose exact
optima match the study's published OPT profits.

Objective: the sum over the cases of the squared relative error
``(OPT(case; params) - study OPT) / study OPT``, with OPT the proven optimum of
:func:`deepdispatch.optimize.solve` on the instance that
:func:`deepdispatch.inputs.instances.build_instance` makes from the tables of
:func:`.regime.regime_inputs`: the exact optimiser is inside the fit.

Search: cyclic coordinate search, ``passes`` cycles over the coordinates (each block's
demand multipliers by group, then the route-length and range factors, then each implied
price). Each
coordinate is a global one-dimensional search, since the objective is a step function of
every parameter (integer passengers, range and battery thresholds): a grid of ``grid``
points over its bounds (log-spaced for multipliers) and the current value, then
``refine`` golden-section steps around the best grid point; ties keep the value closest
to the current one. A coordinate is scored only on the cases it can change (a block's
multiplier of group ``v4`` only on that block's cases with M >= 4; a price only on the
blocks whose steps it prices), which leaves the other cases' terms as they are. Optima are
cached by instance content and solved ``workers`` at a time. Instances that differ only in
their demand (a demand coordinate's trials of one case) share one flow model: it is built
once by :class:`deepdispatch.optimize.resolve.FlowResolver` and re-solved from the start of
the day with each trial's passenger bounds, the same proven optimum as
:func:`deepdispatch.optimize.solve` at a fraction of its cost (no model build, no plan
decomposition and replay per trial). So do instances that differ in demand and electricity
prices only (a price coordinate's trials): prices change the recharge arcs' costs alone.

Here: the fit (:func:`fit_regime`), the scoring of a given parameter set
(:func:`score_regime`) and the fit's residuals per case (:func:`residual_table`). The most
one aircraft can earn under a parameter set, whatever the demand, is in
:mod:`deepdispatch.inputs.bound`.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pandas as pd

from deepdispatch.instance import Instance
from deepdispatch.optimize import solve
from deepdispatch.optimize.result import ABS_GAP_TOL

from .common import BIN_MINUTES, BINS_PER_DAY, InputError, hhmm_to_minutes
from .instances import build_instance
from .regime import BASE_GROUP, RegimeParameters, demand_groups, implied_periods, regime_inputs

__all__ = ["FitSettings", "FitResult", "RegimeBuilder", "fit_regime", "score_regime",
           "residual_table", "solve_value", "solve_values"]

log = logging.getLogger("deepdispatch.inputs.calibrate")

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
TRACE_COLUMNS = ["pass", "coordinate", "value", "cases", "objective", "solves"]
RESOLVERS_KEPT = 32  # flow models a process keeps for later trials (least recently used out)


@dataclass(frozen=True)
class FitSettings:
    """Bounds of each parameter kind and the search budget (config ``study_regime.fit``)."""

    demand_bounds: tuple[float, float]
    route_length_bounds: tuple[float, float] | None  # None: lengths as measured
    range_bounds: tuple[float, float] | None  # None: the configured range
    price_supplier: str | None  # None: the configured prices
    price_bounds: tuple[float, float]
    passes: int
    grid: int
    refine: int
    time_limit_s: float

    @classmethod
    def from_config(cls, fit: dict[str, Any], time_limit_s: float) -> FitSettings:
        """The settings of config's ``study_regime.fit`` section.

        Parameters
        ----------
        fit : dict[str, Any]
            ``study_regime.fit``: the bounds (a null route-length or range bound keeps
            that parameter as configured), price_supplier, passes, grid, refine.
        time_limit_s : float
            Time limit of each exact solve, seconds.

        Returns
        -------
        FitSettings
            The settings.
        """

        def bounds(key: str) -> tuple[float, float] | None:
            """The (low, high) bounds of ``fit[key]``.

            Parameters
            ----------
            key : str
                The key of ``fit``.

            Returns
            -------
            tuple of float, or None
                The bounds; None where the config's value is null.
            """
            return None if fit[key] is None else tuple(map(float, fit[key]))

        return cls(
            demand_bounds=bounds("demand_bounds"),
            route_length_bounds=bounds("route_length_bounds"),
            range_bounds=bounds("range_bounds"),
            price_supplier=fit["price_supplier"],
            price_bounds=tuple(map(float, fit["price_bounds"])),
            passes=int(fit["passes"]),
            grid=int(fit["grid"]),
            refine=int(fit["refine"]),
            time_limit_s=float(time_limit_s),
        )


class RegimeBuilder:
    """Instances of the grid under a parameter set, from the default inputs tables.

    Parameters
    ----------
    cases : list of dict
        One dict per case with the keyword arguments of ``build_instance`` that vary by
        case (case, M, N, block, block_start, steps, step_minutes, pads).
    tables : dict[str, pandas.DataFrame]
        The default inputs tables: vertiports, routes, daily, demand, prices.
    aircraft : dict
        The aircraft config section, shared by the cases.
    economics : dict
        The economics config section, shared by the cases.
    min_daily_demand : float
        Least daily demand of a feasible route, shared by the cases.
    suppliers : dict[str, dict]
        ``prices.suppliers`` of config.
    base_size : int
        Vertiports of the ``base`` group.
    """

    def __init__(self, cases: list[dict], tables: dict[str, pd.DataFrame], *, aircraft: dict,
                 economics: dict, min_daily_demand: float, suppliers: dict[str, dict],
                 base_size: int):  # fmt: skip
        self.cases = {c["case"]: c for c in cases}
        self.tables = tables
        self.aircraft, self.economics = aircraft, economics
        self.min_daily_demand = float(min_daily_demand)
        self.suppliers = suppliers
        self.base_size = int(base_size)
        self.blocks = list(dict.fromkeys(c["block"] for c in cases))
        self.groups = demand_groups(max(int(c["M"]) for c in cases), self.base_size)

    def block_inputs(self, params: RegimeParameters, block: str) -> dict[str, Any]:
        """The inputs tables of ``block`` under ``params`` (:func:`.regime.regime_inputs`).

        Parameters
        ----------
        params : RegimeParameters
            The parameter set.
        block : str
            The demand block.

        Returns
        -------
        dict[str, Any]
            routes, daily, demand, prices and aircraft.
        """
        t = self.tables
        return regime_inputs(params, block, routes=t["routes"], daily=t["daily"],
                             demand=t["demand"], prices=t["prices"], aircraft=self.aircraft,
                             suppliers=self.suppliers, base_size=self.base_size)  # fmt: skip

    def instances(self, params: RegimeParameters, case_ids: list[str]) -> dict[str, dict]:
        """Instance dicts of ``case_ids`` under ``params``.

        Parameters
        ----------
        params : RegimeParameters
            The parameter set.
        case_ids : list of str
            Cases of the builder.

        Returns
        -------
        dict[str, dict]
            Case id -> instance dict.
        """
        out, per_block = {}, {}
        for cid in case_ids:
            c = self.cases[cid]
            if c["block"] not in per_block:
                per_block[c["block"]] = self.block_inputs(params, c["block"])
            out[cid] = build_instance(**c, vertiports=self.tables["vertiports"],
                                      **per_block[c["block"]], economics=self.economics,
                                      min_daily_demand=self.min_daily_demand)  # fmt: skip
        return out

    def start(self, settings: FitSettings) -> RegimeParameters:
        """The default regime as a parameter set.

        Parameters
        ----------
        settings : FitSettings
            The fit's settings (its ``price_supplier``).

        Returns
        -------
        RegimeParameters
            Multipliers and length factor 1, and each implied price at the default E(t)
            averaged over its period (E(t) unchanged where the default mean is flat over
            the period).
        """
        p = RegimeParameters.neutral(self.blocks, self.groups)
        if settings.price_supplier is None:
            return p
        prices = {}
        default = self.tables["prices"].set_index("bin")["price_per_kwh"]
        for name in implied_periods(self.suppliers, settings.price_supplier):
            bins = _period_bins(self.suppliers[settings.price_supplier], name)
            prices[name] = round(float(default.loc[bins].mean()), 6)
        return replace(p, price_supplier=settings.price_supplier, prices=prices)

    def affected(self, key: tuple, params: RegimeParameters, settings: FitSettings) -> list[str]:
        """The cases a coordinate can change.

        Parameters
        ----------
        key : tuple
            The coordinate (:meth:`.regime.RegimeParameters.with_value`).
        params : RegimeParameters
            The current parameter set.
        settings : FitSettings
            The fit's settings (a price's bounds).

        Returns
        -------
        list of str
            A demand multiplier's block's cases with M >= the group's vertiport; a price's
            cases whose steps it prices (between its bounds); every case otherwise.
        """
        if key[0] == "demand":
            block, group = key[1], key[2]
            need = 0 if group == BASE_GROUP else int(group[1:])
            return [cid for cid, c in self.cases.items() if c["block"] == block and c["M"] >= need]
        if key[0] == "prices":
            lo, hi = settings.price_bounds
            a = self.block_inputs(params.with_value(key, lo),
                                  self.blocks[0])["prices"]["price_per_kwh"].to_numpy()
            b = self.block_inputs(params.with_value(key, hi),
                                  self.blocks[0])["prices"]["price_per_kwh"].to_numpy()
            bins = set(np.nonzero(~np.isclose(a, b))[0].tolist())
            return [cid for cid, c in self.cases.items() if bins & set(_case_bins(c))]
        return list(self.cases)


def _period_bins(spec: dict, name: str) -> list[int]:
    bins = []
    for p in spec["periods"]:
        if p["name"] == name:
            for s, e in p["hours"]:
                a = hhmm_to_minutes(s, name)
                b = hhmm_to_minutes(e, name, allow_24=True)
                bins += list(range(a // BIN_MINUTES, -(-b // BIN_MINUTES)))
    return bins


def _case_bins(c: dict) -> list[int]:
    start = hhmm_to_minutes(c["block_start"], c["case"]) // BIN_MINUTES
    return [(start + t) % BINS_PER_DAY for t in range(int(c["steps"]))]


def solve_value(args: tuple[str, float]) -> float:
    """Proven OPT profit of one instance given as JSON text (picklable for a process pool).

    Parameters
    ----------
    args : tuple[str, float]
        (the instance dict as JSON text, the solver's time limit in seconds).

    Returns
    -------
    float
        The optimum's profit ($).

    Raises
    ------
    InputError
        When the instance is not solved to proven optimality.
    """
    text, time_limit_s = args
    data = json.loads(text)
    res = solve(Instance.from_dict(data, source=f"implied instance {data['case']}"),
                time_limit_s=time_limit_s)
    if not res.optimal:
        raise InputError(f"calibration: {data['case']} not solved to proven optimality "
                         f"({res.status}, gap {res.gap:.3g})")
    return float(res.objective)


def _structure(data: dict) -> str:
    """Hash of an instance dict without its demand and prices: instances with equal hashes
    differ in those only, and share one flow model."""
    steps = [{k: v for k, v in step.items() if k not in ("demand", "price_per_kwh")}
             for step in data["steps"]]
    text = json.dumps({**data, "steps": steps}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()


# this process's flow models by structure (least recently used first)
_resolvers: OrderedDict[str, Any] = OrderedDict()


def solve_values(args: tuple[str, list[str], float]) -> list[float]:
    """Proven OPT profits of instances that differ only in demand and prices (picklable for
    a pool).

    The flow model is built once for the group (or taken from this process's last
    ``RESOLVERS_KEPT`` models) and re-solved from the start of the day, the initial
    placement free, with each instance's demand as the passenger bounds and its prices as
    the recharge arcs' costs (:meth:`~deepdispatch.optimize.resolve.FlowResolver.reprice`);
    each profit is that of the optimal flow under the instance's demand and prices
    (:func:`deepdispatch.optimize.decompose.flow_objective`), as
    :func:`deepdispatch.optimize.solve` reports it.

    Parameters
    ----------
    args : tuple[str, list[str], float]
        (the instances' common structure hash, the instance dicts as JSON text, the
        solver's time limit in seconds).

    Returns
    -------
    list of float
        The optima's profits ($), in the order of the texts.

    Raises
    ------
    InputError
        When an instance is not solved to proven optimality, or the flow's profit differs
        from the solver's objective by a cent or more.
    """
    # imported here, as deepdispatch.optimize.solve imports them: linopy and xarray take
    # about 2 s to import, and the users of this module's RegimeBuilder alone need neither
    from deepdispatch.optimize.decompose import flow_objective
    from deepdispatch.optimize.resolve import FlowResolver

    key, texts, time_limit_s = args
    insts = []
    for text in texts:
        data = json.loads(text)
        insts.append(Instance.from_dict(data, source=f"implied instance {data['case']}"))
    res = _resolvers.pop(key, None)
    if res is None:
        res = FlowResolver(insts[0], time_limit_s=time_limit_s)
    past = np.zeros(res.graph.n_arcs, dtype=np.int64)
    out = []
    for inst in insts:
        if not np.array_equal(inst.price_per_kwh, res.mean.price_per_kwh):
            res.reprice(inst.price_per_kwh)
        sol = res.solve(0, past, inst.demand[0], futures=inst.demand[None],
                        choose_placement=True)
        if sol.status != "optimal":
            raise InputError(f"calibration: {inst.case} not solved to proven optimality "
                             f"({sol.status})")
        profit = float(flow_objective(inst, res.graph, sol.flow))
        if abs(profit - sol.objective) >= ABS_GAP_TOL:
            raise InputError(f"calibration: {inst.case}: the optimal flow's profit {profit:.6f} "
                             f"differs from the solver's objective {sol.objective:.6f}")
        out.append(profit)
    _resolvers[key] = res
    while len(_resolvers) > RESOLVERS_KEPT:
        _resolvers.popitem(last=False)
    return out


def _quiet() -> None:
    logging.disable(logging.WARNING)


class _Optima:
    """OPT profit by instance content, solved in a process pool."""

    def __init__(self, workers: int, time_limit_s: float):
        self.cache: dict[str, float] = {}
        self.time_limit_s = time_limit_s
        self.pool = (ProcessPoolExecutor(max_workers=workers, initializer=_quiet)
                     if workers > 1 else None)
        self.solves = 0

    def __call__(self, instances: list[dict]) -> list[float]:
        texts = [json.dumps(d, sort_keys=True) for d in instances]
        keys = [hashlib.sha1(t.encode()).hexdigest() for t in texts]
        groups: dict[str, dict[str, str]] = {}  # structure -> {content key: text}, to solve
        for d, k, t in zip(instances, keys, texts, strict=True):
            if k not in self.cache:
                groups.setdefault(_structure(d), {})[k] = t
        args = [(s, list(g.values()), self.time_limit_s) for s, g in groups.items()]
        vals = (list(self.pool.map(solve_values, args, chunksize=1))
                if self.pool else [solve_values(a) for a in args])
        for g, v in zip(groups.values(), vals, strict=True):
            self.cache.update(zip(g, v, strict=True))
            self.solves += len(g)
        return [self.cache[k] for k in keys]

    def close(self) -> None:
        if self.pool:
            self.pool.shutdown()


@dataclass
class FitResult:
    """A fitted (or scored) parameter set and the OPT profits it gives.

    Attributes
    ----------
    parameters : RegimeParameters
        The fitted parameters.
    start : RegimeParameters
        The search's start (:meth:`RegimeBuilder.start`).
    objective : float
        Sum over the cases of the squared relative error under ``parameters``.
    start_objective : float
        The same under ``start``.
    implied : dict[str, float]
        Case -> OPT profit under the fitted parameters.
    default : dict[str, float]
        Case -> OPT profit under the default inputs.
    trace : pandas.DataFrame
        pass, coordinate, value, cases, objective, solves (after each coordinate).
    solves : int
        Exact solves made.
    """

    parameters: RegimeParameters
    start: RegimeParameters
    objective: float
    start_objective: float
    implied: dict[str, float]  # case -> OPT profit under the fitted parameters
    default: dict[str, float]  # case -> OPT profit under the default inputs
    trace: pd.DataFrame  # pass, coordinate, value, objective (after each coordinate)
    solves: int


def _coordinates(builder: RegimeBuilder, start: RegimeParameters,
                 settings: FitSettings) -> list[tuple]:
    keys: list[tuple] = [("demand", b, g) for b in builder.blocks for g in builder.groups]
    if settings.route_length_bounds is not None:
        keys.append(("route_length_factor",))
    if settings.range_bounds is not None:
        keys.append(("range_factor",))
    keys += [("prices", p) for p in start.prices]
    return keys


def _bounds(key: tuple, settings: FitSettings) -> tuple[float, float, bool]:
    if key[0] == "demand":
        return (*settings.demand_bounds, True)
    if key[0] == "route_length_factor":
        return (*settings.route_length_bounds, False)
    if key[0] == "range_factor":
        return (*settings.range_bounds, False)
    return (*settings.price_bounds, False)


def _line_search(f: Callable[[list[float]], list[float]], lo: float, hi: float, current: float,
                 log_scale: bool, grid: int, refine: int) -> tuple[float, float]:  # fmt: skip
    """Global 1-D minimisation of a step function: grid + golden section; ties -> nearest
    current."""
    pts = list(np.geomspace(lo, hi, grid) if log_scale else np.linspace(lo, hi, grid))
    pts = sorted({round(float(x), 6) for x in pts} | {round(float(current), 6)})
    vals = f(pts)
    seen = dict(zip(pts, vals, strict=True))

    def dist(x: float) -> float:
        return abs(math.log(x / current)) if log_scale else abs(x - current)

    def best() -> float:
        return min(seen, key=lambda x: (round(seen[x], 12), dist(x)))

    i = pts.index(best())
    a, b = pts[max(i - 1, 0)], pts[min(i + 1, len(pts) - 1)]
    tf = (lambda x: math.log(x)) if log_scale else (lambda x: x)
    inv = (lambda y: math.exp(y)) if log_scale else (lambda y: y)
    ya, yb = tf(a), tf(b)
    for _ in range(refine):
        if yb - ya < 1e-6:
            break
        c, d = yb - GOLDEN * (yb - ya), ya + GOLDEN * (yb - ya)
        xc, xd = round(inv(c), 6), round(inv(d), 6)
        new = [x for x in (xc, xd) if x not in seen]
        if new:
            seen.update(zip(new, f(new), strict=True))
        if seen[xc] <= seen[xd]:
            yb = d
        else:
            ya = c
    x = best()
    return x, seen[x]


def _sq_errors(profits: dict[str, float], targets: dict[str, float]) -> float:
    return float(sum(((profits[c] - targets[c]) / targets[c]) ** 2 for c in profits))


def fit_regime(builder: RegimeBuilder, targets: dict[str, float], settings: FitSettings,
               workers: int = 1) -> FitResult:
    """Fit the parameters to ``targets`` by the module docstring's search.

    Parameters
    ----------
    builder : RegimeBuilder
        The cases and default tables.
    targets : dict[str, float]
        Case -> study OPT profit, every case of the builder.
    settings : FitSettings
        Bounds and search budget.
    workers : int, default 1
        Exact solves at a time (a process pool when > 1).

    Returns
    -------
    FitResult
        The fit, its start, the implied and default OPT profits and the trace.

    Raises
    ------
    InputError
        When a case has no target or an instance is not solved to proven optimality.
    """
    missing = sorted(set(builder.cases) - set(targets))
    if missing:
        raise InputError(f"calibration: no study OPT profit for case(s) {missing}")
    optima = _Optima(workers, settings.time_limit_s)
    try:
        ids = list(builder.cases)

        def profits(params: RegimeParameters, case_ids: list[str]) -> dict[str, float]:
            inst = builder.instances(params, case_ids)
            return dict(zip(case_ids, optima([inst[c] for c in case_ids]), strict=True))

        start = builder.start(settings)
        neutral = RegimeParameters.neutral(builder.blocks, builder.groups)
        default = profits(neutral, ids)
        params = start
        current = profits(params, ids)
        start_obj = _sq_errors(current, targets)
        log.info("calibration: start objective %.6f (sum of squared relative errors over %d cases)",
                 start_obj, len(ids))
        trace = []
        for p in range(settings.passes):
            for key in _coordinates(builder, start, settings):
                cases = builder.affected(key, params, settings)
                lo, hi, log_scale = _bounds(key, settings)

                def f(values: list[float], key=key, cases=cases, params=params) -> list[float]:
                    trials = [params.with_value(key, v) for v in values]
                    insts = [builder.instances(t, cases) for t in trials]
                    flat = optima([d[c] for d in insts for c in cases])
                    out = []
                    for i in range(len(values)):
                        got = dict(zip(cases, flat[i * len(cases) : (i + 1) * len(cases)],
                                       strict=True))
                        out.append(_sq_errors(got, targets))
                    return out

                value, _ = _line_search(f, lo, hi, params.value(key), log_scale, settings.grid,
                                        settings.refine)
                params = params.with_value(key, value)
                current.update(profits(params, cases))
                obj = _sq_errors(current, targets)
                trace.append({"pass": p + 1, "coordinate": ".".join(map(str, key)), "value": value,
                              "cases": len(cases), "objective": obj,
                              "solves": optima.solves})  # fmt: skip
                log.info("calibration: pass %d, %s = %.6g over %d cases: objective %.6f "
                         "(%d solves so far)",
                         p + 1, ".".join(map(str, key)), value, len(cases), obj,
                         optima.solves)  # fmt: skip
        return FitResult(parameters=params, start=start, objective=_sq_errors(current, targets),
                         start_objective=start_obj, implied=current, default=default,
                         trace=pd.DataFrame(trace, columns=TRACE_COLUMNS),
                         solves=optima.solves)  # fmt: skip
    finally:
        optima.close()


def score_regime(builder: RegimeBuilder, targets: dict[str, float], params: RegimeParameters,
                 settings: FitSettings, workers: int = 1) -> FitResult:  # fmt: skip
    """A given parameter set scored as :func:`fit_regime` scores its result (no search).

    Parameters
    ----------
    builder : RegimeBuilder
        The cases and default tables.
    targets : dict[str, float]
        Case -> study OPT profit.
    params : RegimeParameters
        The parameter set.
    settings : FitSettings
        The settings (the solves' time limit).
    workers : int, default 1
        Exact solves at a time.

    Returns
    -------
    FitResult
        ``params`` as both start and result, an empty trace.
    """
    optima = _Optima(workers, settings.time_limit_s)
    try:
        ids = list(builder.cases)
        neutral = RegimeParameters.neutral(builder.blocks, builder.groups)
        default = dict(zip(ids, optima([builder.instances(neutral, ids)[c] for c in ids]),
                           strict=True))
        implied = dict(zip(ids, optima([builder.instances(params, ids)[c] for c in ids]),
                           strict=True))
        obj = _sq_errors(implied, targets)
        return FitResult(parameters=params, start=params, objective=obj, start_objective=obj,
                         implied=implied, default=default,
                         trace=pd.DataFrame(columns=TRACE_COLUMNS),
                         solves=optima.solves)  # fmt: skip
    finally:
        optima.close()


def residual_table(result: FitResult, targets: dict[str, float], cases: dict[str, dict],
                   tolerance: float) -> pd.DataFrame:
    """One row per case: study OPT, our default and implied OPT, their relative errors.

    Parameters
    ----------
    result : FitResult
        The fit.
    targets : dict[str, float]
        Case -> study OPT profit.
    cases : dict[str, dict]
        Case id -> its case dict (M, N, block).
    tolerance : float
        Relative error within which an implied OPT counts as matching.

    Returns
    -------
    pandas.DataFrame
        case, M, N, block, study_opt, default_opt, implied_opt, default_rel_error,
        implied_rel_error, within_tolerance.
    """
    rows = []
    for cid, c in cases.items():
        t = targets[cid]
        d, i = result.default[cid], result.implied[cid]
        rows.append({
            "case": cid, "M": c["M"], "N": c["N"], "block": c["block"], "study_opt": t,
            "default_opt": round(d, 6), "implied_opt": round(i, 6),
            "default_rel_error": round((d - t) / t, 6), "implied_rel_error": round((i - t) / t, 6),
            "within_tolerance": bool(abs(i - t) <= tolerance * t),
        })  # fmt: skip
    return pd.DataFrame(rows)
