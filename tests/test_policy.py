"""A user's dispatcher (deepdispatch.policy, config custom_methods, deepdispatch evaluate):
loading it, running it, its config entry, and a method added to the registry alone."""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd
import pytest

from deepdispatch import registry
from deepdispatch.cli import main
from deepdispatch.evaluate import gap_summary, gap_table
from deepdispatch.instance import load_instance
from deepdispatch.optimize import solve
from deepdispatch.plans import read_plan, replay_plan, write_plan
from deepdispatch.policy import Policy, load_factory, make_policy, policy_source, run_online
from deepdispatch.report.tables import gap_summary_table
from deepdispatch.results import profit_row
from deepdispatch.stochastic.methods import hindsight_rows, score_method
from deepdispatch.stochastic.scenario_files import read_scenarios, write_scenarios
from deepdispatch.stochastic.scenarios import DemandModel, sample_days
from deepdispatch.stochastic.summary import summary_frame
from deepdispatch.synthetic import synthetic_instance
from tests.conftest import REPO

EXAMPLES = REPO / "docs" / "examples"
SPEC = "busiest_route:make"


@pytest.fixture(autouse=True)
def examples_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    """A synthetic case (M = 3, N = 3, T = 4), its JSON and its optimum's plan."""
    inst = synthetic_instance(3, 3, 4, seed=3, range_miles=40.0, pads=2)
    d = tmp_path_factory.mktemp("case")
    inst.to_json(d / "M3_N3_HDB.json")
    inst = load_instance(d / "M3_N3_HDB.json")
    opt = solve(inst)
    assert opt.optimal
    write_plan(d / "opt.csv", inst, opt.trajectory)
    return inst, d, opt


def test_load_factory_says_what_is_wrong():
    with pytest.raises(ValueError, match="expected MODULE:FACTORY"):
        load_factory("busiest_route.make")
    with pytest.raises(ValueError, match="module 'no_such_module' does not import"):
        load_factory("no_such_module:make")
    with pytest.raises(ValueError, match="has no callable 'nope'"):
        load_factory("busiest_route:nope")
    with pytest.raises(ValueError, match="module 'no_such_module' not found"):
        policy_source("no_such_module:make")
    assert policy_source(SPEC).endswith("docs/examples/busiest_route.py")


def test_make_policy_checks_the_interface(case, monkeypatch):
    inst, _, _ = case
    module = type(sys)("not_a_policy")
    module.make = lambda instance, seed: object()
    module.one_argument = lambda instance: object()
    monkeypatch.setitem(sys.modules, "not_a_policy", module)
    with pytest.raises(ValueError, match="lacks reset"):
        make_policy("not_a_policy:make", inst)
    with pytest.raises(ValueError, match=r"must take \(instance, seed\)"):
        make_policy("not_a_policy:one_argument", inst)
    assert isinstance(make_policy(SPEC, inst), Policy)


def test_the_example_runs_to_a_plan_that_replays(case):
    inst, _, opt = case
    run = run_online(inst, make_policy(SPEC, inst), opt.trajectory.location[0])
    assert run.status == "ok" and run.step_seconds.shape == (inst.T,)
    assert 0 < run.profit <= opt.objective + 1e-6
    # it flies: more than the profit of waiting all day (zero)
    assert ((run.trajectory.actions != run.trajectory.location)
            & (run.trajectory.actions > 0)).any()


def test_a_user_method_s_entry_and_its_defaults():
    m = registry.user_method("mine", {"policy": SPEC})
    assert (m.family, m.stages, m.seeded, m.label, m.policy) \
        == ("user", registry.USER_STAGES, False, "mine", SPEC)
    assert registry.user_method("mine", {"policy": SPEC, "seeded": True,
                                         "stages": ["grid"]}).stages == ("grid",)
    with pytest.raises(ValueError, match="'greedy' is a method of the pipeline"):
        registry.user_method("greedy", {"policy": SPEC})


def test_evaluate_on_a_case_prints_the_profit_and_gap_of_the_plan(case, tmp_path, capsys):
    inst, d, opt = case
    out = tmp_path / "plan.csv"
    assert main(["evaluate", str(d / "M3_N3_HDB.json"), "--policy", SPEC,
                 "--opt", str(d / "opt.csv"), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    profit = replay_plan(inst, read_plan(out, inst)).profit
    gap = 100 * (opt.objective - profit) / opt.objective
    assert f"profit ${profit:,.2f}; optimum ${opt.objective:,.2f}; gap {gap:.4f}%" in text
    expected = run_online(inst, make_policy(SPEC, inst), opt.trajectory.location[0]).profit
    assert profit == pytest.approx(expected, abs=1e-6)
    assert main(["evaluate", str(d / "M3_N3_HDB.json"), "--policy", "busiest_route:nope",
                 "--out", str(out)]) == 2


def test_evaluate_on_days_gives_the_stage_s_rows(case, tmp_path, capsys):
    inst, d, opt = case
    write_scenarios(tmp_path / "days.csv", inst, sample_days(inst, DemandModel(), seed=5, n=4))
    days = read_scenarios(tmp_path / "days.csv", inst)
    rows_csv = tmp_path / "rows.csv"
    assert main(["evaluate", str(d / "M3_N3_HDB.json"), "--policy", SPEC,
                 "--opt", str(d / "opt.csv"), "--days", str(tmp_path / "days.csv"),
                 "--name", "busiest_route", "--rows", str(rows_csv),
                 "--out", str(tmp_path / "plans.csv")]) == 0
    text = capsys.readouterr().out
    placement = opt.trajectory.location[0]
    stage = score_method("busiest_route", inst, days, placement, tmp_path / "stage.csv",
                         policy=SPEC)
    written = pd.read_csv(rows_csv)
    assert written["profit"].round(2).tolist() == stage["profit"].round(2).tolist()
    both = pd.concat([hindsight_rows(inst, days, placement), stage], ignore_index=True)
    pct = (summary_frame(both).set_index(["case", "method"])
           .loc[(inst.case, "busiest_route"), "pct_hindsight_mean"])
    assert f"{pct:.2f}% of hindsight" in text
    assert 0 < pct <= 100 + 1e-9


def test_a_method_added_to_the_registry_alone_reaches_the_tables(monkeypatch):
    extra = registry.Method("tmp_method", "Temporary", "baseline", ("grid",), False, "#F0E442", "*",
                            "a test's")
    methods = (*registry.METHODS[:1], extra, *registry.METHODS[1:])
    monkeypatch.setattr(registry, "METHODS", methods)
    monkeypatch.setattr(registry, "_BY_NAME", {m.name: m for m in methods})
    rows = []
    for case, opt_profit in (("M3_N5_HDB", 100.0), ("M3_N5_MDB", 200.0)):
        rows += [profit_row(case, "opt", opt_profit, status="optimal"),
                 profit_row(case, "tmp_method", 0.9 * opt_profit),
                 profit_row(case, "greedy", 0.5 * opt_profit)]
    summary = gap_summary(gap_table(pd.DataFrame(rows)))
    assert summary["method"].tolist() == ["tmp_method", "greedy"]  # the registry's order
    table = gap_summary_table(summary)
    assert "Temporary" in table.body.index.get_level_values(0)[:1]
    assert registry.style("tmp_method") == {"color": "#F0E442", "marker": "*", "label": "Temporary"}
    assert np.isclose(summary.set_index("method").loc["tmp_method", "gap_percent_mean"], 10.0)


def test_extending_page_shows_the_example_module():
    page = (REPO / "docs" / "extending.md").read_text()
    code = (EXAMPLES / "busiest_route.py").read_text()
    body = code.split('"""', 2)[2].strip()  # the module without its docstring
    assert body in page
    assert (EXAMPLES / "custom_methods.yaml").read_text().split("custom_methods:", 1)[1].strip() \
        in page
