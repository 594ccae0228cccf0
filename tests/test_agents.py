"""DQN dispatchers: short runs learn, plans replay, seeds reproduce, limits are enforced."""

from __future__ import annotations

import json
import tempfile

import numpy as np
import pandas as pd
import pytest

from deepdispatch.agents.common import demo_episode, make_env
from deepdispatch.agents.profiles import resolve_hyper, with_overrides
from deepdispatch.agents.train import train
from deepdispatch.baselines import run_baseline
from deepdispatch.cli import main as cli_main
from deepdispatch.plans import read_plan, replay_plan
from deepdispatch.synthetic import synthetic_instance


@pytest.fixture(scope="module")
def tiny():
    return synthetic_instance(3, 3, seed=2)


PLACEMENT = np.array([1, 2, 3])


def _short(method: str, profile: str = "improved", **over):
    short = dict(episodes=150 if method == "ma_dqn" else 300, learning_starts=200,
                 eval_every_episodes=10, exploration_fraction=0.5)
    return with_overrides(resolve_hyper(None, method, profile), {**short, **over})


@pytest.fixture(scope="module")
def ma_run(tiny, tmp_path_factory):
    out = tmp_path_factory.mktemp("ma")
    return train(tiny, "ma_dqn", 0, out, _short("ma_dqn"), PLACEMENT, profile="improved"), out


def test_ma_dqn_beats_random_and_writes_its_files(tiny, ma_run):
    res, out = ma_run
    rand = np.mean([run_baseline(tiny, "random", PLACEMENT, seed=s).total_profit for s in range(5)])
    assert res.profit > rand
    assert {p.name for p in out.iterdir()} >= {"model.zip", "q_network.npz", "curve.csv",
                                               "hyperparameters.json", "plan.csv"}
    curve = pd.read_csv(out / "curve.csv")
    assert list(curve.columns) == ["episode", "timesteps", "episode_reward", "episode_profit",
                                   "exploration_rate"]
    assert len(curve) == 150 and curve["exploration_rate"].iloc[-1] == pytest.approx(0.02)
    hyper = json.loads((out / "hyperparameters.json").read_text())
    assert hyper["profile"] == "improved" and hyper["reward"] == "dollar"
    assert hyper["timesteps"] == 150 * tiny.T * tiny.N and hyper["train_seconds"] > 0


def test_ma_dqn_plan_replays_to_its_profit(tiny, ma_run):
    res, out = ma_run
    report = replay_plan(tiny, read_plan(out / "plan.csv", tiny))
    assert report.ok, report.summary()
    assert report.profit == pytest.approx(res.profit, abs=0.005)
    assert np.array_equal(report.trajectory.location[0], PLACEMENT)


def test_same_seed_same_plan(tiny, ma_run, tmp_path, monkeypatch):
    res, out = ma_run
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    again = train(tiny, "ma_dqn", 0, tmp_path / "run", _short("ma_dqn"), PLACEMENT)
    assert np.array_equal(again.trajectory.actions, res.trajectory.actions)
    assert (tmp_path / "run" / "plan.csv").read_text() == (out / "plan.csv").read_text()
    assert list(scratch.iterdir()) == []  # no SB3-<time> log folder left in the temp folder


def test_paper_profile_trains_with_the_paper_reward(tiny):
    res = train(tiny, "ma_dqn", 1, None, _short("ma_dqn", "paper", episodes=40), PLACEMENT,
                profile="paper")
    assert res.hyper["profile"] == "paper"
    assert res.hyper["reward"] == "paper" and res.hyper["learning_rate"] == 5e-4
    assert res.hyper["net_arch"] == [256]
    assert res.timesteps == 40 * tiny.T * tiny.N


def test_sa_dqn_short_run_beats_random(tmp_path):
    inst = synthetic_instance(2, 3, seed=3)
    placement = np.array([1, 1, 2])
    res = train(inst, "sa_dqn", 0, tmp_path, _short("sa_dqn", demo_search_evals=3000), placement)
    rand = np.mean([run_baseline(inst, "random", placement, seed=s).total_profit for s in range(5)])
    assert res.profit > rand
    assert replay_plan(inst, read_plan(tmp_path / "plan.csv", inst)).ok


def test_sa_dqn_refuses_large_action_spaces():
    inst = synthetic_instance(3, 7, seed=0)  # 4^7 = 16384 joint actions
    with pytest.raises(ValueError, match="sa_max_actions"):
        train(inst, "sa_dqn", 0, None, _short("sa_dqn"), sa_max_actions=5000)


def test_cli_train(tiny, tmp_path):
    path = tmp_path / "inst.json"
    tiny.to_json(path)
    rc = cli_main(["train", str(path), "--method", "ma_dqn", "--seed", "0", "--out",
                   str(tmp_path / "run"), "--timesteps", "900"])
    assert rc == 0
    assert replay_plan(tiny, read_plan(tmp_path / "run" / "plan.csv", tiny)).ok
    assert json.loads((tmp_path / "run" / "hyperparameters.json").read_text())["timesteps"] == 900


def test_aircraft_transitions_link_each_aircraft_to_its_own_next_decision(tiny):
    """transitions = aircraft: obs and next obs of a stored transition belong to the same
    aircraft, one step apart (n_steps = 1), with that aircraft's own reward of the step."""
    from deepdispatch.agents.dqn import DispatchDQN, MaskedDQNPolicy
    from deepdispatch.envs import SequentialDispatchEnv

    env = SequentialDispatchEnv(tiny, PLACEMENT, "dollar", obs_mask=True)
    model = DispatchDQN(MaskedDQNPolicy, env, learning_starts=10**6, gamma=1.0, seed=0,
                        aircraft_transitions=True, device="cpu")
    per_ep = tiny.T * tiny.N
    model.learn(total_timesteps=2 * per_ep)
    buf, core = model.replay_buffer, env.core
    assert buf.size() == 2 * per_ep
    obs, nxt = buf.observations[:buf.size(), 0], buf.next_observations[:buf.size(), 0]
    identity = slice(core.layout.identity, core.layout.identity + tiny.N)
    ids = obs[:, identity].argmax(axis=1)
    t = np.rint(obs[:, 0] * tiny.T)
    done = buf.dones[:buf.size(), 0] > 0.5
    assert done.sum() == 2 * tiny.N and np.all(t[done] == tiny.T - 1)
    live = ~done
    assert np.array_equal(nxt[live, identity].argmax(axis=1), ids[live])
    assert np.all(np.rint(nxt[live, 0] * tiny.T) == t[live] + 1)
    # episode 1 replayed: each stored reward is that aircraft's real profit of the step
    from deepdispatch.dynamics import simulate

    acts = np.zeros((tiny.T, tiny.N), dtype=np.int64)
    rew = np.zeros((tiny.T, tiny.N))
    sl = slice(0, per_ep)
    acts[t[sl].astype(int), ids[sl]] = buf.actions[sl, 0, 0]
    rew[t[sl].astype(int), ids[sl]] = buf.rewards[sl, 0]
    traj = simulate(tiny, PLACEMENT, acts)
    assert rew * tiny.capacity * tiny.l_max == pytest.approx(traj.profit, abs=1e-3)


def test_hyperparameters_name_the_library(ma_run):
    res, out = ma_run
    hyper = json.loads((out / "hyperparameters.json").read_text())
    assert hyper["library"].startswith("stable-baselines3 ") and ", torch " in hyper["library"]
    assert hyper["transitions"] == "aircraft"


def test_team_transitions_carry_the_fleet_reward_between_an_aircraft_s_decisions(tiny):
    """team_spirit = 1: aircraft i's reward of step t is the fleet's profit from
    its decision in t to its decision in t+1, divided by N; the same obs links as aircraft."""
    from deepdispatch.agents.dqn import DispatchDQN, MaskedDQNPolicy
    from deepdispatch.dynamics import simulate
    from deepdispatch.envs import SequentialDispatchEnv

    env = SequentialDispatchEnv(tiny, PLACEMENT, "dollar", obs_mask=True)
    model = DispatchDQN(MaskedDQNPolicy, env, learning_starts=10**6, gamma=1.0, seed=1,
                        aircraft_transitions=True, team_spirit=1.0, device="cpu")
    per_ep = tiny.T * tiny.N
    model.learn(total_timesteps=per_ep)
    buf, core = model.replay_buffer, env.core
    obs = buf.observations[:per_ep, 0]
    ids = obs[:, core.layout.identity:core.layout.identity + tiny.N].argmax(axis=1)
    t = np.rint(obs[:, 0] * tiny.T).astype(int)
    acts = np.zeros((tiny.T, tiny.N), dtype=np.int64)
    acts[t, ids] = buf.actions[:per_ep, 0, 0]
    P = simulate(tiny, PLACEMENT, acts).profit / (tiny.capacity * tiny.l_max)  # (T, N)
    want = np.zeros((tiny.T, tiny.N))
    for s in range(tiny.T):
        for i in range(tiny.N):
            nxt = P[s + 1, :i].sum() if s + 1 < tiny.T else 0.0
            want[s, i] = (P[s, i:].sum() + nxt) / tiny.N
    got = np.zeros((tiny.T, tiny.N))
    got[t, ids] = buf.rewards[:per_ep, 0]
    assert got == pytest.approx(want, abs=1e-6)


def test_dueling_masked_network_saves_and_loads(tiny, tmp_path):
    """dueling = true: a DuelingHead under the mask; masked actions stay at MASKED_Q and
    the saved model gives the same Q-values after loading."""
    import torch as th

    from deepdispatch.agents.dqn import DispatchDQN, MaskedDQNPolicy
    from deepdispatch.agents.networks import DuelingHead
    from deepdispatch.agents.numpy_q import MASKED_Q
    from deepdispatch.envs import SequentialDispatchEnv

    env = SequentialDispatchEnv(tiny, PLACEMENT, "dollar", obs_mask=True, obs_extra=True)
    model = DispatchDQN(MaskedDQNPolicy, env, learning_starts=10, gamma=1.0, seed=0, device="cpu",
                        policy_kwargs={"net_arch": [32], "masked": True, "dueling": True})
    model.learn(total_timesteps=200)
    assert isinstance(model.q_net.q_net, DuelingHead) \
        and isinstance(model.q_net_target.q_net, DuelingHead)
    obs, info = env.reset()
    x = th.as_tensor(obs[None, :])
    q = model.q_net(x).detach().numpy()[0]
    mask = info["action_mask"]
    assert np.all(q[mask == 0] == MASKED_Q) and np.all(q[mask == 1] > MASKED_Q / 2)
    model.save(tmp_path / "m.zip")
    back = DispatchDQN.load(tmp_path / "m.zip", device="cpu")
    assert np.allclose(back.q_net(x).detach().numpy()[0], q)


def test_a_saved_model_leaves_out_its_acting_caches(tiny, tmp_path):
    """The networks' numpy and torch copies built for acting are not written to model.zip
    (they are rebuilt from q_net when needed); the loaded model acts as the saved one."""
    import zipfile

    from deepdispatch.agents.dqn import DispatchDQN, MlpDQNPolicy
    from deepdispatch.envs import SequentialDispatchEnv

    env = SequentialDispatchEnv(tiny, PLACEMENT, "dollar")
    model = DispatchDQN(MlpDQNPolicy, env, learning_starts=10, seed=0, device="cpu",
                        policy_kwargs={"net_arch": [16]})
    model.learn(total_timesteps=50)
    obs, _ = env.reset()
    act, _ = model.predict(obs, deterministic=True)
    assert getattr(model, "_torch_q_act", None) is not None  # the cache acting filled
    model.save(tmp_path / "m.zip")
    with zipfile.ZipFile(tmp_path / "m.zip") as z:
        data = z.read("data").decode()
    assert not any(f'"{k}"' in data for k in ("_torch_q_act", "_torch_q", "_numpy_q"))
    back = DispatchDQN.load(tmp_path / "m.zip", device="cpu")
    assert back.predict(obs, deterministic=True)[0] == act


def test_team_spirit_schedule(tiny):
    """tau is 0 before team_spirit_start, then rises linearly to team_spirit."""
    from deepdispatch.agents.dqn import DispatchDQN, MaskedDQNPolicy
    from deepdispatch.envs import SequentialDispatchEnv

    env = SequentialDispatchEnv(tiny, PLACEMENT, "dollar", obs_mask=True)
    model = DispatchDQN(MaskedDQNPolicy, env, gamma=1.0, aircraft_transitions=True, device="cpu",
                        team_spirit=0.8, team_spirit_start=0.2, team_spirit_fraction=0.4)
    taus = []
    for done in (0.0, 0.2, 0.4, 0.6, 0.9):
        model._current_progress_remaining = 1.0 - done
        taus.append(model.current_team_spirit)
    assert taus == pytest.approx([0.0, 0.0, 0.4, 0.8, 0.8])
    with pytest.raises(ValueError, match="team_spirit_start"):
        DispatchDQN(MaskedDQNPolicy, env, team_spirit_start=1.5, device="cpu")


class _AlwaysRecharge:
    """A base policy that always takes action 0 (recharge)."""

    def __init__(self, n_actions: int):
        self.n = n_actions

    def act(self, obs) -> int:
        return 0


def test_rollout_improves_a_do_nothing_base_policy(tiny):
    from deepdispatch.agents.rollout import rollout_plan
    from deepdispatch.dynamics import simulate

    hyper = resolve_hyper(None, "ma_dqn")
    res = rollout_plan(_AlwaysRecharge(tiny.M + 1),
                       lambda: make_env(tiny, PLACEMENT, hyper), passes=2)
    # recharging full batteries costs nothing: the base plan earns exactly 0
    assert res.base_profit == 0.0
    assert res.profit > 0.0
    assert simulate(tiny, PLACEMENT, res.actions).total_profit \
        == pytest.approx(res.profit, abs=1e-6)
    assert res.actions.shape == (tiny.T, tiny.N) and len(res.decisions) == tiny.T * tiny.N
    again = rollout_plan(_AlwaysRecharge(tiny.M + 1),
                         lambda: make_env(tiny, PLACEMENT, hyper), passes=2)
    assert again.decisions == res.decisions


def test_rollout_of_a_trained_run_is_no_worse_than_its_greedy_plan(tiny, ma_run):
    from deepdispatch.agents.rollout import rollout_run
    from deepdispatch.dynamics import simulate

    res, out = ma_run
    ro = rollout_run(out, tiny, passes=2)
    assert ro.base_profit == pytest.approx(res.profit, abs=1e-6)
    assert ro.profit >= res.profit - 1e-9
    assert simulate(tiny, PLACEMENT, ro.actions).total_profit == pytest.approx(ro.profit, abs=1e-6)
    wide = rollout_run(out, tiny, passes=1, beam=3)
    assert wide.profit >= res.profit - 1e-9
    searched = rollout_run(out, tiny, passes=2, local_search_evals=5000)
    assert searched.rollout_profit == pytest.approx(ro.profit, abs=1e-9)
    assert searched.profit >= ro.profit - 1e-9 and 0 < searched.search_evals <= 5000
    assert searched.trajectory.total_profit == pytest.approx(searched.profit, abs=1e-6)
    assert ro.rollout_profit is None and ro.search_evals == 0
    kicked = rollout_run(out, tiny, passes=2, local_search_evals=searched.search_evals + 3000,
                         local_search_kick=2)
    assert kicked.profit >= searched.profit - 1e-6 \
        and kicked.search_evals == searched.search_evals + 3000
    assert kicked.trajectory.total_profit == pytest.approx(kicked.profit, abs=1e-6)
    with pytest.raises(ValueError, match="local_search_evals"):
        rollout_run(out, tiny, local_search_evals=-1)


def test_rollout_of_sa_dqn_run(tmp_path):
    from deepdispatch.agents.rollout import rollout_run

    inst = synthetic_instance(2, 2, seed=1)
    # short searches: the test is that a joint-action run can be rolled out, not how well
    res = train(inst, "sa_dqn", 0, tmp_path, _short("sa_dqn", episodes=100, demo_search_evals=2000),
                np.array([1, 2]))
    ro = rollout_run(tmp_path, inst, local_search_evals=2000)
    assert ro.profit >= res.profit - 1e-9 and ro.actions.shape == (inst.T, inst.N)


def test_rollout_run_checks_its_inputs(tiny, ma_run, tmp_path):
    from deepdispatch.agents.rollout import rollout_plan, rollout_run

    with pytest.raises(FileNotFoundError, match="q_network.npz"):
        rollout_run(tmp_path, tiny)
    _, out = ma_run
    other = synthetic_instance(3, 3, seed=5)
    with pytest.raises(ValueError, match="trained on"):
        rollout_run(out, other)
    with pytest.raises(ValueError, match="passes"):
        rollout_plan(None, lambda: None, passes=0)
    with pytest.raises(ValueError, match="beam"):
        rollout_plan(None, lambda: None, beam=0)


def test_cli_rollout(tiny, ma_run, tmp_path):
    res, out = ma_run
    inst_file = tmp_path / "tiny.json"
    tiny.to_json(inst_file)
    plan = tmp_path / "ro.csv"
    assert cli_main(["rollout", str(out), str(inst_file), "--out", str(plan), "--passes", "1"]) == 0
    report = replay_plan(tiny, read_plan(plan, tiny))
    assert report.ok and report.profit >= res.profit - 1e-6
    assert cli_main(["rollout", str(tmp_path), str(inst_file), "--out", str(plan)]) == 2


@pytest.mark.parametrize("masked,dueling,mask_features,arch", [
    (True, False, True, [32]), (True, True, True, [32, 16]), (True, False, False, [32]),
    (True, True, False, [16, 16]), (False, False, True, [32]),
])
def test_numpy_q_equals_the_torch_network_and_follows_its_updates(tiny, masked, dueling,
                                                                  mask_features, arch, tmp_path):
    import torch as th

    from deepdispatch.agents.dqn import DispatchDQN, MaskedDQNPolicy
    from deepdispatch.agents.numpy_q import NumpyQ
    from deepdispatch.envs import SequentialDispatchEnv

    env = SequentialDispatchEnv(tiny, PLACEMENT, "dollar", obs_mask=masked, obs_extra=True)
    model = DispatchDQN(MaskedDQNPolicy, env, learning_starts=10, gamma=1.0, seed=0, device="cpu",
                        policy_kwargs={"net_arch": arch, "masked": masked, "dueling": dueling,
                                       "mask_features": mask_features})
    fast = NumpyQ.from_network(model.q_net)
    expect_inputs = (env.observation_space.shape[0]
                     - (tiny.M + 1 if masked and not mask_features else 0))
    assert fast.n_inputs == expect_inputs
    obs, _ = env.reset()
    batch = [obs]
    for a in (1, 2, 0, 3):
        batch.append(env.step(a)[0])

    def check():
        with th.no_grad():
            want = model.q_net(th.as_tensor(np.stack(batch))).numpy()
        got = np.stack([fast(o) for o in batch])
        assert got == pytest.approx(want, rel=1e-5, abs=1e-5)
        assert [fast.act(o) for o in batch] == list(want.argmax(axis=1))

    check()
    model.learn(total_timesteps=300)  # optimiser steps update the parameters in place
    check()
    model.q_net.load_state_dict({k: v * 0.5 for k, v in model.q_net.state_dict().items()})
    check()
    fast.save(tmp_path / "q.npz")  # the file a run acts with: the same Q-values bit for bit
    back = NumpyQ.load(tmp_path / "q.npz")
    assert (back.n, back.masked, back.dueling, back.n_inputs) \
        == (fast.n, fast.masked, fast.dueling, fast.n_inputs)
    assert all(np.array_equal(back(o), fast(o)) for o in batch)


@pytest.mark.parametrize("method", ["ma_dqn", "sa_dqn"])
def test_greedy_episode_profit_is_the_replayed_plan_s(tiny, ma_run, method):
    """The greedy evaluation's profit, summed from the episode's own transitions, is the
    replay's (:func:`simulate`) to the last bit, for the env of either method."""
    from deepdispatch.agents.common import greedy_episode
    from deepdispatch.agents.numpy_q import NumpyQ
    from deepdispatch.dynamics import simulate

    hyper = _short(method)
    env = make_env(tiny, PLACEMENT, hyper)
    rng = np.random.default_rng(5)
    n_in, n_out = env.observation_space.shape[0], env.action_space.n
    for _ in range(5):
        q = NumpyQ([rng.normal(size=(16, n_in)).astype(np.float32),
                    rng.normal(size=(n_out, 16)).astype(np.float32)],
                   [rng.normal(size=16).astype(np.float32),
                    rng.normal(size=n_out).astype(np.float32)],
                   n=n_out, masked=hyper.masking, dueling=False)
        actions, profit = greedy_episode(q, env)
        assert profit == simulate(tiny, PLACEMENT, actions).total_profit
    trained = NumpyQ.load(ma_run[1] / "q_network.npz")
    actions, profit = greedy_episode(trained, make_env(tiny, PLACEMENT, _short("ma_dqn")))
    assert np.array_equal(actions, ma_run[0].trajectory.actions) and profit == ma_run[0].profit


def test_greedy_evaluation_does_not_change_training(tiny, tmp_path):
    """Evaluating more often only lets keep_best choose among more networks: the
    training curve is the same and the kept plan is at least as good."""
    rare = train(tiny, "ma_dqn", 0, tmp_path / "rare", _short("ma_dqn", eval_every_episodes=25),
                 PLACEMENT)
    often = train(tiny, "ma_dqn", 0, tmp_path / "often", _short("ma_dqn", eval_every_episodes=1),
                  PLACEMENT)
    assert pd.read_csv(tmp_path / "rare/curve.csv") \
        .equals(pd.read_csv(tmp_path / "often/curve.csv"))
    assert often.profit >= rare.profit - 1e-9


def test_a_keep_best_run_also_writes_the_final_network_s_plan(tiny, tmp_path):
    """With keep_best, final_plan.csv is the plan the same run gives without keep-best (the
    study's recipe reports the final network): the same actions, replaying to the profit
    recorded as final_profit, which is the last greedy evaluation's."""
    paper = dict(keep_best=False, eval_every_episodes=1)
    final = train(tiny, "ma_dqn", 0, tmp_path / "final", _short("ma_dqn", "paper", **paper),
                  PLACEMENT, profile="paper")
    kept = train(tiny, "ma_dqn", 0, tmp_path / "kept",
                 _short("ma_dqn", "paper", **{**paper, "keep_best": True}), PLACEMENT,
                 profile="paper")
    assert not (tmp_path / "final/final_plan.csv").exists()
    assert final.hyper["final_profit"] == final.hyper["profit"]
    a = pd.read_csv(tmp_path / "final/plan.csv")
    b = pd.read_csv(tmp_path / "kept/final_plan.csv")
    assert a.equals(b)
    report = replay_plan(tiny, read_plan(tmp_path / "kept/final_plan.csv", tiny))
    assert report.ok
    assert report.profit == pytest.approx(kept.hyper["final_profit"], abs=1e-6)
    assert kept.hyper["final_profit"] == pytest.approx(final.profit, abs=1e-6)
    evals = pd.read_csv(tmp_path / "kept/evaluations.csv")
    assert evals["value"].iloc[-1] == pytest.approx(kept.hyper["final_profit"], abs=1e-6)
    # the kept plan is the best evaluated, at least the final one
    assert kept.profit == pytest.approx(evals["value"].max(), abs=1e-6)
    assert kept.profit >= kept.hyper["final_profit"] - 1e-9


def test_early_stop_is_the_full_run_cut_short(tiny, tmp_path):
    """A stopped run is the full run's first episodes, step for step, and keeps the best
    plan the full run had evaluated by the stop; it stops where the rule says, read off
    the full run's evaluations (what benchmarks/bench_early_stop.py relies on)."""
    start, patience = 0.3, 8
    full = train(tiny, "ma_dqn", 0, tmp_path / "full", _short("ma_dqn", eval_every_episodes=1),
                 PLACEMENT)
    cut = train(tiny, "ma_dqn", 0, tmp_path / "cut",
                _short("ma_dqn", eval_every_episodes=1, early_stop_patience=patience,
                       early_stop_start=start), PLACEMENT)
    stopped = cut.hyper["early_stopped_at"]
    assert stopped is not None and stopped < full.timesteps == cut.timesteps
    assert cut.hyper["timesteps_trained"] == stopped
    # (SB3 collects in blocks of train_freq, so a full run can end a few steps past its total)
    assert full.hyper["early_stopped_at"] is None \
        and full.hyper["timesteps_trained"] >= full.timesteps
    full_curve, cut_curve = (pd.read_csv(tmp_path / "full/curve.csv"),
                             pd.read_csv(tmp_path / "cut/curve.csv"))
    assert cut_curve.equals(full_curve.iloc[: len(cut_curve)])
    assert cut_curve["timesteps"].iloc[-1] == stopped
    # the rule on the full run's evaluations: the first one past start after `patience`
    # evaluations without a better plan
    best, since, expected = -np.inf, 0, None
    for _, steps, value, *_ in full.evaluations:
        best, since = (value, 0) if value > best + 1e-9 else (best, since + 1)
        if steps >= start * full.timesteps and since >= patience:
            expected = (steps, best)
            break
    assert expected is not None and stopped == expected[0]
    assert cut.profit == pytest.approx(expected[1], abs=1e-6)
    assert cut.profit <= full.profit + 1e-9
    assert replay_plan(tiny, read_plan(tmp_path / "cut/plan.csv", tiny)).profit \
        == pytest.approx(cut.profit, abs=0.01)


def test_early_stop_needs_keep_best():
    with pytest.raises(ValueError, match="early_stop_patience = 5 needs keep_best"):
        _short("ma_dqn", keep_best=False, early_stop_patience=5)


def test_demo_episode_replays_a_plan_as_env_decisions(tiny):
    """A plan (here the local search's from a do-nothing plan) becomes the env's episode:
    the applied codes, every aircraft's T decisions, the plan's profit to the cent."""
    from deepdispatch.dynamics import simulate
    from deepdispatch.localsearch import improve_plan

    plan = improve_plan(tiny, PLACEMENT, np.tile(PLACEMENT, (tiny.T, 1))).actions
    hyper = resolve_hyper(None, "ma_dqn")
    episode, term, profit = demo_episode(tiny, PLACEMENT, plan, hyper)
    traj = simulate(tiny, PLACEMENT, plan)
    assert profit == pytest.approx(traj.total_profit, abs=1e-6) and profit > 0
    assert sorted(episode) == list(range(tiny.N)) \
        and all(len(v) == tiny.T for v in episode.values())
    codes = np.array([[episode[i][t][1] for i in range(tiny.N)] for t in range(tiny.T)])
    assert simulate(tiny, PLACEMENT, codes).total_profit == pytest.approx(profit, abs=1e-6)
    assert term.shape == episode[0][0][0].shape


def test_search_guided_demonstrations_run_and_reproduce(tiny, tmp_path):
    """With demo searches, training records them, adds the demonstration to the buffer and
    stays deterministic under a seed; the same for SA-DQN (decision transitions)."""
    over = dict(demo_search_evals=2000, demo_searches=2, demo_start=0.4, demo_every=3, demo_kick=2)
    a = train(tiny, "ma_dqn", 0, tmp_path / "a", _short("ma_dqn", **over), PLACEMENT)
    b = train(tiny, "ma_dqn", 0, None, _short("ma_dqn", **over), PLACEMENT)
    assert np.array_equal(a.trajectory.actions, b.trajectory.actions)
    hyper = json.loads((tmp_path / "a" / "hyperparameters.json").read_text())
    assert hyper["demo_searches_run"] == 2 and hyper["demo_episodes_added"] > 0
    assert hyper["demo_profit"] is not None and hyper["search_seconds"] > 0
    inst = synthetic_instance(2, 2, seed=1)
    sa = train(inst, "sa_dqn", 0, tmp_path / "sa", _short("sa_dqn", demo_rollout=1, **over),
               np.array([1, 2]))
    sa_hyper = json.loads((tmp_path / "sa" / "hyperparameters.json").read_text())
    assert sa_hyper["demo_searches_run"] == 2 and sa_hyper["demo_episodes_added"] > 0
    assert sa_hyper["demo_profit"] is not None and sa.profit > 0


def test_demo_decisions_of_the_joint_env(tiny):
    """For SA-DQN a plan becomes T joint decisions, in order, ending in done."""
    from deepdispatch.dynamics import simulate
    from deepdispatch.envs.joint import decode_joint_action
    from deepdispatch.localsearch import improve_plan

    plan = improve_plan(tiny, PLACEMENT, np.tile(PLACEMENT, (tiny.T, 1))).actions
    steps, term, profit = demo_episode(tiny, PLACEMENT, plan, resolve_hyper(None, "sa_dqn"), False)
    assert len(steps) == tiny.T and [d[4] for d in steps] == [False] * (tiny.T - 1) + [True]
    assert profit == pytest.approx(simulate(tiny, PLACEMENT, plan).total_profit, abs=1e-6)
    codes = np.array([decode_joint_action(d[1], tiny.M, tiny.N) for d in steps])
    assert simulate(tiny, PLACEMENT, codes).total_profit == pytest.approx(profit, abs=1e-6)
    assert np.array_equal(steps[-1][3], term)


@pytest.mark.parametrize("scale", [1e-3, 1e3])  # clipping inactive / active
def test_clip_grad_norm_equals_torch_bit_for_bit(scale):
    import torch as th

    from deepdispatch.agents.dqn import _clip_grad_norm

    gen = th.Generator().manual_seed(0)
    shapes = [(256, 40), (256,), (6, 256), (6,)]
    mine = [th.nn.Parameter(th.zeros(s)) for s in shapes]
    ref = [th.nn.Parameter(th.zeros(s)) for s in shapes]
    for a, b in zip(mine, ref, strict=True):
        g = th.randn(a.shape, generator=gen) * scale
        a.grad, b.grad = g.clone(), g.clone()
    ref.append(th.nn.Parameter(th.zeros(3)))  # a parameter without a gradient is skipped
    mine.append(th.nn.Parameter(th.zeros(3)))
    _clip_grad_norm(mine, 10.0)
    th.nn.utils.clip_grad_norm_(ref, 10.0)
    for a, b in zip(mine, ref, strict=True):
        assert (a.grad is None) == (b.grad is None)
        if a.grad is not None:
            assert th.equal(a.grad, b.grad)
    if scale > 1:
        total = th.linalg.vector_norm(th.cat([p.grad.ravel() for p in mine if p.grad is not None]))
        assert abs(float(total) - 10.0) < 1e-3  # it did clip


def test_mode_free_policy_only_flips_flags(tiny):
    import torch as th

    from deepdispatch.agents.dqn import DispatchDQN, MaskedDQNPolicy
    from deepdispatch.plans import default_placement

    hyper = resolve_hyper(None, "ma_dqn")
    env = make_env(tiny, default_placement(tiny), hyper)
    model = DispatchDQN(MaskedDQNPolicy, env, learning_starts=10, seed=0, device="cpu")
    model.policy.set_training_mode(False)
    assert not model.policy.training and not model.q_net.training
    model.policy.set_training_mode(True)
    assert model.policy.training and model.q_net.training and model.q_net_target.training
    # a network with dropout gets SB3's full switch, down to every module
    model.q_net.q_net.append(th.nn.Dropout(0.5))
    del model.policy._mode_free
    model.policy.set_training_mode(False)
    assert not any(m.training for m in model.q_net.modules())


@pytest.mark.parametrize("masking", [False, True])
def test_predict_acts_as_sb3_s_dqn(tiny, masking):
    """DispatchDQN.predict of an unmasked policy (the study's recipe) and the greedy
    actions of a masked one are SB3's DQN.predict: the same random draws, the same actions,
    on single and batched observations, while the network changes; the recipe's policy
    (MlpDQNPolicy) only flips its mode flags."""
    from stable_baselines3 import DQN

    from deepdispatch.agents.dqn import DispatchDQN, MaskedDQNPolicy, MlpDQNPolicy

    env = make_env(tiny, PLACEMENT, with_overrides(resolve_hyper(None, "ma_dqn", "paper"),
                                                   {"masking": masking}))
    policy = MaskedDQNPolicy if masking else MlpDQNPolicy
    model = DispatchDQN(policy, env, learning_starts=50, seed=0, device="cpu",
                        policy_kwargs={"net_arch": [32]})
    rng = np.random.default_rng(0)
    obs = [env.reset(seed=0)[0]]
    while len(obs) < 40:
        o, _, done, _, _ = env.step(int(rng.choice(np.flatnonzero(env.core.mask(env.core.i)))))
        obs.append(env.reset()[0] if done else o)
    batch = np.stack(obs)
    for timesteps in (0, 300):
        model.learn(total_timesteps=timesteps) if timesteps else None
        for eps in (0.0, 0.5):
            model.exploration_rate = eps
            for o in (batch, batch[3], batch[:1]):
                for deterministic in ((True,) if masking else (False, True)):
                    np.random.seed(11)
                    model.action_space.seed(5)
                    got, _ = model.predict(o, deterministic=deterministic)
                    np.random.seed(11)
                    model.action_space.seed(5)
                    want, _ = DQN.predict(model, o, deterministic=deterministic)
                    assert got.shape == want.shape and got.dtype == want.dtype
                    assert np.array_equal(got, want)
    model.policy.set_training_mode(True)
    assert model.policy.training and model.q_net.training and model.q_net_target.training
    model.policy.set_training_mode(False)
    assert not model.policy.training and not model.q_net.training \
        and not model.q_net_target.training


def test_lean_sampler_draws_the_replay_buffer_s_minibatches(tiny):
    """DispatchDQN's sampler for a plain ReplayBuffer gives SB3's own minibatches: the same
    rows under the same numpy seed, the same values and dtypes."""
    import torch as th

    from deepdispatch.agents.dqn import DispatchDQN, MaskedDQNPolicy

    env = make_env(tiny, PLACEMENT, resolve_hyper(None, "ma_dqn"))
    model = DispatchDQN(MaskedDQNPolicy, env, learning_starts=10**6, seed=0, device="cpu",
                        double_q=True)
    model.learn(total_timesteps=200)
    sample = model._sampler()
    for n in (1, 7, 64):
        np.random.seed(n)
        want = model.replay_buffer.sample(n)
        np.random.seed(n)
        got = sample(n)
        for a, b in zip(want[:5], got[:5], strict=True):
            assert a.dtype == b.dtype and a.shape == b.shape and th.equal(a, b)
        assert got.discounts is None
    nstep = DispatchDQN(MaskedDQNPolicy, env, learning_starts=10**6, seed=0, device="cpu",
                        n_steps=3)
    nstep.learn(total_timesteps=50)
    np.random.seed(3)
    want = nstep.replay_buffer.sample(5)
    np.random.seed(3)
    assert th.equal(nstep._sampler()(5).rewards, want.rewards)  # other buffers: SB3's sample


@pytest.mark.parametrize("masked,dueling,mask_features,arch", [
    (True, False, True, [32]), (True, True, True, [32, 16]), (True, False, False, [32]),
    (True, True, False, [16, 16]), (False, False, True, [32]),
])
def test_torch_q_is_the_network_s_forward_bit_for_bit(tiny, masked, dueling, mask_features, arch):
    """TorchQ (the gradient step's forward pass) gives the modules' Q-values and gradients
    exactly, and follows in-place parameter updates."""
    import torch as th

    from deepdispatch.agents.dqn import DispatchDQN, MaskedDQNPolicy
    from deepdispatch.agents.networks import TorchQ

    env = make_env(tiny, PLACEMENT,
                   with_overrides(resolve_hyper(None, "ma_dqn"), {"masking": masked}))
    model = DispatchDQN(MaskedDQNPolicy, env, learning_starts=10, gamma=1.0, seed=0, device="cpu",
                        policy_kwargs={"net_arch": arch, "masked": masked, "dueling": dueling,
                                       "mask_features": mask_features})
    model.learn(total_timesteps=300)
    fast = TorchQ.of(model.q_net)
    assert isinstance(fast, TorchQ)
    obs = th.as_tensor(np.stack([env.reset()[0], *(env.step(a)[0] for a in (1, 2, 0))]))
    for _ in range(2):
        want = model.q_net(obs)
        got = fast(obs)
        assert th.equal(want, got)
        grads = []
        for out in (want, got):
            model.q_net.zero_grad()
            out.clamp(-1e3, 1e3).sum().backward()
            grads.append([p.grad.clone() for p in model.q_net.parameters()])
        assert all(th.equal(a, b) for a, b in zip(*grads, strict=True))
        with th.no_grad():  # in-place updates, as the optimiser and load_state_dict make them
            for p in model.q_net.parameters():
                p.mul_(0.5)
    # a network it does not cover is used as it is
    (model.q_net.q_net.trunk if dueling else model.q_net.q_net).append(th.nn.Tanh())
    assert TorchQ.of(model.q_net) is model.q_net


@pytest.mark.parametrize("double_q", [False, True])
def test_gradient_steps_equal_sb3_s_dqn_update(tiny, double_q):
    """DispatchDQN.train is SB3's DQN.train (plain target) or its double-DQN form: the same
    minibatches and arithmetic, so the same parameters bit for bit after many steps."""
    import torch as th
    from stable_baselines3 import DQN

    from deepdispatch.agents.dqn import DispatchDQN, MaskedDQNPolicy

    env = make_env(tiny, PLACEMENT, resolve_hyper(None, "ma_dqn"))
    model = DispatchDQN(MaskedDQNPolicy, env, learning_starts=10**6, seed=0, device="cpu",
                        double_q=double_q, policy_kwargs={"net_arch": [32]})
    model.learn(total_timesteps=400)  # fills the buffer, no update yet
    start = {k: v.clone() for k, v in model.policy.state_dict().items()}

    def run(update) -> list:
        model.policy.load_state_dict(start)
        model.policy.optimizer = model.policy.optimizer_class(
            model.q_net.parameters(), lr=1e-3, **model.policy.optimizer_kwargs)
        np.random.seed(7)
        update(model, gradient_steps=50, batch_size=16)
        return [p.detach().clone() for p in model.q_net.parameters()]

    mine = run(DispatchDQN.train)
    if double_q:  # the double-DQN target written out with the modules themselves
        def reference(self, gradient_steps, batch_size):
            self._update_learning_rate(self.policy.optimizer)
            for _ in range(gradient_steps):
                data = self.replay_buffer.sample(batch_size)
                with th.no_grad():
                    best = self.q_net(data.next_observations).argmax(dim=1, keepdim=True)
                    next_q = th.gather(self.q_net_target(data.next_observations), 1, best)
                    target = data.rewards + (1 - data.dones) * self.gamma * next_q
                current = th.gather(self.q_net(data.observations), 1, data.actions.long())
                loss = th.nn.functional.smooth_l1_loss(current, target)
                self.policy.optimizer.zero_grad()
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
    else:
        reference = DQN.train
    theirs = run(reference)
    assert any(not th.equal(a, start[k]) for a, k in zip(
        mine, [f"q_net.{n}" for n, _ in model.q_net.named_parameters()], strict=True))
    assert all(th.equal(a, b) for a, b in zip(mine, theirs, strict=True))


def test_trained_policy_acts_without_torch_as_the_saved_network(tiny, ma_run, tmp_path):
    """load_trained_policy reads the run's q_network.npz: the Q-values of the saved
    model's network, in a process that never imports torch; a file of another network
    or no network file is refused, naming it."""
    import subprocess
    import sys

    import torch as th

    from deepdispatch.agents.common import load_trained_policy, load_trained_run
    from deepdispatch.agents.dqn import DispatchDQN, MaskedDQNPolicy
    from deepdispatch.agents.numpy_q import Q_FILE, NumpyQ

    _, out = ma_run
    q_net, hyper, _, placement = load_trained_run(out, tiny)
    q, hyper2, _, placement2 = load_trained_policy(out, tiny, method="ma_dqn")
    assert hyper2 == hyper and np.array_equal(placement2, placement)
    env = make_env(tiny, placement, hyper)
    obs, _ = env.reset()
    with th.no_grad():
        want = q_net(th.as_tensor(obs[None, :])).numpy()[0]
    assert q(obs) == pytest.approx(want, rel=1e-5, abs=1e-5)
    inst_file = tmp_path / "tiny.json"
    tiny.to_json(inst_file)
    code = ("import sys; from deepdispatch.instance import load_instance; "
            "from deepdispatch.agents.rollout import rollout_run; "
            f"r = rollout_run({str(out)!r}, load_instance({str(inst_file)!r})); "
            "assert 'torch' not in sys.modules and 'stable_baselines3' not in sys.modules; "
            "print(r.profit)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    wrong = tmp_path / "wrong"
    wrong.mkdir()
    (wrong / "hyperparameters.json").write_text((out / "hyperparameters.json").read_text())
    # 5 actions, not 4
    other_env = make_env(synthetic_instance(4, 3, seed=5), np.array([1, 2, 3]), hyper)
    small = DispatchDQN(MaskedDQNPolicy, other_env, seed=0, device="cpu",
                        policy_kwargs={"net_arch": [8]})
    NumpyQ.from_network(small.q_net).save(wrong / Q_FILE)
    with pytest.raises(ValueError, match="q_network.npz.*inputs"):
        load_trained_policy(wrong, tiny)
    (wrong / Q_FILE).write_bytes(b"not a network")
    with pytest.raises(ValueError, match="not a Q-network file"):
        load_trained_policy(wrong, tiny)
    (wrong / Q_FILE).unlink()
    with pytest.raises(FileNotFoundError, match=Q_FILE):
        load_trained_policy(wrong, tiny)


@pytest.mark.filterwarnings("ignore:.*n_steps=.*is ignored")  # SB3's full load of the SA model
def test_loaded_q_network_is_the_saved_model_s_online_network(tiny, ma_run, tmp_path):
    """load_q_network gives the saved model's online network (same class, same outputs),
    in evaluation mode, for the MA run and a dueling SA run."""
    import torch as th

    from deepdispatch.agents.common import load_q_network
    from deepdispatch.agents.dqn import DispatchDQN

    sa = tmp_path / "sa"
    train(tiny, "sa_dqn", 0, sa, _short("sa_dqn", episodes=30, demo_search_evals=1000), PLACEMENT)
    for run in (ma_run[1], sa):
        full = DispatchDQN.load(run / "model.zip", device="cpu").q_net
        q = load_q_network(run / "model.zip")
        assert type(q) is type(full) and not q.training
        obs = th.rand(16, full.observation_space.shape[0])
        obs[:, -int(full.action_space.n):] = (obs[:, -int(full.action_space.n):] > 0.3).float()
        with th.no_grad():
            assert th.equal(q(obs), full(obs))
