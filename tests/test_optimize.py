"""Benchmark optimiser: exactness against brute force and an independent formulation,
exact replay of the optimal plan, bad-input errors, time-outs, determinism."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from deepdispatch.dynamics import REFUSED_NONE, simulate, step
from deepdispatch.instance import InstanceError
from deepdispatch.optimize import ABS_GAP_TOL, OptimizeError, solve
from deepdispatch.optimize.per_aircraft import solve_per_aircraft
from deepdispatch.synthetic import synthetic_instance, synthetic_instance_dict


def brute_force(inst) -> float:
    """Best episode profit over every placement (<= pads) and every joint action sequence,
    stepped through the SPEC-4 dynamics."""
    joint = [np.array(a) for a in itertools.product(range(inst.M + 1), repeat=inst.N)]
    best = -np.inf
    memo: dict = {}

    def dfs(t, loc, bat):
        if t == inst.T:
            return 0.0
        state = (t, tuple(loc), tuple(np.round(bat, 9)))
        if state in memo:
            return memo[state]
        out = -np.inf
        seen = {}
        for a in joint:
            o = step(inst, t, loc, bat, a)
            key = (tuple(o.next_location), tuple(np.round(o.next_battery_kwh, 9)))
            p = o.total_profit
            if key in seen and seen[key] >= p:
                continue  # same next state, no better now: the future is the same
            seen[key] = p
            out = max(out, p + dfs(t + 1, o.next_location, o.next_battery_kwh))
        memo[state] = out
        return out

    for place in itertools.combinations_with_replacement(range(1, inst.M + 1), inst.N):
        loc = np.array(place)
        if (np.bincount(loc, minlength=inst.M + 1) > inst.pads).any():
            continue
        best = max(best, dfs(0, loc, np.full(inst.N, inst.battery_kwh)))
    return best


TINY = [
    dict(M=2, N=2, T=3, seed=11, range_miles=40.0, pads=1),
    dict(M=3, N=2, T=3, seed=12, range_miles=40.0, pads=1),
    dict(M=2, N=3, T=3, seed=13, range_miles=35.0, pads=2, max_demand=6),
    dict(M=3, N=1, T=4, seed=14, range_miles=35.0),
]


@pytest.mark.parametrize("kw", TINY, ids=lambda kw: f"M{kw['M']}N{kw['N']}T{kw['T']}s{kw['seed']}")
def test_optimum_equals_brute_force_on_tiny_instances(kw):
    kw = dict(kw)
    inst = synthetic_instance(kw.pop("M"), kw.pop("N"), kw.pop("T"), kw.pop("seed"), **kw)
    assert inst.routes, "a tiny instance without routes tests nothing"
    res = solve(inst)
    assert res.optimal and res.status == "optimal"
    assert res.objective == pytest.approx(brute_force(inst), abs=1e-6)


SMALL = [
    dict(M=3, N=3, T=4, seed=3, range_miles=40.0, pads=2),
    dict(M=4, N=3, T=4, seed=5, pads=1),
    dict(M=3, N=2, T=6, seed=6, range_miles=35.0, pads=1),
]


@pytest.mark.parametrize("kw", SMALL, ids=lambda kw: f"M{kw['M']}N{kw['N']}T{kw['T']}s{kw['seed']}")
def test_flow_and_per_aircraft_formulations_agree(kw):
    kw = dict(kw)
    inst = synthetic_instance(kw.pop("M"), kw.pop("N"), kw.pop("T"), kw.pop("seed"), **kw)
    flow = solve(inst)
    per = solve_per_aircraft(inst, time_limit_s=60)
    assert flow.optimal and per.optimal
    assert flow.objective == pytest.approx(per.objective, abs=ABS_GAP_TOL / 10)
    assert per.trajectory.total_profit == pytest.approx(flow.trajectory.total_profit,
                                                        abs=ABS_GAP_TOL)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_optimal_plan_replays_exactly_and_is_never_altered(seed):
    inst = synthetic_instance(5, 12, 6, seed, range_miles=45.0)
    res = solve(inst)
    assert res.optimal
    assert np.all(np.diff(res.placement) >= 0), "aircraft numbered in increasing vertiport order"
    inst.check_placement(res.placement)
    traj = simulate(inst, res.placement, res.actions)
    assert traj.total_profit == pytest.approx(res.objective, abs=ABS_GAP_TOL)
    assert abs(res.bound - res.objective) < ABS_GAP_TOL
    assert np.all(traj.stacked("refused") == REFUSED_NONE), "no flight refused or dropped"
    assert np.all(traj.battery_kwh >= -1e-9)


def test_optimum_uses_recharges_when_range_is_short():
    inst = synthetic_instance(3, 4, 6, 21, range_miles=35.0, max_demand=20)
    res = solve(inst)
    assert res.optimal
    assert (res.actions == 0).any()
    assert res.trajectory.stacked("charging_cost").sum() > 0


def test_solution_is_deterministic():
    inst = synthetic_instance(5, 10, 6, 4)
    a, b = solve(inst, seed=0), solve(inst, seed=0)
    assert np.array_equal(a.placement, b.placement)
    assert np.array_equal(a.actions, b.actions)
    assert a.objective == b.objective


def test_result_records_solver_details_and_summary():
    inst = synthetic_instance(3, 5, 6, 0)
    res = solve(inst, threads=1, seed=3)
    assert res.solver_version.startswith("HiGHS ")
    assert res.seed == 3 and res.threads == 1
    assert res.build_seconds >= 0 and res.solve_seconds >= 0
    assert res.gap == pytest.approx(0.0, abs=1e-9)
    s = res.summary()
    assert "optimal" in s and "HiGHS" in s and f"{res.trajectory.total_profit:,.2f}" in s


@pytest.mark.parametrize("limit", [0.01, 0.08])
def test_time_out_is_reported_not_optimal(limit):
    inst = synthetic_instance(5, 20, 12, 3)
    res = solve(inst, time_limit_s=limit)
    assert not res.optimal
    assert res.status == "time_limit"
    assert res.gap > 0
    assert "time_limit" in res.summary()
    if res.trajectory is not None:  # an incumbent: still an exact, replayable plan
        assert res.trajectory.total_profit == pytest.approx(res.objective, abs=ABS_GAP_TOL)
        assert res.bound > res.objective


def test_stopped_incumbent_is_reported_with_its_gap_and_replays_exactly():
    from deepdispatch.optimize.flow import solve_flow

    inst = synthetic_instance(5, 20, 12, 3)
    res = solve_flow(inst, highs_options={"mip_max_improving_sols": 1})
    assert res.trajectory is not None
    assert not res.optimal and res.status != "optimal"
    assert res.bound > res.objective + ABS_GAP_TOL
    assert res.gap == pytest.approx((res.bound - res.objective) / abs(res.objective))
    assert res.trajectory.total_profit == pytest.approx(res.objective, abs=ABS_GAP_TOL)


def test_discretised_energy_brackets_the_exact_optimum():
    inst = synthetic_instance(4, 6, 8, 9, range_miles=40.0)
    exact = solve(inst)
    from deepdispatch.optimize.flow import solve_flow

    lo = solve_flow(inst, energy_step_kwh=10.0, rounding="up")
    hi = solve_flow(inst, energy_step_kwh=10.0, rounding="down")
    assert not lo.optimal and lo.status == "optimal_discretised"
    assert lo.trajectory.total_profit >= lo.objective - ABS_GAP_TOL
    assert lo.trajectory.total_profit <= exact.objective + ABS_GAP_TOL
    assert hi.objective >= exact.objective - ABS_GAP_TOL


def test_discretised_route_energies_are_whole_steps_either_side_of_the_true_ones():
    from deepdispatch.optimize.discretise import route_energy_kwh

    inst = synthetic_instance(4, 6, 8, 9, range_miles=40.0)
    assert np.array_equal(route_energy_kwh(inst, None, "up"), inst.energy_kwh)
    up, down = route_energy_kwh(inst, 10.0, "up"), route_energy_kwh(inst, 10.0, "down")
    assert np.allclose(up / 10.0, np.rint(up / 10.0)) \
        and np.allclose(down / 10.0, np.rint(down / 10.0))
    assert np.all(down <= inst.energy_kwh + 1e-9) and np.all(inst.energy_kwh <= up + 1e-9)
    assert np.all(up - down <= 10.0 + 1e-9)
    with pytest.raises(OptimizeError, match="energy_step_kwh must be > 0"):
        route_energy_kwh(inst, 0.0, "up")
    with pytest.raises(OptimizeError, match="rounding must be"):
        route_energy_kwh(inst, 10.0, "nearest")


# ----------------------------------------------------------------------- bad input
def test_more_aircraft_than_pads_is_a_clear_error():
    d = synthetic_instance_dict(3, 7, 6, 0, pads=2)
    from deepdispatch.instance import Instance

    with pytest.raises(InstanceError, match="total pads 6 < N = 7"):
        Instance.from_dict(d)
    inst = dataclasses.replace(synthetic_instance(3, 6, 6, 0, pads=2), N=7)
    with pytest.raises(OptimizeError, match="no initial placement"):
        solve(inst)


def test_route_longer_than_range_is_a_clear_error():
    inst = synthetic_instance(3, 4, 6, 0)
    short = dataclasses.replace(inst, range_miles=float(inst.miles.max()) / 2)
    with pytest.raises(OptimizeError, match="longer than the aircraft range"):
        solve(short)


def test_negative_demand_is_a_clear_error():
    inst = synthetic_instance(3, 4, 6, 0)
    dem = inst.demand.copy()
    j, k = inst.routes[0]
    dem[2, j, k] = -3
    with pytest.raises(OptimizeError, match="negative demand -3"):
        solve(dataclasses.replace(inst, demand=dem))


@pytest.mark.parametrize("kw", [dict(time_limit_s=0), dict(mip_rel_gap=-0.1), dict(threads=0)])
def test_bad_solver_options_are_rejected(kw):
    with pytest.raises(ValueError):
        solve(synthetic_instance(3, 4, 6, 0), **kw)


# ------------------------------------------------------------ command line and rule
def _case_file(folder, case="M3_N5_HDB", **kw):
    import json

    d = synthetic_instance_dict(3, 5, 6, 0, **kw)
    d["case"], d["block"] = case, case.split("_")[-1]
    path = folder / f"{case}.json"
    path.write_text(json.dumps(d))
    return path


def test_cli_solve_writes_a_plan_that_replays(tmp_path, capsys):
    from deepdispatch.cli import main
    from deepdispatch.instance import load_instance
    from deepdispatch.plans import read_plan, replay_plan

    path = _case_file(tmp_path)
    out = tmp_path / "plan.csv"
    assert main(["solve", str(path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "status optimal" in printed and "gap" in printed
    inst = load_instance(path)
    rep = replay_plan(inst, read_plan(out, inst))
    assert rep.ok
    assert f"${rep.profit:,.2f}" in printed


def test_solve_opt_rule_writes_plan_and_proven_row(tmp_path):
    import pandas as pd

    from deepdispatch.instance import load_instance
    from deepdispatch.plans import read_plan, replay_plan
    from tests.conftest import run_snakemake

    (tmp_path / "results/instances").mkdir(parents=True)
    path = _case_file(tmp_path / "results/instances")
    res = run_snakemake(["--cores", "1", "results/rows/opt/M3_N5_HDB.csv",
                         "--allowed-rules", "solve_opt"],
                        tmp_path, timeout=300)
    assert res.returncode == 0, (res.stdout + res.stderr)[-3000:]
    row = pd.read_csv(tmp_path / "results/rows/opt/M3_N5_HDB.csv").iloc[0]
    assert row["method"] == "opt" and row["status"] == "optimal"
    assert abs(row["profit"] - row["objective"]) < ABS_GAP_TOL
    assert row["bound"] - row["objective"] < ABS_GAP_TOL
    assert str(row["solver"]).startswith("HiGHS")
    inst = load_instance(path)
    rep = replay_plan(inst, read_plan(tmp_path / "results/plans/opt/M3_N5_HDB.csv", inst))
    assert rep.ok and abs(rep.profit - row["profit"]) < ABS_GAP_TOL
    assert (tmp_path / "results/logs/solve_opt/M3_N5_HDB.highs.log").stat().st_size > 0
    assert (tmp_path / "results/benchmarks/solve_opt/M3_N5_HDB.tsv").exists()


# ------------------------------------------------------------------ MIP start
@pytest.mark.parametrize("seed", [0, 1])
def test_greedy_start_is_the_greedy_plan_on_the_exact_graph(seed):
    from deepdispatch.baselines import run_baseline
    from deepdispatch.optimize.decompose import decompose, flow_objective
    from deepdispatch.optimize.graph import build_graph
    from deepdispatch.optimize.start import start_flow
    from deepdispatch.plans import default_placement

    inst = synthetic_instance(5, 12, 6, seed, range_miles=45.0)
    graph = build_graph(inst)
    flow = start_flow(inst, graph, "greedy")
    greedy = run_baseline(inst, "greedy", default_placement(inst))
    placement, actions = decompose(inst, graph, flow)
    assert np.array_equal(placement, default_placement(inst))
    replay = simulate(inst, placement, actions)
    assert np.all(replay.stacked("refused") == REFUSED_NONE), "the start is feasible as it stands"
    assert flow_objective(inst, graph, flow) == pytest.approx(greedy.total_profit, abs=ABS_GAP_TOL)
    assert replay.total_profit == pytest.approx(greedy.total_profit, abs=ABS_GAP_TOL)
    wait = start_flow(inst, graph, "wait")
    assert flow_objective(inst, graph, wait) == 0.0


@pytest.mark.parametrize("rounding", ["up", "down"])
def test_greedy_start_is_feasible_for_the_discretised_model(rounding):
    from deepdispatch.optimize.flow import build_model
    from deepdispatch.optimize.graph import build_graph
    from deepdispatch.optimize.start import start_flow, start_values

    inst = synthetic_instance(4, 8, 8, 9, range_miles=40.0)
    graph = build_graph(inst, energy_step_kwh=10.0, rounding=rounding)
    fm = build_model(inst, graph)
    vals = start_values(inst, fm, start_flow(inst, graph, "greedy"))
    # every constraint of the model holds at the start
    for name, con in fm.model.constraints.items():
        lhs = np.zeros(con.vars.shape)
        for vname, var in fm.model.variables.items():
            lab = var.labels.values.reshape(-1)
            by_label = dict(zip(lab.tolist(), vals[vname].tolist(), strict=True))
            lhs += (np.vectorize(lambda v, by=by_label: by.get(int(v), 0.0))(con.vars.values)
                    * con.coeffs.values)
        lhs = lhs.sum(axis=-1)
        rhs = con.rhs.values
        sign = con.sign.values.reshape(-1)[0] if con.sign.values.size else "="
        if sign == "=":
            assert np.allclose(lhs, rhs), name
        else:
            assert np.all(lhs <= rhs + 1e-9), name
    x = vals["x"]
    assert np.all(x >= 0) and np.all(x == np.rint(x))
    assert np.all(x <= fm.x.upper.values)


def test_solution_with_a_start_is_never_worse_than_the_start():
    from deepdispatch.optimize.flow import solve_flow

    inst = synthetic_instance(5, 20, 12, 3)
    exact = solve(inst)
    warm = solve_flow(inst, start="greedy")
    assert warm.optimal and warm.objective == pytest.approx(exact.objective, abs=ABS_GAP_TOL)
    assert warm.stats["start"] == "greedy" and warm.stats["start_objective"] > 0
    # stopped at once: HiGHS keeps the start as its incumbent, so the plan is the start's
    stopped = solve_flow(inst, start="greedy", time_limit_s=0.01)
    assert not stopped.optimal and stopped.trajectory is not None
    assert stopped.objective >= stopped.stats["start_objective"] - 1e-9
    assert stopped.replay_profit == pytest.approx(stopped.objective, abs=ABS_GAP_TOL)
    limited = solve_flow(inst, start="greedy", highs_options={"mip_max_improving_sols": 1})
    assert limited.objective >= limited.stats["start_objective"] - 1e-9


def test_conservative_discretised_solve_with_start_replays_at_least_its_objective():
    from deepdispatch.optimize.flow import solve_flow

    inst = synthetic_instance(4, 6, 8, 9, range_miles=40.0)
    lo = solve_flow(inst, energy_step_kwh=10.0, rounding="up", start="greedy")
    cold = solve_flow(inst, energy_step_kwh=10.0, rounding="up")
    assert lo.status == "optimal_discretised"
    assert lo.objective == pytest.approx(cold.objective, abs=ABS_GAP_TOL)
    assert lo.replay_profit >= lo.objective - ABS_GAP_TOL
    assert lo.objective >= lo.stats["start_objective"] - 1e-9


def test_unknown_start_policy_is_rejected():
    from deepdispatch.optimize.flow import solve_flow

    with pytest.raises(OptimizeError, match="unknown start policy"):
        solve_flow(synthetic_instance(3, 4, 6, 0), start="lp")


@pytest.mark.parametrize("sign", ["==", "<="])
def test_rows_constraint_adds_exactly_the_rows_of_its_matrix(sign):
    """Rows of very different lengths land in different blocks; together the blocks are
    the matrix's rows, each once, with its coefficients, sign and right-hand side."""
    import linopy
    import xarray as xr
    from scipy import sparse

    from deepdispatch.optimize.flow import _rows_constraint

    rng = np.random.default_rng(5)
    n_rows, n_cols = 40, 300
    lengths = rng.choice([1, 2, 3, 7, 20, 150], size=n_rows)
    rows = np.repeat(np.arange(n_rows), lengths)
    cols = np.concatenate([rng.choice(n_cols, size=k, replace=False) for k in lengths])
    vals = rng.integers(1, 9, size=rows.size) * rng.choice([-1.0, 1.0], size=rows.size)
    mat = sparse.csr_matrix((vals, (rows, cols)), shape=(n_rows, n_cols))
    rhs = rng.integers(0, 5, size=n_rows).astype(float)
    m = linopy.Model()
    x = m.add_variables(lower=xr.DataArray(np.zeros(n_cols), dims=["c"]), name="x")
    _rows_constraint(m, mat, x.labels.values.reshape(-1), sign, rhs, "r")
    assert len(m.constraints) == len(np.unique(np.ceil(np.log2(lengths))))
    got_rows = np.concatenate([m.constraints[n].data.coords[f"{n}_row"].values
                               for n in m.constraints])
    assert sorted(got_rows.tolist()) == list(range(n_rows))
    A = m.matrices.A.toarray()
    assert A.shape == (n_rows, n_cols)
    np.testing.assert_array_equal(A, mat.toarray()[got_rows][:, m.matrices.vlabels])
    np.testing.assert_array_equal(m.matrices.b, rhs[got_rows])
    assert set(m.matrices.sense) == {"=" if sign == "==" else "<"}
    with pytest.raises(ValueError):
        _rows_constraint(m, mat, x.labels.values.reshape(-1), ">=", rhs, "bad")
