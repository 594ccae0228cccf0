"""An agent trained on a Gymnasium view, as a dispatcher (deepdispatch.envs.AgentPolicy):
it plays exactly the episode the agent plays in its environment, acts online on other
days' requests without seeing a later step, and says what is wrong with a bad agent."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from deepdispatch.dynamics import step as dynamics_step
from deepdispatch.envs import (
    JOINT_ENV_ID,
    SEQUENTIAL_ENV_ID,
    AgentPolicy,
    JointDispatchEnv,
    SequentialDispatchEnv,
)
from deepdispatch.policy import Policy, run_online
from deepdispatch.stochastic.scenario_files import scenario_instance
from deepdispatch.stochastic.scenarios import DemandModel, sample_days
from deepdispatch.synthetic import synthetic_instance

PLACEMENT = np.array([1, 1, 2, 2, 3])


@pytest.fixture(scope="module")
def inst():
    return synthetic_instance(3, 5, seed=1)


class LinearAgent:
    """A fixed random linear scorer of observations; greedy over its scores. With
    ``predict`` like an SB3 model unless ``callable_only``."""

    def __init__(self, n_obs: int, n_actions: int, seed: int = 0):
        self.w = np.random.default_rng(seed).normal(size=(n_actions, n_obs))
        self.calls = 0

    def __call__(self, obs):
        self.calls += 1
        return int(np.argmax(self.w @ obs))

    def predict(self, obs, deterministic=True):
        assert deterministic
        return np.asarray(self(obs)), None


def _views(inst):
    yield JointDispatchEnv(inst, PLACEMENT, "dollar")
    yield SequentialDispatchEnv(inst, PLACEMENT, "dollar", obs_mask=True, obs_extra=True)


def _episode(env, agent) -> tuple[float, np.ndarray]:
    """The agent's own greedy episode in its environment: (profit, (T, N) actions)."""
    obs, _ = env.reset(seed=0)
    profit, done = 0.0, False
    while not done:
        obs, _, done, _, info = env.step(agent(obs))
        profit += info["profit"]
    actions = env.actions.copy() if isinstance(env, JointDispatchEnv) else env.joint_actions()
    return profit, actions


@pytest.mark.parametrize("view", [0, 1], ids=["joint", "sequential"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_policy_plays_the_agents_own_episode(inst, view, seed):
    env = list(_views(inst))[view]
    agent = LinearAgent(env.observation_space.shape[0], int(env.action_space.n), seed)
    profit, actions = _episode(env, agent)
    policy = AgentPolicy(agent, list(_views(inst))[view])
    assert isinstance(policy, Policy)
    run = run_online(inst, policy, PLACEMENT)
    assert np.array_equal(run.trajectory.actions, actions)
    assert run.profit == pytest.approx(profit, abs=1e-9)
    assert run.status == "ok"


@pytest.mark.parametrize("env_id", [JOINT_ENV_ID, SEQUENTIAL_ENV_ID])
def test_a_made_environment_and_a_callable_agent_do(inst, env_id):
    env = gym.make(env_id, instance=inst, placement=PLACEMENT)
    agent = LinearAgent(env.observation_space.shape[0], int(env.action_space.n), 5)
    with_predict = run_online(inst, AgentPolicy(agent, env), PLACEMENT)
    bare = run_online(inst, AgentPolicy(agent.__call__, gym.make(env_id, instance=inst)), PLACEMENT)
    assert np.array_equal(with_predict.trajectory.actions, bare.trajectory.actions)


@pytest.mark.parametrize("view", [0, 1], ids=["joint", "sequential"])
def test_on_a_sampled_day_the_agent_never_sees_a_later_step(inst, view):
    day = sample_days(inst, DemandModel(), 3, 1)[0]
    env = list(_views(inst))[view]
    agent = LinearAgent(env.observation_space.shape[0], int(env.action_space.n), 7)
    policy = AgentPolicy(agent, env)
    base = run_online(scenario_instance(inst, day), policy, PLACEMENT).trajectory.actions
    reacted = False
    for t in range(inst.T - 1):
        other = day.copy()
        other[t + 1:] = day[t + 1:][::-1] * 2
        seen = run_online(scenario_instance(inst, other), policy, PLACEMENT).trajectory.actions
        assert np.array_equal(seen[: t + 1], base[: t + 1]), t
        reacted |= not np.array_equal(seen, base)
    assert reacted  # the agent does read the requests it is shown


def test_a_joint_step_begun_from_a_state_uses_the_requests_it_was_given(inst):
    env = JointDispatchEnv(inst, PLACEMENT)
    location, battery = np.array([3, 1, 2, 2, 1]), np.full(inst.N, inst.battery_kwh * 0.8)
    demand = np.array(inst.demand[4]) * 2 + 1
    obs, info = env.start_step(4, location, battery, demand)
    assert obs[0] == pytest.approx(4 / inst.T)
    again, _ = JointDispatchEnv(inst, PLACEMENT).start_step(4, location, battery, None)
    assert not np.array_equal(obs, again)  # the demand features are the given requests'
    action = int(np.flatnonzero(info["action_mask"])[-1])
    _, _, _, _, step_info = env.step(action)
    out = dynamics_step(inst, 4, location, battery, env.table[action], demand=demand)
    assert step_info["profit"] == pytest.approx(float(out.profit.sum()), abs=1e-9)
    assert np.array_equal(env.location, out.next_location) and env.t == 5
    with pytest.raises(ValueError, match="outside"):
        env.start_step(inst.T, location, battery)
    with pytest.raises(ValueError, match="shape"):
        env.start_step(0, location[:2], battery)


def test_a_bad_agent_or_environment_is_named(inst):
    env = JointDispatchEnv(inst, PLACEMENT)
    with pytest.raises(TypeError, match="JointDispatchEnv or a SequentialDispatchEnv"):
        AgentPolicy(lambda obs: 0, object())
    with pytest.raises(TypeError, match="predict"):
        AgentPolicy(3, env)
    too_big = AgentPolicy(lambda obs: env.action_space.n, env)
    with pytest.raises(ValueError, match="outside 0..1023"):
        run_online(inst, too_big, PLACEMENT)
    with pytest.raises(ValueError, match="one integer action"):
        run_online(inst, AgentPolicy(lambda obs: 1.5, env), PLACEMENT)
