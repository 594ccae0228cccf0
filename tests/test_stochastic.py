"""Stochastic stage (SPEC section 9): sampler, scenario files, online methods,
the hindsight bound, the fixed-placement optimum, tables, config and workflow."""

from __future__ import annotations

import copy
import dataclasses
import itertools
import json
import re

import numpy as np
import pandas as pd
import pytest
import yaml

from deepdispatch import registry
from deepdispatch.agents.profiles import resolve_hyper, with_overrides
from deepdispatch.agents.train import train
from deepdispatch.baselines import run_baseline
from deepdispatch.config import ConfigError, deep_merge, validate_config
from deepdispatch.dynamics import simulate, step
from deepdispatch.envs import SequentialDispatchEnv
from deepdispatch.envs.sequential import SequentialCore
from deepdispatch.instance import Instance
from deepdispatch.optimize import solve
from deepdispatch.optimize.graph import build_graph
from deepdispatch.optimize.resolve import FlowResolver
from deepdispatch.plans import PlanError, plan_actions, read_plan, write_plan
from deepdispatch.policy import run_online
from deepdispatch.stochastic.day_plans import replay_day_plans
from deepdispatch.stochastic.defaults import DEFAULTS, ONLINE_METHODS, TRAINED_METHODS
from deepdispatch.stochastic.imitation import ImitationSettings, train_imitation
from deepdispatch.stochastic.methods import (
    hindsight_day,
    load_training,
    make_policy,
    run_method,
    saa_futures,
    score_method,
)
from deepdispatch.stochastic.online import GreedyPolicy
from deepdispatch.stochastic.scenario_files import (
    Scenarios,
    read_scenarios,
    scenario_frame,
    scenario_instance,
    write_scenarios,
)
from deepdispatch.stochastic.scenarios import (
    DemandModel,
    ScenarioError,
    day_seed,
    sample_days,
    training_days,
)
from deepdispatch.stochastic.summary import (
    StochasticCheckError,
    check_rows,
    collect_rows,
    summary_frame,
)
from deepdispatch.stochastic.trained import (
    SEED_BLOCK,
    QNetworkPolicy,
    load_run,
    online_profit,
    stochastic_days,
    train_stochastic,
)
from deepdispatch.stochastic.tuned import train_forecast
from deepdispatch.synthetic import synthetic_instance
from tests.conftest import REPO, run_snakemake


# --------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def tiny():
    """M = 3, N = 3, T = 4 with every route flown: a case small enough to solve many days."""
    inst = synthetic_instance(3, 3, 4, seed=3, range_miles=40.0, pads=2)
    assert len(inst.routes) >= 4
    return inst


@pytest.fixture(scope="module")
def opt(tiny):
    res = solve(tiny)
    assert res.optimal
    return res


@pytest.fixture(scope="module")
def days(tiny):
    return sample_days(tiny, DemandModel(), seed=7, n=6)


def _short_ma(**over):
    """The default MA-DQN profile, trained briefly (a few seconds on the tiny case)."""
    short = dict(episodes=150, learning_starts=200, eval_every_episodes=10)
    return with_overrides(resolve_hyper(None, "ma_dqn"), {**short, **over})


@pytest.fixture(scope="module")
def ma_run(tiny, opt, tmp_path_factory):
    """A short ma_dqn run on the mean day (as the pipeline's), from the optimum's placement."""
    out = tmp_path_factory.mktemp("ma_dqn")
    return train(tiny, "ma_dqn", 0, out, _short_ma(), opt.placement, profile="improved"), out


@pytest.fixture(scope="module")
def stoch_run(tiny, opt, days, tmp_path_factory):
    """A short ma_dqn_stoch run (sampled training days, test days ``days`` excluded)."""
    out = tmp_path_factory.mktemp("ma_dqn_stoch")
    res = train_stochastic(tiny, 0, out, _short_ma(), opt.placement, profile="improved",
                           eval_days=3, exclude=days)
    return res, out


@pytest.fixture(scope="module")
def tuned_run(tiny, opt, days, tmp_path_factory):
    """A short mpc_tuned run (three training days, two scales; the test days ``days`` excluded)."""
    out = tmp_path_factory.mktemp("mpc_tuned")
    return train_forecast(tiny, 0, opt.placement, out, days=3, scales=[1.0, 1.3], exclude=days), out


@pytest.fixture(scope="module")
def dagger_run(tiny, opt, days, tmp_path_factory):
    """A short ma_dagger run (two rounds of three training days; ``days`` excluded)."""
    out = tmp_path_factory.mktemp("ma_dagger")
    settings = ImitationSettings(days=3, rounds=1, eval_days=2, epochs=10)
    return train_imitation(tiny, 0, opt.placement, out, settings=settings, exclude=days), out


@pytest.fixture(scope="module")
def policies(tiny, opt, ma_run, stoch_run, tuned_run, dagger_run):
    """One policy per online method (their models are built once)."""
    fut = saa_futures(tiny, DemandModel(), 0, 4)
    runs = {m: load_training(m, d, tiny)
            for m, d in (("ma_dqn", ma_run[1]), ("ma_dqn_stoch", stoch_run[1]),
                         ("mpc_tuned", tuned_run[1]), ("ma_dagger", dagger_run[1]))}
    assert set(runs) == set(TRAINED_METHODS)
    return {m: make_policy(m, tiny, opt_actions=opt.actions, futures=fut, run=runs.get(m))
            for m in ONLINE_METHODS}


# --------------------------------------------------------------------------- sampler
def _standardised(inst, model, n, seed=0):
    d = sample_days(inst, model, seed, n).astype(float)
    mu = np.where(inst.feasible, inst.demand, 0).astype(float)
    cells = np.broadcast_to(mu > 0, d.shape[1:])
    return d[:, cells], mu[cells], model.variance(mu[cells])


@pytest.mark.parametrize("model", [DemandModel(), DemandModel("negative_binomial", 10.0),
                                   DemandModel("negative_binomial", 2.0), DemandModel(sigma=0.3),
                                   DemandModel("negative_binomial", 2.0, sigma=0.3)],
                         ids=lambda m: m.label())
def test_sampler_means_and_variances(tiny, model):
    """Each cell's sample mean is within 4.5 standard errors of the instance's demand
    (24+ cells: a false alarm has probability < 2e-4), and each cell's sample variance is
    within 20% of the model's (n = 3000 days: the relative sd of a sample variance is
    below 5% for these counts, 11% with the shock's heavier tail)."""
    n = 3000
    x, mu, var = _standardised(tiny, model, n)
    assert mu.size >= 20
    se = np.sqrt(var / n)
    assert np.all(np.abs(x.mean(axis=0) - mu) < 4.5 * se), (x.mean(axis=0) - mu) / se
    ratio = x.var(axis=0, ddof=1) / var
    assert np.all(np.abs(ratio - 1) < 0.2), ratio
    # and the pooled variance ratio within 5% (shock: days are correlated, 10%)
    assert abs(ratio.mean() - 1) < (0.1 if model.sigma > 0 else 0.05)


def test_negative_binomial_is_overdispersed_and_poisson_is_not(tiny):
    mu = np.where(tiny.feasible, tiny.demand, 0)
    assert np.allclose(DemandModel().variance(mu), mu)
    assert np.allclose(DemandModel("negative_binomial", 2.0).variance(mu), mu + mu**2 / 2)
    with pytest.raises(ValueError, match="dispersion"):
        DemandModel("negative_binomial", None)
    with pytest.raises(ValueError, match="distribution"):
        DemandModel("binomial")


def test_days_are_reproducible_and_streams_differ(tiny):
    a = sample_days(tiny, DemandModel(), 0, 5)
    assert np.array_equal(a, sample_days(tiny, DemandModel(), 0, 5))
    assert np.array_equal(a[2:4], sample_days(tiny, DemandModel(), 0, 2, first=2))  # day s fixed
    train = sample_days(tiny, DemandModel(), 0, 5, stream="train")
    assert not any(np.array_equal(x, y) for x in a for y in train)
    assert not np.array_equal(a, sample_days(tiny, DemandModel(), 1, 5))
    # seed streams: distinct spawn keys for the two streams, cases and days
    keys = {day_seed(0, s, c, i).spawn_key
            for s in ("test", "train") for c in ("A", "B") for i in range(3)}
    assert len(keys) == 12
    assert (a >= 0).all() and ((a == 0) | tiny.feasible).all()


def test_training_days_never_equal_test_days():
    """On a one-cell instance (few distinct days) training days skip every test day."""
    inst = synthetic_instance(2, 1, 1, seed=11, range_miles=60.0, max_demand=1)
    data = copy.deepcopy(inst.data)
    for s in data["steps"]:
        for d in s["demand"]:
            d["passengers"] = 1
    inst = type(inst).from_dict(data)
    test = sample_days(inst, DemandModel(), 0, 3)
    values = {tuple(d[0][inst.feasible]) for d in test}
    it = training_days(inst, DemandModel(), 0, exclude=test)
    train = [next(it) for _ in range(30)]
    assert not any(np.array_equal(x, y) for x in test for y in train)
    assert {tuple(d[0][inst.feasible]) for d in train}.isdisjoint(values)


# --------------------------------------------------------------------------- files
def test_scenario_file_round_trip_and_day_instance(tiny, days, tmp_path):
    path = tmp_path / "sc.csv"
    write_scenarios(path, tiny, days)
    df = pd.read_csv(path)
    assert list(df.columns) == ["scenario", "t", "origin", "destination", "passengers"]
    assert len(df) == len(days) * tiny.T * len(tiny.routes)  # zeros included
    back = read_scenarios(path, tiny)
    assert np.array_equal(back.demand, days)
    day = scenario_instance(tiny, days[1], 1)
    assert np.array_equal(day.demand, days[1])
    assert np.array_equal(day.price_per_kwh, tiny.price_per_kwh) and day.routes == tiny.routes
    # the day's JSON is the day: validated as an instance file, it gives the same arrays
    again = Instance.from_dict(day.data)
    for f in ("demand", "pads", "miles", "feasible", "price_per_kwh"):
        assert np.array_equal(getattr(again, f), getattr(day, f)), f
    with pytest.raises(ScenarioError, match="not a route"):
        scenario_instance(tiny, np.ones_like(days[1]))


def _bad(df: pd.DataFrame, kind: str, inst) -> pd.DataFrame:
    df = df.copy()
    route = inst.routes[1]
    if kind == "missing route":
        return df.drop(index=df.index[(df["t"] == 2) & (df["origin"] == route[0])
                                      & (df["destination"] == route[1]) & (df["scenario"] == 1)])
    if kind == "negative":
        df.loc[5, "passengers"] = -1
    elif kind == "fractional":
        df["passengers"] = df["passengers"].astype(float)
        df.loc[7, "passengers"] = 2.5
    elif kind == "unknown step":
        df.loc[3, "t"] = inst.T
    elif kind == "unknown route":
        df.loc[4, ["origin", "destination"]] = [1, 1]
    elif kind == "scenario gap":
        df.loc[df["scenario"] == 1, "scenario"] = 7
    elif kind == "duplicate":
        df = pd.concat([df, df.iloc[[9]]], ignore_index=True)
    elif kind == "missing column":
        df = df.drop(columns="passengers")
    elif kind == "text":
        df["t"] = df["t"].astype(object)
        df.loc[2, "t"] = "two"
    return df


@pytest.mark.parametrize(("kind", "pattern"), [
    ("missing route", r"has 71 rows, expected one per \(scenario, t, route\) = 3 x 4 x 6 = 72; "
                      r"missing route \(\d, \d\) at step 2 of scenario 1"),
    ("negative", r"column 'passengers': row 7 of the file holds -1: .*>= 0"),
    ("fractional", r"column 'passengers': row 9 of the file holds 2.5, not an integer"),
    ("unknown step", r"column 't': row 5 of the file holds 4: unknown step; .*0..3"),
    ("unknown route", r"column 'origin': row 6 of the file: \(\d, \d\) is not a route"),
    ("scenario gap", r"column 'scenario': .* 0..S-1 without gaps; 1 is missing"),
    ("duplicate", r"column 'scenario': row \d+ of the file repeats"),
    ("missing column", r"column 'passengers': missing"),
    ("text", r"column 't': row 4 of the file holds 'two', not a finite number"),
])
def test_bad_scenario_files_name_file_column_and_row(tiny, days, tmp_path, kind, pattern):
    df = _bad(scenario_frame(tiny, days[:3]), kind, tiny)
    path = tmp_path / "bad.csv"
    df.to_csv(path, index=False)
    with pytest.raises(ScenarioError, match=pattern) as exc:
        read_scenarios(path, tiny)
    assert str(path) in str(exc.value)


def test_bad_scenario_file_fails_before_any_work(tiny, days, tmp_path, monkeypatch):
    """The CLI reads and checks the days before it solves or simulates anything."""
    import deepdispatch.optimize
    from deepdispatch.cli import main

    inst_path = tmp_path / "inst.json"
    tiny.to_json(inst_path)
    bad = tmp_path / "bad.csv"
    _bad(scenario_frame(tiny, days[:2]), "negative", tiny).to_csv(bad, index=False)

    def no_work(*a, **k):
        raise AssertionError("solved before checking the scenario file")

    monkeypatch.setattr(deepdispatch.optimize, "solve", no_work)
    out = tmp_path / "out.csv"
    assert main(["online", "mpc", str(inst_path), str(bad), "--out", str(out)]) == 2
    assert not out.exists()


# --------------------------------------------------------------------------- optimiser option
def _best_from(inst, placement) -> float:
    """Brute force: best profit of every joint-action sequence from ``placement``."""
    joint = [np.array(a) for a in itertools.product(range(inst.M + 1), repeat=inst.N)]

    def dfs(t, loc, bat):
        if t == inst.T:
            return 0.0
        best = -np.inf
        for a in joint:
            o = step(inst, t, loc, bat, a)
            best = max(best, o.total_profit + dfs(t + 1, o.next_location, o.next_battery_kwh))
        return best

    return dfs(0, np.asarray(placement), np.full(inst.N, inst.battery_kwh))


def test_solve_with_a_fixed_placement_is_the_optimum_from_it():
    inst = synthetic_instance(2, 2, 3, seed=11, range_miles=40.0, pads=1)
    free = solve(inst)
    seen = []
    for place in ([1, 2], [2, 1]):
        res = solve(inst, placement=np.array(place))
        assert res.optimal and res.placement.tolist() == place  # kept, even unsorted
        assert res.trajectory.location[0].tolist() == place
        assert res.objective == pytest.approx(_best_from(inst, place), abs=1e-6)
        seen.append(res.objective)
    assert max(seen) == pytest.approx(free.objective, abs=1e-6)


def test_fixed_placement_never_beats_the_free_optimum(tiny, opt):
    other = np.array([3, 3, 1])
    res = solve(tiny, placement=other)
    assert res.placement.tolist() == [3, 3, 1] and res.optimal
    assert res.objective <= opt.objective + 1e-6
    assert solve(tiny, placement=opt.placement).objective == pytest.approx(opt.objective, abs=1e-6)


# --------------------------------------------------------------------------- methods
def test_hindsight_equals_solve_with_fixed_placement(tiny, opt, days):
    resolver = FlowResolver(tiny)
    for s in range(3):
        day = scenario_instance(tiny, days[s], s)
        h = hindsight_day(resolver, day, opt.placement, s)
        ref = solve(day, placement=opt.placement)
        assert h.status == "optimal" and h.profit == pytest.approx(ref.objective, abs=0.005)
        assert h.trajectory.location[0].tolist() == opt.placement.tolist()
    assert h.profit <= solve(day).objective + 0.005  # the free placement can only do better


def test_a_repriced_resolver_solves_as_one_built_at_those_prices(tiny):
    prices = np.asarray(tiny.price_per_kwh)[::-1] * 3.0
    dear = dataclasses.replace(tiny, price_per_kwh=prices)
    built, repriced = build_graph(dear), build_graph(tiny).repriced(prices)
    for field in ("arc_kind", "arc_tail", "arc_head", "arc_t", "arc_cost"):
        assert np.array_equal(getattr(built, field), getattr(repriced, field)), field
    want = solve(dear).objective
    assert want != pytest.approx(solve(tiny).objective, abs=0.01)  # the prices matter here
    resolver = FlowResolver(tiny)
    resolver.reprice(prices)
    assert np.array_equal(resolver.mean.price_per_kwh, prices)
    sol = resolver.solve(0, np.zeros(resolver.graph.n_arcs, dtype=np.int64), tiny.demand[0],
                         choose_placement=True)
    assert sol.status == "optimal" and sol.objective == pytest.approx(want, abs=1e-6)
    with pytest.raises(ValueError, match="prices must have shape"):
        resolver.reprice(prices[:-1])


def test_hindsight_bounds_every_method_on_every_day(tiny, opt, days, policies):
    sc = Scenarios(days)
    day_insts = [scenario_instance(tiny, days[s], s) for s in range(len(days))]
    hind = run_method("hindsight", tiny, sc, opt.placement, days=day_insts)
    rows = [pd.DataFrame({"case": "c", "M": 3, "N": 3, "block": "SYN", "method": "hindsight",
                          "seed": pd.NA, "scenario": range(len(days)),
                          "profit": [r.profit for r in hind], "online_seconds": 0.0,
                          "status": "optimal"})]
    for m, pol in policies.items():
        runs = [run_online(day, pol, opt.placement) for day in day_insts]
        for s, r in enumerate(runs):
            assert r.status == "ok"
            assert r.profit <= hind[s].profit + 0.005, (m, s, r.profit, hind[s].profit)
        rows.append(rows[0].assign(method=m, profit=[r.profit for r in runs], status="ok"))
    check_rows(pd.concat(rows, ignore_index=True))  # the pipeline's check agrees


def test_on_the_mean_day_hindsight_and_mpc_equal_the_deterministic_optimum(tiny, opt, policies):
    mean_day = scenario_instance(tiny, np.where(tiny.feasible, tiny.demand, 0))
    h = hindsight_day(FlowResolver(tiny), mean_day, opt.placement)
    assert h.profit == pytest.approx(opt.objective, abs=0.005)
    for m in ("mpc", "opt_plan"):
        r = run_online(mean_day, policies[m], opt.placement)
        assert r.profit == pytest.approx(opt.objective, abs=0.005), m


def test_online_greedy_on_the_mean_day_is_the_greedy_baseline(tiny, opt):
    base = run_baseline(tiny, "greedy", opt.placement)
    online = run_online(tiny, GreedyPolicy(tiny), opt.placement)
    assert np.array_equal(base.actions, online.trajectory.actions)


class _Spy:
    """Wraps a policy; records what it is shown."""

    def __init__(self, policy):
        self.policy, self.seen = policy, []

    @property
    def status(self):
        return self.policy.status

    def reset(self, placement):
        self.policy.reset(placement)

    def act(self, t, location, battery_kwh, demand_t):
        self.seen.append((t, demand_t.shape, demand_t.flags.writeable))
        return self.policy.act(t, location, battery_kwh, demand_t)


@pytest.mark.parametrize("method", ONLINE_METHODS)
def test_online_methods_are_non_anticipative(tiny, opt, days, policies, method):
    """Two days equal up to step t get the same actions up to step t, for every t; and the
    policy is only ever shown one step's demand, read-only."""
    base = days[0]
    differs_later = False
    # after step t: nobody travels, or the day's steps in reverse order (t = -1: from the start)
    for t, later in itertools.product(range(-1, tiny.T - 1), (np.zeros_like(base), base[::-1])):
        other = base.copy()
        other[t + 1:] = later[t + 1:]
        spy = _Spy(policies[method])
        a = run_online(scenario_instance(tiny, base), spy, opt.placement).trajectory.actions
        b = run_online(scenario_instance(tiny, other), spy, opt.placement).trajectory.actions
        assert np.array_equal(a[: t + 1], b[: t + 1]), (method, t)
        differs_later |= not np.array_equal(a, b)
        shape = (tiny.M + 1, tiny.M + 1)
        assert spy.seen == [(s, shape, False) for s in range(tiny.T)] * 2
    assert differs_later or method == "opt_plan", \
        f"{method} never reacted to the requests: no power"


def test_mpc_resolves_one_model_and_reports_its_solve_times(tiny, opt, days, policies):
    pol = policies["mpc"]
    before = len(pol.resolver.solve_seconds)
    highs = pol.resolver.highs
    run_online(scenario_instance(tiny, days[2]), pol, opt.placement)
    assert pol.resolver.highs is highs  # same model object, re-solved
    assert len(pol.resolver.solve_seconds) == before + tiny.T
    assert all(0 < s < 5 for s in pol.resolver.solve_seconds)


def test_the_one_future_re_solves_reach_highs_default_optimum_without_feasibility_jump(
        tiny, opt, days, policies):
    """mpc's model runs without HiGHS's feasibility jump, mpc_saa's with it; from every
    state mpc reaches on a day, a re-solve ends at the optimum the default settings find."""
    def jump(m):
        return policies[m].resolver.highs.getOptionValue("mip_heuristic_run_feasibility_jump")[1]

    assert (jump("mpc"), jump("mpc_tuned"), jump("mpc_saa")) == (False, False, True)
    default = FlowResolver(tiny)
    pol, day = policies["mpc"], scenario_instance(tiny, days[4])
    seen = []
    original = pol.resolver.solve

    def solve_and_compare(t, past_flow, demand_t, *args, **kwargs):
        sol = original(t, past_flow, demand_t, *args, **kwargs)
        want = default.solve(t, past_flow, demand_t, *args, **kwargs)
        seen.append((sol.status, want.status, sol.objective, want.objective))
        return sol

    pol.resolver.solve = solve_and_compare
    try:
        assert run_online(day, pol, opt.placement).status == "ok"
    finally:
        del pol.resolver.solve
    assert len(seen) == tiny.T
    for status, want_status, got, want in seen:
        assert status == want_status == "optimal" and got == pytest.approx(want, abs=1e-6)


def test_score_method_writes_plans_that_replay_on_each_day(tiny, opt, days, tmp_path):
    sc = Scenarios(days[:3])
    out = tmp_path / "mpc.csv"
    rows = score_method("mpc", tiny, sc, opt.placement, out)
    assert list(rows.columns[:10]) == ["case", "M", "N", "block", "method", "seed", "scenario",
                                       "profit", "online_seconds", "status"]
    df = pd.read_csv(out)
    assert df.columns[0] == "scenario" and len(df) == 3 * tiny.T * tiny.N
    day_insts = [scenario_instance(tiny, days[s], s) for s in range(3)]
    reps = replay_day_plans(out, day_insts)
    assert all(r.ok for r in reps.values())
    assert [reps[s].profit for s in range(3)] == pytest.approx(rows["profit"].tolist(), abs=0.005)
    df.loc[df["scenario"] == 1, "profit"] += 1.0
    df.to_csv(out, index=False)
    assert not replay_day_plans(out, day_insts)[1].ok
    # the file is checked once for every day: a missing row or an unknown day is named
    df.drop(index=df.index[(df["scenario"] == 2) & (df["t"] == 1)][:1]).to_csv(out, index=False)
    with pytest.raises(PlanError, match=r"scenario 2 has .* rows, expected T\*N"):
        replay_day_plans(out, day_insts)
    df.assign(scenario=df["scenario"] + 1).to_csv(out, index=False)
    with pytest.raises(PlanError, match=r"scenario 3 is not one of the 3 plans"):
        replay_day_plans(out, day_insts)


def test_cli_online_runs_every_method(tiny, opt, days, tmp_path):
    from deepdispatch.cli import main

    inst_path, sc_path, plan = tmp_path / "i.json", tmp_path / "s.csv", tmp_path / "opt.csv"
    tiny.to_json(inst_path)
    write_scenarios(sc_path, tiny, days[:2])
    write_plan(plan, tiny, opt.trajectory)
    for m in ("hindsight", "opt_plan", "greedy"):
        out, rows = tmp_path / f"{m}.csv", tmp_path / f"{m}_rows.csv"
        assert main(["online", m, str(inst_path), str(sc_path), "--out", str(out),
                     "--rows", str(rows), "--placement", str(plan)]) == 0
        assert len(pd.read_csv(rows)) == 2 and out.exists()
    assert main(["online", "ma_dqn", str(inst_path), str(sc_path),
                 "--out", str(tmp_path / "x.csv")]) == 2
    assert main(["online", "mpc", str(inst_path), str(sc_path), "--out", str(tmp_path / "x.csv"),
                 "--run", str(tmp_path)]) == 2


# --------------------------------------------------------------------------- trained methods
def _observations(env, actions):
    """Play ``actions`` (T, N) in ``env`` from its current state; every observation seen."""
    seen = []
    for a in actions.reshape(-1):
        seen.append(env.core.observe(env.agent))
        env.step(int(a))
    return seen


def test_core_start_step_resumes_an_episode_exactly(tiny, opt):
    """Beginning step t from the state an episode reached (and its demand row) gives the
    observations, masks and outcome of the episode itself."""
    ref = SequentialCore(tiny, opt.placement, "dollar", obs_mask=True, obs_extra=True)
    other = SequentialCore(tiny, opt.placement, "dollar", obs_mask=True, obs_extra=True)
    for t in range(tiny.T):
        loc, bat = ref.location.copy(), ref.battery.copy()
        other.start_step(t, loc, bat, tiny.demand[t] if t % 2 else None)
        for i in range(tiny.N):
            assert np.array_equal(ref.mask(i), other.mask(i)) \
                and np.array_equal(ref.observe(i), other.observe(i))
            a = int(opt.actions[t, i])
            ref.decide(a)
            other.decide(a)
        assert np.array_equal(ref.location, other.location) \
            and np.array_equal(ref.battery, other.battery)
    with pytest.raises(ValueError, match="step 4 outside"):
        other.start_step(tiny.T, loc, bat)


def test_env_plays_other_requests_and_keeps_the_forecast(tiny, opt, days):
    """reset(options={'demand': day}) plays the day: profits are the day's (dynamics),
    step t's demand block is the day's, the next-step features stay the instance's; a plain
    reset is the instance again, bit for bit."""
    env = SequentialDispatchEnv(tiny, opt.placement, "dollar", obs_mask=True, obs_extra=True)
    core = env.core
    env.reset()
    plain = _observations(env, opt.actions)
    day = days[1]
    env.reset(options={"demand": day})
    profit, obs = 0.0, []
    for t in range(tiny.T):
        for i in range(tiny.N):
            obs.append(core.observe(i))
            if i == 0:
                routes = core.arrays.routes_j, core.arrays.routes_k
                demand = slice(core.layout.demand, core.layout.identity)
                assert np.allclose(obs[-1][demand], day[t][routes] / core.arrays.d_scale)
            profit += env.step(int(opt.actions[t, i]))[4]["profit"]
    ref = scenario_instance(tiny, day)
    assert profit == pytest.approx(simulate(ref, opt.placement, opt.actions).total_profit, abs=1e-9)
    extra, M = core.layout.extra, tiny.M
    # next step's outbound demand and price: the forecast's
    nxt = slice(extra + 5 * M, extra + 6 * M + 1)
    assert all(np.array_equal(a[nxt], b[nxt]) for a, b in zip(plain, obs, strict=True))
    assert any(not np.array_equal(a, b) for a, b in zip(plain, obs, strict=True))
    env.reset()
    assert core.demand is tiny.demand
    assert all(np.array_equal(a, b)
               for a, b in zip(plain, _observations(env, opt.actions), strict=True))
    with pytest.raises(ValueError, match="integers >= 0 of shape"):
        core.set_demand(day[:2])


def test_online_ma_dqn_on_the_mean_day_is_the_run_s_greedy_plan(tiny, ma_run, stoch_run):
    for res, out in (ma_run, stoch_run):
        run = load_run(out, tiny)
        placement, plan = plan_actions(read_plan(out / "plan.csv", tiny), tiny)
        online = run_online(tiny, QNetworkPolicy(tiny, run.q, run.hyper, run.placement), placement)
        assert np.array_equal(online.trajectory.actions, plan)
        assert online.profit == pytest.approx(res.profit, abs=1e-9)


def test_online_ma_dqn_on_a_day_is_the_greedy_episode_of_that_day(tiny, ma_run, days):
    """Acting online (fresh step t from the real state each step) equals one greedy
    episode of the env played on the day (the core carried from step to step)."""
    run = load_run(ma_run[1], tiny)
    policy = QNetworkPolicy(tiny, run.q, run.hyper, run.placement)
    env = SequentialDispatchEnv(tiny, run.placement, run.hyper.reward, obs_mask=run.hyper.masking,
                                obs_extra=run.hyper.obs_extra)
    for s in range(3):
        online = run_online(scenario_instance(tiny, days[s]), policy, run.placement)
        obs, _ = env.reset(options={"demand": days[s]})
        done, profit = False, 0.0
        while not done:
            obs, _, done, _, info = env.step(run.q.act(obs))
            profit += info["profit"]
        assert np.array_equal(online.trajectory.actions, env.joint_actions())
        assert online.profit == pytest.approx(profit, abs=1e-9)


def test_train_demand_sampler_hook(tiny, opt, tmp_path):
    """A sampler that returns the instance's own demand changes nothing (same curve and
    plan as no sampler); one that draws days is called once per episode and the episodes
    then earn the days' profits (the curve differs)."""
    hyper = _short_ma(episodes=40, learning_starts=100)
    plain = train(tiny, "ma_dqn", 3, tmp_path / "plain", hyper, opt.placement)
    same = train(tiny, "ma_dqn", 3, tmp_path / "same", hyper, opt.placement,
                 demand_sampler=lambda: tiny.demand)
    assert (tmp_path / "plain/curve.csv").read_text() == (tmp_path / "same/curve.csv").read_text()
    assert np.array_equal(plain.trajectory.actions, same.trajectory.actions)
    drawn = []
    it = training_days(tiny, DemandModel(), 0)

    def sampler():
        drawn.append(next(it))
        return drawn[-1]

    train(tiny, "ma_dqn", 3, tmp_path / "days", hyper, opt.placement, demand_sampler=sampler)
    curve = pd.read_csv(tmp_path / "days/curve.csv")
    assert len(drawn) >= len(curve) == 40  # one per episode (and SB3's first reset)
    assert len({d.tobytes() for d in drawn}) == len(drawn)
    assert not curve.equals(pd.read_csv(tmp_path / "plain/curve.csv"))
    with pytest.raises(ValueError, match="needs ma_dqn"):
        train(tiny, "sa_dqn", 0, None, resolve_hyper(None, "sa_dqn"), opt.placement,
              demand_sampler=sampler)


def test_ma_dqn_stoch_keeps_the_best_network_on_held_out_training_days(tiny, opt, days, stoch_run):
    res, out = stoch_run
    rec = res.hyper["training_demand"]
    assert rec["eval_days"] == 3 and rec["first_day"] == 0 and rec["episode_days_drawn"] >= 150
    held, it = stochastic_days(tiny, DemandModel(), 0, 0, 3, exclude=days)
    episodes = [next(it) for _ in range(rec["episode_days_drawn"])]
    test = {d.tobytes() for d in days}
    assert not any(d.tobytes() in test for d in [*held, *episodes])  # never a test day
    assert not {d.tobytes() for d in held} & {d.tobytes() for d in episodes}  # held out
    run = load_run(out, tiny)
    assert run.stochastic and run.seed == 0
    kept = online_profit(run.q, run.hyper, tiny, opt.placement,
                         [scenario_instance(tiny, d) for d in held])
    assert kept == pytest.approx(rec["best_eval_profit"], abs=1e-6)  # the best score seen, restored
    other, _ = stochastic_days(tiny, DemandModel(), 0, 1, 3)
    assert SEED_BLOCK > 10**5 and not np.array_equal(other, held)  # seeds use other days


def test_trained_methods_score_and_check_their_runs(tiny, opt, days, ma_run, stoch_run, tmp_path):
    from deepdispatch.cli import main

    sc = Scenarios(days[:2])
    rows = score_method("ma_dqn_stoch", tiny, sc, opt.placement, tmp_path / "p.csv",
                        run_dir=stoch_run[1])
    assert rows["seed"].tolist() == [0, 0] and rows["method"].tolist() == ["ma_dqn_stoch"] * 2
    with pytest.raises(ValueError, match="trained on the mean day is not method ma_dqn_stoch"):
        score_method("ma_dqn_stoch", tiny, sc, opt.placement, tmp_path / "p.csv", run_dir=ma_run[1])
    with pytest.raises(ValueError, match="has seed 0, not 2"):
        score_method("ma_dqn", tiny, sc, opt.placement, tmp_path / "p.csv", run_dir=ma_run[1],
                     seed=2)
    inst_path, sc_path = tmp_path / "i.json", tmp_path / "s.csv"
    tiny.to_json(inst_path)
    write_scenarios(sc_path, tiny, days[:2])
    out, rows_path = tmp_path / "ma.csv", tmp_path / "ma_rows.csv"
    assert main(["online", "ma_dqn", str(inst_path), str(sc_path), "--out", str(out),
                 "--rows", str(rows_path), "--run", str(ma_run[1])]) == 0
    cli_rows = pd.read_csv(rows_path)
    assert cli_rows["seed"].tolist() == [0, 0]
    day_insts = [scenario_instance(tiny, days[s], s) for s in range(2)]
    assert all(r.ok for r in replay_day_plans(out, day_insts).values())
    direct = run_method("ma_dqn", tiny, sc, opt.placement, run=load_run(ma_run[1], tiny))
    assert cli_rows["profit"].tolist() == pytest.approx([r.profit for r in direct], abs=1e-6)


# --------------------------------------------------------------------------- tables
def _rows(profits: dict[str, list[float]]) -> pd.DataFrame:
    out = []
    for m, ps in profits.items():
        for s, p in enumerate(ps):
            out.append({"case": "M3_N5_HDB", "M": 3, "N": 5, "block": "HDB", "method": m,
                        "seed": pd.NA, "scenario": s, "profit": p, "online_seconds": 0.6,
                        "status": "optimal" if m == "hindsight" else "ok",
                        "max_step_seconds": 0.2, "steps": 6})
    return pd.DataFrame(out)


def test_summary_mean_of_ratios_paired_difference_and_intervals():
    df = _rows({"hindsight": [100.0, 200.0, 400.0], "mpc": [90.0, 190.0, 380.0],
                "greedy": [50.0, 100.0, 200.0]})
    check_rows(df)
    f = summary_frame(df).set_index(["case", "method"])
    g = f.loc[("M3_N5_HDB", "greedy")]
    assert g["pct_hindsight_mean"] == pytest.approx(50.0) \
        and g["pct_hindsight_ci95"] == pytest.approx(0.0)
    m = f.loc[("M3_N5_HDB", "mpc")]
    assert m["pct_hindsight_mean"] == pytest.approx(np.mean([90, 95, 95]))  # mean of ratios
    diff = np.array([50, 100, 200]) - np.array([90, 190, 380])
    from scipy import stats
    half = stats.t.ppf(0.975, 2) * diff.std(ddof=1) / np.sqrt(3)
    assert g["diff_mpc_mean"] == pytest.approx(diff.mean()) \
        and g["diff_mpc_ci95"] == pytest.approx(half)
    assert g["decision_seconds_mean"] == pytest.approx(0.1) \
        and g["decision_seconds_max"] == pytest.approx(0.2)
    assert ("all", "greedy") in f.index


def test_check_rows_fails_loudly(tmp_path):
    df = _rows({"hindsight": [100.0, 200.0], "mpc": [90.0, 200.5]})
    with pytest.raises(StochasticCheckError,
                       match=r"mpc earns \$200.50 on scenario 1, more than hindsight"):
        check_rows(df)
    with pytest.raises(StochasticCheckError, match="covers scenarios"):
        check_rows(_rows({"hindsight": [100.0, 200.0], "mpc": [90.0]}))
    bad = _rows({"hindsight": [100.0], "mpc": [90.0]})
    bad.loc[0, "status"] = "time_limit"
    with pytest.raises(StochasticCheckError, match="not proven optimal"):
        check_rows(bad)
    two = pd.concat([_rows({"hindsight": [100.0], "mpc": [90.0]}).assign(demand=d)
                     for d in ("poisson", "nb_k2")])
    check_rows(two)  # the same scenario under two demand models is two days
    with pytest.raises(StochasticCheckError, match="nb_k2 M3_N5_HDB: mpc earns"):
        check_rows(two.assign(profit=np.where((two["demand"] == "nb_k2") & (two["method"] == "mpc"),
                                              101.0, two["profit"])))
    p = tmp_path / "r.csv"
    _rows({"mpc": [1.0], "hindsight": [2.0]}).to_csv(p, index=False)
    assert collect_rows([p])["method"].tolist() == ["hindsight", "mpc"]


# --------------------------------------------------------------------------- config, workflow
@pytest.fixture(scope="module")
def default_config() -> dict:
    return yaml.safe_load((REPO / "config/config.yaml").read_text())


def test_config_section_equals_the_package_defaults(default_config):
    assert default_config["stochastic"] == DEFAULTS


@pytest.mark.parametrize(("override", "pattern"), [
    ({"demand": {"distribution": "negative_binomial"}}, r"stochastic.demand.dispersion"),
    ({"demand": {"sigma": -1}}, r"stochastic.demand.sigma"),
    ({"methods": ["mpc"]}, r"stochastic.methods"),
    ({"test_days": 0}, r"stochastic.test_days"),
    ({"colour": 1}, r"stochastic.*unknown key"),
])
def test_bad_stochastic_config_names_the_key(default_config, override, pattern):
    bad = deep_merge(copy.deepcopy(default_config), {"stochastic": override})
    with pytest.raises(ConfigError, match=pattern):
        validate_config(bad)


def test_workflow_plans_the_stochastic_target_in_all(tmp_path):
    res = run_snakemake(["-n", "--quiet", "rules", "--", "stochastic"], tmp_path, timeout=300)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    jobs = {m.group(1): int(m.group(2)) for m in
            re.finditer(r"^(\w+)\s+(\d+)\s*$", out, flags=re.M)}
    assert jobs["stochastic_scenarios"] == 36
    cfg = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    seeds, own = len(cfg["run"]["seeds"]), len(cfg["stochastic"]["seeds"])
    # hindsight, opt_plan, mpc, greedy on every case; ma_dqn on every case per trained
    # seed, ma_dqn_stoch and mpc_tuned per stage seed; mpc_saa and ma_dagger (seeded by the
    # stage) on their 3 cases
    assert jobs["stochastic_method"] == 36 * 4 + 36 * seeds + 2 * 36 * own + 2 * 3 * own
    # the stage's trainings per stage seed; the mean-day training per trained seed
    assert jobs["stochastic_train"] == jobs["stochastic_tune"] == 36 * own
    assert jobs["stochastic_imitate"] == 3 * own and jobs["train_ma_dqn"] == 36 * seeds
    # 3 cases, 2 more demand models: the 4 unseeded methods and the seeded ones
    assert jobs["stochastic_sweep_method"] == 3 * 2 * (4 + seeds + 4 * own)
    assert jobs["stochastic_tables"] == jobs["stochastic_figures"] == 1
    assert jobs["report_stochastic"] == 1  # the report's page and the README block
    snakefile = (REPO / "Snakefile").read_text()
    rule_all = snakefile.split("rule all:")[1].split("\nrule ")[0]
    assert "rules.stochastic.input" in rule_all  # part of the default run


def test_figures_draw_from_the_tables(tmp_path):
    from deepdispatch.stochastic.figures import compute_figure, pct_hindsight_figure, sweep_figure
    from deepdispatch.stochastic.summary import sweep_frame
    from deepdispatch.style import save_figure

    df = _rows({"hindsight": [100.0, 200.0, 400.0], "mpc": [90.0, 190.0, 380.0],
                "opt_plan": [80.0, 150.0, 300.0]})
    df["demand"] = "poisson"
    df.loc[df["method"] == "mpc", "online_seconds"] = 3.0
    sweep = pd.concat([df, df.assign(
        demand="nb_k2", profit=df["profit"] * np.where(df["method"] == "hindsight", 1, 0.9))])
    frame = sweep_frame(sweep, ["M3_N5_HDB"])
    assert frame["dispersion"].tolist()[0] == np.inf \
        and set(frame["demand"]) == {"poisson", "nb_k2"}
    summary = summary_frame(df)
    for name, fig in [("a", pct_hindsight_figure(summary)), ("b", compute_figure(summary)),
                      ("c", sweep_figure(frame))]:
        assert fig.axes
        save_figure(fig, tmp_path / f"{name}.png", tmp_path / f"{name}.pdf", dpi=50)
        assert (tmp_path / f"{name}.png").stat().st_size > 0


def test_rule_paths_and_run_settings():
    from deepdispatch.stochastic.paths import (
        RUN_PATTERN,
        run_files,
        run_params,
        saa_cases,
        stage_cases,
        stoch_train_hyper,
        sweep_cases,
        trained_run_files,
        training_records,
    )

    stoch = copy.deepcopy(DEFAULTS)
    grid = ["M4_N10_HDB", "M4_N10_MDB", "M4_N10_LDB", "M3_N5_HDB"]
    cases = stage_cases(stoch, grid)
    assert cases == grid
    saa = saa_cases(stoch, ["M3_N5_HDB", "M4_N10_MDB"])
    assert saa == ["M4_N10_MDB"]
    stoch["ma_dqn_stoch"]["cases"] = ["M3_N5_HDB"]
    # ma_dqn acts with every trained seed; mpc_saa and ma_dqn_stoch run stochastic.seeds ([0])
    files = run_files(stoch, "rows", ["M3_N5_HDB", "M4_N10_MDB"], [0, 1])
    assert "results/stochastic/rows/mpc_saa/seed0/M4_N10_MDB.csv" in files
    assert not any("mpc_saa/seed1" in f or "ma_dqn_stoch/seed1" in f for f in files)
    assert not any("mpc_saa" in f and "M3_N5_HDB" in f for f in files)
    assert "results/stochastic/rows/ma_dqn/seed1/M4_N10_MDB.csv" in files
    assert not any("ma_dqn_stoch" in f and "M4_N10_MDB" in f for f in files)
    # 4 unseeded methods on 2 cases, mpc_saa on 1, ma_dqn 2 seeds x 2 cases, ma_dqn_stoch on
    # 1, mpc_tuned on 2, ma_dagger on 1 (M4_N10_MDB)
    assert len(files) == 4 * 2 + 1 + 2 * 2 + 1 + 2 + 1
    assert "results/stochastic/rows/ma_dagger/seed0/M4_N10_MDB.csv" in files
    stoch["seeds"] = [0, 1]
    assert len(run_files(stoch, "rows", ["M3_N5_HDB", "M4_N10_MDB"], [0, 1])) \
        == 4 * 2 + 2 + 2 * 2 + 2 + 2 * 2 + 2
    assert trained_run_files("ma_dqn/seed1", "M3_N5_HDB") == [
        "results/train/ma_dqn/seed1/M3_N5_HDB/q_network.npz",
        "results/train/ma_dqn/seed1/M3_N5_HDB/hyperparameters.json"]
    assert trained_run_files("ma_dqn_stoch/seed0", "M3_N5_HDB")[0] == \
        "results/stochastic/train/ma_dqn_stoch/seed0/M3_N5_HDB/q_network.npz"
    assert trained_run_files("mpc", "M3_N5_HDB") == []
    records = training_records(stoch, ["M3_N5_HDB", "M4_N10_MDB"], [0, 1])
    assert ("mpc_tuned", 1, "M4_N10_MDB",
            "results/stochastic/train/mpc_tuned/seed1/M4_N10_MDB/hyperparameters.json") in records
    # ma_dqn 2 x 2, ma_dqn_stoch 2 seeds x 1 case, mpc_tuned 2 x 2, ma_dagger 2 x 1
    assert len(records) == 4 + 2 + 4 + 2 \
        and all(r[3].endswith("hyperparameters.json") for r in records)
    assert trained_run_files("mpc_tuned/seed3", "M3_N5_HDB") == [
        "results/stochastic/train/mpc_tuned/seed3/M3_N5_HDB/hyperparameters.json"]
    assert trained_run_files("ma_dagger/seed0", "M3_N5_HDB") == [
        "results/stochastic/train/ma_dagger/seed0/M3_N5_HDB/q_network.npz",
        "results/stochastic/train/ma_dagger/seed0/M3_N5_HDB/hyperparameters.json"]
    assert re.fullmatch(RUN_PATTERN, "ma_dqn_stoch/seed2") \
        and not re.fullmatch(RUN_PATTERN, "ma_dqn")
    hyper = stoch_train_hyper(stoch, {"profile": "improved", "profiles": {}})
    assert hyper["eval_every_episodes"] == 10 and hyper["obs_extra"] is True
    assert hyper["max_timesteps"] == 75000 < resolve_hyper(None, "ma_dqn").max_timesteps
    assert hyper["episodes"] == resolve_hyper(None, "ma_dqn").episodes
    bad = deep_merge(copy.deepcopy(stoch),
                     {"ma_dqn_stoch": {"overrides": {"demo_kick": 1, "colour": 2}}})
    with pytest.raises(ValueError,
                       match=r"stochastic.ma_dqn_stoch.overrides: unknown ma_dqn .*colour"):
        stoch_train_hyper(bad, {"profile": "improved", "profiles": {}})
    p = run_params(stoch, "mpc_saa/seed3", "M4_N10_MDB", "nb_k2")
    assert (p["method"], p["seed"], p["demand"]["dispersion"]) == ("mpc_saa", 3, 2.0)
    assert run_params(stoch, "mpc", "M4_N10_MDB")["seed"] is None
    assert sweep_cases(stoch, ["M4_N10_LDB", "M3_N5_HDB"]) == ["M4_N10_LDB"]
    with pytest.raises(ValueError,
                       match=r"stochastic.cases\[0\]': 'M9_N1_HDB' is not a case of the grid"):
        stage_cases(dict(stoch, cases=["M9_N1_HDB"]), grid)


@pytest.mark.slow
@pytest.mark.xdist_group("reference_run")  # tests/conftest.py
def test_stochastic_stage_of_the_reference_run(reference_run):
    """The default target on config/test.yaml (the suite's reference run) includes the
    stage: a pilot of 3 days, up to 5 by Stein's rule, every method (mpc_saa on the case)
    on the pilot's days and then on the days added, the tables, the sweep, the figures,
    and every day's plan replays on that day to its row's profit."""
    work = reference_run
    table = pd.read_csv(work / "results/tables/stochastic.csv")
    assert tuple(sorted(set(table["method"]), key=registry.rank)) == registry.names("stochastic")
    days = json.loads((work / "results/stochastic/days/M3_N5_HDB.json").read_text())
    n = days["days"]
    assert days["pilot_days"] == 3 and 3 <= n <= 5 and days["max_days"] == 5
    assert n == min(5, max(3, *(m["days_needed"] for m in days["methods"].values())))
    pilot = pd.read_csv(work / "results/stochastic/pilot/rows/mpc/M3_N5_HDB.csv")
    mpc = table[table["method"] == "mpc"].reset_index(drop=True)
    assert pilot["scenario"].tolist() == [0, 1, 2] and mpc["scenario"].tolist() == list(range(n))
    # the pilot's days are kept as they ran
    assert np.allclose(mpc["profit"].iloc[:3], pilot["profit"])
    assert len(table) == len(registry.names("stochastic")) * n and list(table.columns[:10]) == [
        "case", "M", "N", "block", "method", "seed", "scenario", "profit", "online_seconds",
        "status"]
    from deepdispatch.instance import load_instance

    inst = load_instance(work / "results/instances/M3_N5_HDB.json")
    sc = read_scenarios(work / "results/scenarios/test/M3_N5_HDB.csv", inst)
    day_insts = [scenario_instance(inst, sc.demand[s], s) for s in range(len(sc))]
    for m in (*registry.names("stochastic", seeded=False), *(f"{m}/seed0" for m in registry.names(
            "stochastic", seeded=True))):
        reps = replay_day_plans(work / f"results/stochastic/plans/{m}/M3_N5_HDB.csv", day_insts)
        rows = table[table["method"] == m.split("/")[0]].set_index("scenario")["profit"]
        assert all(r.ok and abs(r.profit - rows[s]) < 0.005 for s, r in reps.items()), m
    for name in ("stochastic_summary.md", "stochastic_summary.tex", "stochastic_summary.csv",
                 "stochastic_sweep.csv"):
        assert (work / "results/tables" / name).exists()
    assert (work / "results/figures/stochastic_pct_hindsight.png").stat().st_size > 0
    notes = (work / "results/tables/stochastic_notes.rst").read_text()
    section = notes[notes.index("Does learning beat re-optimisation?"):]
    assert all(registry.label(m) in section for m in registry.names("stochastic", trained=True))
    sweep = pd.read_csv(work / "results/tables/stochastic_sweep.csv")
    # Poisson and k = 2
    assert set(sweep["case"]) == {"M3_N5_HDB"} and len(set(sweep["demand"])) == 2
