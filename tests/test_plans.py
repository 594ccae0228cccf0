"""Plan files (SPEC section 8): round trip, replay to the cent, tampering, bad files, CLI."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from deepdispatch.cli import main
from deepdispatch.dynamics import simulate
from deepdispatch.instance import InstanceError
from deepdispatch.plans import (
    PLAN_COLUMNS,
    PlanError,
    default_placement,
    plan_actions,
    plan_frame,
    read_placement,
    read_plan,
    replay_plan,
    write_plan,
)
from deepdispatch.synthetic import synthetic_instance


@pytest.fixture(scope="module")
def inst():
    return synthetic_instance(4, 7, seed=3)


@pytest.fixture(scope="module")
def traj(inst):
    rng = np.random.default_rng(0)
    actions = rng.integers(0, inst.M + 1, size=(inst.T, inst.N))
    return simulate(inst, default_placement(inst), actions)


@pytest.fixture
def plan_path(tmp_path, inst, traj):
    path = tmp_path / "plans" / "x" / "plan.csv"  # parents are created
    write_plan(path, inst, traj)
    return path


def test_plan_frame_layout(inst, traj):
    df = plan_frame(inst, traj)
    assert list(df.columns) == PLAN_COLUMNS
    assert len(df) == inst.T * inst.N
    assert df[["t", "aircraft"]].values.tolist() \
        == [[t, i] for t in range(inst.T) for i in range(inst.N)]
    assert np.allclose(df.profit, df.revenue - df.operating_cost - df.charging_cost)
    assert df.profit.sum() == pytest.approx(traj.total_profit, abs=1e-9)


def test_round_trip_replays_to_the_cent(inst, traj, plan_path):
    df = read_plan(plan_path, inst)
    placement, actions = plan_actions(df, inst)
    assert np.array_equal(placement, default_placement(inst))
    assert np.array_equal(actions, traj.actions)
    # batteries are written at full precision and read back bit for bit
    assert np.array_equal(df.battery_kwh.to_numpy().reshape(inst.T, inst.N), traj.battery_kwh)
    report = replay_plan(inst, df)
    assert report.ok, report.summary()
    assert report.disagreements == []
    assert round(report.profit, 2) == round(traj.total_profit, 2)
    assert abs(report.recorded_profit - traj.total_profit) < 1e-3
    assert np.array_equal(report.trajectory.stacked("next_battery_kwh"),
                          traj.stacked("next_battery_kwh"))
    assert "OK" in report.summary()


def test_read_placement(inst, plan_path):
    assert np.array_equal(read_placement(plan_path, inst), default_placement(inst))


def test_read_placement_over_pads_is_an_error(inst, traj, tmp_path):
    df = plan_frame(inst, traj)
    df.loc[df.t == 0, "location"] = 1  # all 7 aircraft at vertiport 1 (4 pads)
    path = tmp_path / "bad.csv"
    df.to_csv(path, index=False)
    with pytest.raises(InstanceError, match="vertiport 1 holds 7 aircraft"):
        read_placement(path, inst)


@pytest.mark.parametrize(
    "column, value",
    [("passengers", 3), ("next_location", None), ("revenue", 10.0), ("next_battery_kwh", -1.0)],
)
def test_tampered_plan_disagrees(inst, plan_path, tmp_path, column, value):
    df = pd.read_csv(plan_path)
    row = 2 * inst.N + 1  # t = 2, aircraft 1
    if column == "next_location":
        df.loc[row, column] = df.loc[row, column] % inst.M + 1  # another vertiport
    elif column == "next_battery_kwh":
        df.loc[row, column] = max(df.loc[row, column] + value, 0.5)
    else:
        df.loc[row, column] = df.loc[row, column] + value
    path = tmp_path / "tampered.csv"
    df.to_csv(path, index=False)
    report = replay_plan(inst, read_plan(path, inst))
    assert not report.ok
    assert any(d.startswith(f"t=2 aircraft=1 {column}:") for d in report.disagreements), \
        report.disagreements
    assert "DISAGREES" in report.summary()


def test_tampered_action_changes_replayed_profit(inst, plan_path, tmp_path):
    df = pd.read_csv(plan_path)
    # make aircraft 0 recharge at t=0 from a full battery instead of what it did: if it had
    # flown, its recorded outcomes no longer match; otherwise pick another row that flew
    flew = df.index[(df.location != df.next_location)]
    row = int(flew[0])
    df.loc[row, "action"] = 0
    path = tmp_path / "tampered_action.csv"
    df.to_csv(path, index=False)
    report = replay_plan(inst, read_plan(path, inst))
    assert not report.ok
    t, i = int(df.t[row]), int(df.aircraft[row])
    assert any(d.startswith(f"t={t} aircraft={i} next_location") for d in report.disagreements)


def _rewrite(plan_path, tmp_path, fn):
    df = pd.read_csv(plan_path)
    df = fn(df)
    path = tmp_path / "bad.csv"
    df.to_csv(path, index=False)
    return path


@pytest.mark.parametrize(
    "fn, match",
    [
        (lambda d: d.drop(columns="profit"), r"column 'profit': missing"),
        (lambda d: d.assign(passengers=d.passengers.astype(float) + 0.5),
         r"column 'passengers'.*not an integer"),
        (lambda d: d.assign(revenue="abc"), r"column 'revenue'.*not a finite number"),
        (lambda d: d.iloc[:-1], r"column 't'.*expected T\*N"),
        (lambda d: pd.concat([d, d.iloc[[0]]]), r"column 't'.*repeats"),
        (lambda d: d.assign(action=d.action.where(d.index != 3, 9)), r"column 'action'.*0\.\.4"),
        (lambda d: d.assign(t=d.t + 1), r"column 't'.*0\.\.5"),
        (lambda d: d.assign(location=d.location.where(d.index != 0, 0)),
         r"column 'location'.*1\.\.4"),
    ],
)
def test_bad_plan_files_give_clear_errors(inst, plan_path, tmp_path, fn, match):
    path = _rewrite(plan_path, tmp_path, fn)
    with pytest.raises(PlanError, match=match) as err:
        read_plan(path, inst)
    assert str(path) in str(err.value)


def test_missing_and_empty_files(tmp_path, inst):
    with pytest.raises(PlanError, match="not found"):
        read_plan(tmp_path / "nope.csv", inst)
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(PlanError, match="empty"):
        read_plan(empty, inst)


def test_read_plan_without_instance(plan_path, inst):
    df = read_plan(plan_path)
    assert len(df) == inst.T * inst.N


def test_default_placement_spreads_and_respects_pads():
    inst = synthetic_instance(3, 5, seed=0)  # 3 pads each
    assert default_placement(inst).tolist() == [1, 1, 2, 2, 3]
    tight = synthetic_instance(4, 7, seed=1, pads=2)
    p = default_placement(tight)
    assert p.tolist() == [1, 1, 2, 2, 3, 3, 4]
    assert np.all(np.diff(p) >= 0)


# --------------------------------------------------------------------------- CLI


@pytest.fixture
def instance_path(tmp_path, inst):
    path = tmp_path / "inst.json"
    inst.to_json(path)
    return path


def test_cli_baseline_then_replay(instance_path, tmp_path, capsys):
    out = tmp_path / "greedy.csv"
    assert main(["baseline", "greedy", str(instance_path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "greedy: profit $" in printed
    assert main(["replay", str(instance_path), str(out)]) == 0
    printed = capsys.readouterr().out
    assert "OK" in printed and "replayed profit: $" in printed
    # random with a placement taken from another plan
    out2 = tmp_path / "random.csv"
    assert main(["baseline", "random", str(instance_path), "--out", str(out2),
                 "--placement", str(out), "--seed", "3"]) == 0
    capsys.readouterr()
    assert np.array_equal(read_placement(out2, synthetic_instance(4, 7, seed=3)),
                          read_placement(out, synthetic_instance(4, 7, seed=3)))


def test_cli_replay_reports_disagreement_and_bad_file(instance_path, plan_path, tmp_path, capsys):
    df = pd.read_csv(plan_path)
    df.loc[5, "profit"] += 1.0
    bad = tmp_path / "tampered.csv"
    df.to_csv(bad, index=False)
    assert main(["replay", str(instance_path), str(bad)]) == 1
    assert "DISAGREES" in capsys.readouterr().out
    broken = tmp_path / "broken.csv"
    broken.write_text("t,aircraft\n0,0\n")
    assert main(["replay", str(instance_path), str(broken)]) == 2
    assert "column 'action': missing" in capsys.readouterr().err


def test_cli_entry_point_subprocess(instance_path, tmp_path):
    out = tmp_path / "g.csv"
    cmd = [sys.executable, "-m", "deepdispatch.cli"]
    r = subprocess.run(cmd + ["baseline", "greedy", str(instance_path), "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    r = subprocess.run(cmd + ["replay", str(instance_path), str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "OK" in r.stdout
