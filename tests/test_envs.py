"""The environments: API conformance, Table 1 decoding, masks, rewards, dollar info."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test

from deepdispatch.dynamics import paper_reward, simulate
from deepdispatch.envs import (
    JointDispatchEnv,
    MultiDispatchEnv,
    SequentialDispatchEnv,
    decode_joint_action,
    encode_joint_action,
)
from deepdispatch.envs.common import outcome_reward, reward_scales
from deepdispatch.envs.joint import joint_action_table
from deepdispatch.plans import default_placement
from deepdispatch.synthetic import synthetic_instance, synthetic_instance_dict

PLACEMENT = np.array([1, 1, 2, 2, 3])


@pytest.fixture(scope="module")
def inst():
    return synthetic_instance(3, 5, seed=1)


def _quiet(fn, *a, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*a, **kw)


@pytest.mark.parametrize("flags", [{}, {"obs_mask": True, "obs_extra": True}])
def test_check_env_sequential(inst, flags):
    _quiet(check_env, SequentialDispatchEnv(inst, PLACEMENT, **flags), skip_render_check=True)


@pytest.mark.parametrize("obs_mask", [False, True])
def test_check_env_joint(inst, obs_mask):
    _quiet(check_env, JointDispatchEnv(inst, PLACEMENT, obs_mask=obs_mask), skip_render_check=True)


@pytest.mark.parametrize("flags", [{}, {"obs_mask": True, "obs_extra": True}])
def test_pettingzoo_api(inst, flags):
    _quiet(api_test, MultiDispatchEnv(inst, PLACEMENT, **flags), num_cycles=200)


@pytest.fixture
def instance_file(tmp_path):
    path = tmp_path / "M3_N5_TEST.json"
    path.write_text(json.dumps(synthetic_instance_dict(3, 5, seed=1)))
    return path


@pytest.mark.parametrize("env_id, kwargs", [
    ("deepdispatch/JointDispatch-v0", {}),
    ("deepdispatch/JointDispatch-v0", {"reward": "dollar", "obs_mask": True}),
    ("deepdispatch/SequentialDispatch-v0", {}),
    ("deepdispatch/SequentialDispatch-v0",
     {"reward": "dollar", "obs_mask": True, "obs_extra": True}),
])  # fmt: skip
def test_registered_ids_make_checked_environments_from_an_instance_file(instance_file, env_id,
                                                                        kwargs):
    import gymnasium as gym

    import deepdispatch.envs as E

    assert env_id in (E.JOINT_ENV_ID, E.SEQUENTIAL_ENV_ID)
    env = gym.make(env_id, instance=str(instance_file), **kwargs)
    _quiet(check_env, env.unwrapped, skip_render_check=True)
    inst = env.unwrapped.inst
    assert inst.source == str(instance_file)
    # no placement given: the deterministic fill, which the pipeline's CLI commands also use
    expected = default_placement(inst)
    assert expected.tolist() == [1, 1, 2, 2, 3]
    placement = (env.unwrapped.placement if env_id == E.JOINT_ENV_ID
                 else env.unwrapped.core.placement)
    assert np.array_equal(placement, expected)
    # an episode ends by itself: T steps (T * N decisions), no time limit wrapper needed
    _, info = env.reset(seed=0)
    n, done = 0, False
    while not done:
        _, _, terminated, truncated, info = env.step(int(np.flatnonzero(info["action_mask"])[0]))
        n, done = n + 1, terminated or truncated
    assert not truncated and n == inst.T * (1 if env_id == E.JOINT_ENV_ID else inst.N)


def test_environments_take_an_instance_a_path_or_its_dict_and_check_the_placement(inst,
                                                                                  instance_file):
    data = json.loads(instance_file.read_text())
    envs = [SequentialDispatchEnv(x) for x in (inst, instance_file, str(instance_file), data)]
    obs = [e.reset(seed=0)[0] for e in envs]
    assert all(np.array_equal(o, obs[0]) for o in obs)
    assert np.array_equal(MultiDispatchEnv(instance_file).core.placement, default_placement(inst))
    with pytest.raises(TypeError, match="instance must be an Instance, a path or a dict"):
        JointDispatchEnv(5)
    with pytest.raises(Exception, match="placement"):
        JointDispatchEnv(inst, [1, 1, 1, 1])  # four aircraft for N = 5


def test_table1_decoder_order():
    """Study Table 1 (M = 2, N = 2): a_1..a_9 = (0,0), (0,1), (0,2), (1,0), ..., (2,2)."""
    expected = [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2), (2, 0), (2, 1), (2, 2)]
    got = [tuple(decode_joint_action(i, 2, 2)) for i in range(9)]
    assert got == expected
    assert [tuple(r) for r in joint_action_table(2, 2)] == expected
    for i in range(9):
        assert encode_joint_action(decode_joint_action(i, 2, 2), 2) == i
    assert tuple(decode_joint_action(4**3 - 1, 3, 3)) == (3, 3, 3)
    with pytest.raises(ValueError):
        decode_joint_action(9, 2, 2)


def test_joint_env_refuses_large_action_space():
    big = synthetic_instance(5, 20, seed=0)
    with pytest.raises(ValueError, match="joint action space"):
        JointDispatchEnv(big, np.repeat(np.arange(1, 6), 4), max_actions=5000)


def _play_sequential(env, actions):
    env.reset(seed=0)
    profit, ret, comps = 0.0, 0.0, np.zeros(3)
    for t in range(actions.shape[0]):
        for i in range(actions.shape[1]):
            assert env.agent == i
            _, r, term, trunc, info = env.step(actions[t, i])
            profit += info["profit"]
            ret += r
            comps += [info["revenue"], info["operating_cost"], info["charging_cost"]]
    assert term and not trunc
    return profit, ret, comps


def _play_joint(env, actions):
    env.reset(seed=0)
    profit, ret = 0.0, 0.0
    for t in range(actions.shape[0]):
        _, r, term, _, info = env.step(encode_joint_action(actions[t], env.inst.M))
        profit += info["profit"]
        ret += r
    assert term
    return profit, ret


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("reward", ["paper", "dollar"])
def test_multi_and_joint_envs_give_the_dynamics_profit(inst, seed, reward):
    """Same joint actions -> same profit in the MA env, the joint env and simulate()."""
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, inst.M + 1, size=(inst.T, inst.N))
    traj = simulate(inst, PLACEMENT, actions)
    seq = SequentialDispatchEnv(inst, PLACEMENT, reward, obs_mask=True, obs_extra=True)
    p_seq, r_seq, comps = _play_sequential(seq, actions)
    p_joint, r_joint = _play_joint(JointDispatchEnv(inst, PLACEMENT, reward), actions)
    assert p_seq == pytest.approx(traj.total_profit, abs=1e-6)
    assert p_joint == pytest.approx(traj.total_profit, abs=1e-6)
    assert np.array_equal(seq.joint_actions(), actions)
    # dollar components sum to the trajectory's
    rev = traj.stacked("revenue").sum()
    op = traj.stacked("operating_cost").sum()
    ch = traj.stacked("charging_cost").sum()
    assert comps == pytest.approx([rev, op, ch], abs=1e-6)
    # the return is the real return under the chosen reward
    scales = reward_scales(inst, reward)
    real = sum(outcome_reward(o, scales).sum() for o in traj.outcomes)
    assert r_seq == pytest.approx(real, abs=1e-9)
    assert r_joint == pytest.approx(real, abs=1e-9)
    if reward == "paper":
        paper = sum(paper_reward(inst, o, t).sum() for t, o in enumerate(traj.outcomes))
        assert real == pytest.approx(paper, abs=1e-9)
    else:
        assert real == pytest.approx(traj.total_profit / scales[0], abs=1e-9)


def test_aec_env_rewards_are_the_real_per_aircraft_rewards(inst):
    rng = np.random.default_rng(3)
    actions = rng.integers(0, inst.M + 1, size=(inst.T, inst.N))
    traj = simulate(inst, PLACEMENT, actions)
    env = MultiDispatchEnv(inst, PLACEMENT, "dollar")
    env.reset(seed=0)
    total = {a: 0.0 for a in env.possible_agents}
    for t in range(inst.T):
        for i in range(inst.N):
            assert env.agent_selection == f"aircraft_{i}"
            env.step(int(actions[t, i]))
            for a in env.agents:
                total[a] += env.rewards[a]
    scale = reward_scales(inst, "dollar")[0]
    per_aircraft = traj.profit.sum(axis=0) / scale
    assert [total[f"aircraft_{i}"] for i in range(inst.N)] == pytest.approx(per_aircraft, abs=1e-9)
    assert all(env.terminations.values())


def test_observation_shows_provisional_state(inst):
    """Aircraft 1 sees aircraft 0's flight applied: location, battery, remaining demand."""
    env = SequentialDispatchEnv(inst, PLACEMENT, "paper")
    obs0, _ = env.reset()
    core = env.core
    j, k = 1, next(k for k in range(2, inst.M + 1) if inst.feasible[1, k])
    obs1, *_ = env.step(k)  # aircraft 0 at vertiport 1 flies to k
    N, M = inst.N, inst.M
    layout = core.layout
    assert obs1[layout.identity + 1] == 1.0 and obs0[layout.identity] == 1.0  # identity
    assert obs1[layout.location + 0 * M + (k - 1)] == 1.0 and obs1[layout.location + 0] == 0.0
    assert obs1[layout.battery] == pytest.approx(1 - inst.energy_kwh[j, k] / inst.battery_kwh,
                                                 rel=1e-6)
    r = list(zip(core.arrays.routes_j, core.arrays.routes_k, strict=True)).index((j, k))
    d = inst.demand[0, j, k]
    assert obs1[layout.demand + r] * core.arrays.d_scale == pytest.approx(max(d - inst.capacity, 0))
    assert obs0[layout.demand + r] * core.arrays.d_scale == pytest.approx(d)
    assert obs1.shape == (core.n_obs,) and N == 5


def _reference_observation(core, i, mask):
    """Aircraft i's observation, entry by entry from the table of the envs' module
    docstring, in plain Python arithmetic."""
    inst, arrays = core.inst, core.arrays
    M, N, T, t = inst.M, inst.N, inst.T, core.t
    d_max, e_max, b_max = arrays.d_scale, inst.e_max, inst.battery_kwh
    loc, bat = int(core.provisional_location[i]), float(core.provisional_battery[i])
    one_hot = lambda k, n: [1.0 if j == k else 0.0 for j in range(n)]  # noqa: E731
    o = [t / T]
    o += [float(b) / b_max for b in core.provisional_battery]
    for n in range(N):
        o += one_hot(int(core.provisional_location[n]) - 1, M)
    o.append(max(-1.0, inst.price_per_kwh[t] / e_max))
    js, ks = np.nonzero(inst.feasible)
    o += [core.remaining_demand[j, k] / d_max for j, k in zip(js, ks, strict=True)]
    o += one_hot(i, N)
    o += one_hot(loc - 1, M) + [bat / b_max]
    committed = core.committed(i)
    o += [max(0.0, (inst.pads[k] - committed[k]) / inst.pads[k]) for k in range(1, M + 1)]
    o += [min(core.remaining_demand[loc, k], inst.capacity) / inst.capacity
          for k in range(1, M + 1)]
    o += [core.remaining_demand[loc, k] / d_max for k in range(1, M + 1)]
    o += [inst.miles[loc, k] / inst.l_max for k in range(1, M + 1)]
    o += [(bat - inst.energy_kwh[loc, k]) / b_max
          if inst.feasible[loc, k] and bat >= inst.energy_kwh[loc, k] - 1e-9 else 0.0
          for k in range(1, M + 1)]
    nxt = t + 1 < T
    o += [inst.demand[t + 1, k].sum() / ((M - 1) * d_max) if nxt else 0.0 for k in range(1, M + 1)]
    o.append(max(-1.0, inst.price_per_kwh[t + 1] / e_max) if nxt else 0.0)
    o += [float(m) for m in mask]
    return np.array(o)


@pytest.mark.parametrize("M,N,seed", [(3, 5, 1), (4, 7, 3), (5, 9, 4)])
def test_observations_follow_the_documented_table(M, N, seed):
    """Every entry of every observation of random episodes (on the instance's requests
    and on other requests, where the next-step features stay the forecast's) is the
    documented one."""
    inst = synthetic_instance(M, N, seed=seed)
    rng = np.random.default_rng(seed)
    placement = rng.integers(1, M + 1, N)
    while np.bincount(placement, minlength=M + 1)[1:].max() > inst.pads.max():
        placement = rng.integers(1, M + 1, N)
    env = SequentialDispatchEnv(inst, placement, "dollar", obs_mask=True, obs_extra=True)
    for episode in range(6):
        options = {"demand": rng.poisson(inst.demand * 1.5)} if episode % 2 else None
        obs, info = env.reset(options=options)
        done = False
        while not done:
            ref = _reference_observation(env.core, env.agent, info["action_mask"])
            assert obs.dtype == np.float32 and obs.shape == ref.shape
            np.testing.assert_allclose(obs, ref, rtol=0, atol=1e-6)
            valid = np.flatnonzero(info["action_mask"])
            obs, _, done, _, info = env.step(int(rng.choice(valid)))


def test_masks_never_change_dynamics_and_mark_invalid_flights():
    """A drained aircraft has no valid flight: its mask allows only recharge and wait,
    and requesting a masked flight is applied by the dynamics as a wait."""
    inst = synthetic_instance(3, 2, seed=4, battery_kwh=140.0)
    placement = np.array([1, 2])
    env = SequentialDispatchEnv(inst, placement, "dollar", obs_mask=True)
    env.reset()
    core = env.core
    core.battery[:] = 0.0  # drain both (test-only state surgery), then rebuild the step
    core._begin_step()
    m = core.mask(0)
    assert m[0] == 1 and m[1] == 1 and m[2:].sum() == 0
    obs = core.observe(0)
    assert np.array_equal(obs[-(inst.M + 1):], m)
    env.step(2)  # masked flight
    env.step(2)  # aircraft 1 waits at 2
    assert env.core.last_outcome.kind.tolist() == [0, 0]
    assert env.core.last_outcome.refused[0] != 0


def test_masks_allow_swaps_and_force_departures():
    """Two full vertiports may swap all their aircraft; once a vertiport is committed
    full, an aircraft still there must leave; ignoring the mask is resolved by rule 2."""
    inst = synthetic_instance(2, 4, seed=0, pads=2)  # 2 vertiports x 2 pads, both full
    assert inst.feasible[1, 2] and inst.feasible[2, 1]
    env = SequentialDispatchEnv(inst, np.array([1, 1, 2, 2]), "dollar")
    env.reset()
    assert env.core.mask(0).tolist() == [1, 1, 1]  # 2 is full now, but its aircraft may leave
    env.step(2)
    env.step(2)  # vertiport 2 is committed full
    assert env.core.mask(2).tolist() == [0, 1, 0]  # must leave: only the flight to 1
    env.step(1)
    assert env.core.mask(3).tolist() == [0, 1, 0]
    env.step(1)
    out = env.core.last_outcome
    assert out.kind.tolist() == [1, 1, 1, 1] and (out.refused == 0).all()  # full swap

    env.reset()
    env.step(2)  # 0: 1 -> 2
    env.step(1)  # 1 waits at 1
    env.step(2)  # 2 waits at 2: vertiport 2 committed full
    assert env.core.mask(3).tolist() == [0, 1, 0]
    env.step(2)  # 3 ignores its mask and waits: rule 2 drops aircraft 0's flight
    out = env.core.last_outcome
    assert out.kind.tolist() == [0, 0, 0, 0] and out.refused[0] == 2


def test_joint_mask_matches_unaltered_actions(inst):
    """The joint mask is 1 exactly where the dynamics apply the joint action unaltered."""
    from deepdispatch.dynamics import step

    env = JointDispatchEnv(inst, PLACEMENT, "paper")
    _, info = env.reset()
    mask = info["action_mask"]
    assert mask.dtype == np.int8 and mask.shape == ((inst.M + 1) ** inst.N,)
    for a in range(0, mask.size, 7):
        acts = decode_joint_action(a, inst.M, inst.N)
        out = step(inst, 0, PLACEMENT, np.full(inst.N, inst.battery_kwh), acts)
        requested = (acts != 0) & (acts != PLACEMENT)
        unaltered = bool(np.all(out.kind[requested] == 1))
        assert bool(mask[a]) == unaltered, (a, acts)


def test_joint_masks_looked_up_equal_masks_computed_afresh(inst):
    """Over random episodes (states revisited, batteries drained), every mask the env
    returns equals the mask an env without stored masks computes for the same state, and
    changing a returned mask changes no later one."""
    env = JointDispatchEnv(inst, PLACEMENT, "paper")
    rng = np.random.default_rng(3)
    for _ in range(12):
        _, info = env.reset()
        done = False
        while not done:
            fresh = JointDispatchEnv(inst, PLACEMENT, "paper")
            fresh.t, fresh.location, fresh.battery = env.t, env.location.copy(), env.battery.copy()
            assert np.array_equal(info["action_mask"], fresh.action_mask())
            info["action_mask"][:] = 0  # a caller's change stays its own
            valid = np.flatnonzero(env.action_mask())
            _, _, done, _, info = env.step(int(rng.choice(valid)))
    assert len(env._masks) < 12 * inst.T  # states were revisited


def test_sequential_env_reports_per_aircraft_rewards_at_step_close(inst):
    """info["aircraft_rewards"] (used by the aircraft transitions) = real per-aircraft rewards."""
    rng = np.random.default_rng(5)
    actions = rng.integers(0, inst.M + 1, size=(inst.T, inst.N))
    traj = simulate(inst, PLACEMENT, actions)
    env = SequentialDispatchEnv(inst, PLACEMENT, "dollar", obs_mask=True)
    env.reset(seed=0)
    scale = reward_scales(inst, "dollar")[0]
    for t in range(inst.T):
        for i in range(inst.N):
            _, reward, _, _, info = env.step(int(actions[t, i]))
            assert info["step_closed"] == (i == inst.N - 1)
            assert ("aircraft_rewards" in info) == info["step_closed"]
        assert info["aircraft_rewards"] == pytest.approx(traj.profit[t] / scale, abs=1e-9)


def test_mask_counts_a_decided_stuck_aircraft_once():
    """A stuck aircraft (no valid flight) that has already decided is committed once, not
    twice: with 2 pads at vertiport 2 and one stuck aircraft there, the flight 1 -> 2 of
    a later aircraft stays allowed, and the joint action is applied unaltered."""
    inst = synthetic_instance(2, 3, seed=0, pads=2)
    assert inst.feasible[1, 2]
    env = SequentialDispatchEnv(inst, np.array([1, 1, 2]), "dollar")
    env.reset()
    core = env.core
    core.battery = np.array([inst.battery_kwh, inst.battery_kwh, 0.0])  # aircraft 2 stuck at 2
    core.location = np.array([2, 1, 2])  # aircraft 0 at 2 too, aircraft 1 at 1
    core._begin_step()
    assert core.cannot_fly.tolist() == [False, False, True]
    assert core.committed(0)[2] == 1  # only the stuck aircraft 2 (undecided)
    env.step(2)  # aircraft 0 waits at 2: vertiport 2 now holds 0 and 2 -> full
    assert core.mask(1)[2] == 0
    core.reset()
    core.battery = np.array([0.0, inst.battery_kwh, inst.battery_kwh])  # aircraft 0 stuck at 2
    core.location = np.array([2, 1, 1])
    core._begin_step()
    env.step(2)  # stuck aircraft 0 stays at 2 (committed once)
    assert core.committed(1)[2] == 1
    assert core.mask(1)[2] == 1  # one pad of 2 is still free
    env.step(2)  # aircraft 1: 1 -> 2
    assert core.mask(2)[2] == 0  # now full
    env.step(1)
    out = core.last_outcome
    assert out.kind.tolist() == [0, 1, 0] and (out.refused == 0).all()
