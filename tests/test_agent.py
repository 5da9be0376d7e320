"""The hierarchical agent: option termination is not episode termination, a time limit
bootstraps, the goal does not, and options are only available in their initiation sets."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit

from covering.agent import FourierHighLevel, HierarchicalAgent, run_episode, run_option
from covering.config import QConfig
from covering.features import FourierBasis
from covering.options import Option

GAMMA = 0.99


class Corridor(gym.Env):
    """Positions 0..5 on a line; 0 left, 1 right; -1 a step, +10 on reaching 5 (terminated)."""

    observation_space = spaces.Box(0.0, 5.0, (1,), np.float64)
    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = 0.0
        return np.array([self.x]), {}

    def step(self, action):
        self.x = float(np.clip(self.x + (1 if action == 1 else -1), 0, 5))
        terminated = self.x == 5
        return np.array([self.x]), 10.0 if terminated else -1.0, terminated, False, {}


def go_right_until(limit: float) -> Option:
    """An option that walks right and terminates where x >= limit (initiates elsewhere)."""
    return Option(initiation=lambda obs: obs[:, 0] < limit,
                  termination=lambda obs: obs[:, 0] >= limit,
                  policy=lambda obs: np.ones(len(obs), dtype=np.int64), threshold=limit)


def agent_that_picks_the_option(option: Option) -> HierarchicalAgent:
    basis = FourierBasis([0.0], [5.0], order=0)   # one constant feature: Q(s, a) = w_a
    agent = HierarchicalAgent.fourier(basis, 2, (option,), QConfig(epsilon=0.0, gamma=GAMMA))
    agent.high.q.weights[:] = [[0.0], [0.0], [1.0]]
    return agent


def test_reaching_the_termination_set_ends_the_option_not_the_episode():
    env = TimeLimit(Corridor(), max_episode_steps=100)
    obs, _ = env.reset()
    next_obs, discounted, total, tau, terminated, truncated, reached = run_option(
        env, go_right_until(3.0), obs, GAMMA)
    assert reached and not terminated and not truncated
    assert next_obs[0] == 3.0 and tau == 3 and total == -3.0
    assert discounted == pytest.approx(-(1 + GAMMA + GAMMA**2))


def test_truncation_keeps_the_bootstrap():
    env = TimeLimit(Corridor(), max_episode_steps=2)
    agent = agent_that_picks_the_option(go_right_until(4.0))
    result = run_episode(env, agent, np.random.default_rng(0))
    assert result.steps == 2 and not result.terminated and result.decisions == 1
    # the option ran 2 steps (R = -1 - gamma), cut by the time limit in x = 2, where the
    # option is still available: target = R + gamma^2 max(0, 0, 1)
    target = -1 - GAMMA + GAMMA**2 * 1.0
    assert agent.high.q.weights[2, 0] == pytest.approx(1.0 + 0.1 * (target - 1.0))
    assert agent.records[0].picked == 1 and agent.records[0].reached == 0


def test_the_goal_does_not_bootstrap():
    env = TimeLimit(Corridor(), max_episode_steps=100)
    agent = agent_that_picks_the_option(go_right_until(9.0))   # never terminates before the goal
    result = run_episode(env, agent, np.random.default_rng(0))
    assert result.terminated and result.steps == 5 and result.episode_return == 6.0
    target = -(1 + GAMMA + GAMMA**2 + GAMMA**3) + GAMMA**4 * 10.0
    assert agent.high.q.weights[2, 0] == pytest.approx(1.0 + 0.1 * (target - 1.0))


def test_options_are_available_only_in_their_initiation_set():
    agent = agent_that_picks_the_option(go_right_until(3.0))
    np.testing.assert_array_equal(agent.available(np.array([1.0])), [True, True, True])
    np.testing.assert_array_equal(agent.available(np.array([3.0])), [True, True, False])


class CountingOption:
    """An option whose initiation set counts the times it is asked."""

    def __init__(self, limit: float):
        self.option, self.asked = go_right_until(limit), 0

    def initiation(self, obs):
        self.asked += 1
        return self.option.initiation(obs)


@pytest.mark.parametrize("weights, asked, choice", [
    ([[2.0], [1.0], [0.0], [0.5]], 0, 0),   # a primitive is best: no option asked
    ([[0.0], [1.0], [5.0], [0.5]], 1, 1),   # the best option is unavailable: asked, passed over
    ([[0.0], [1.0], [0.5], [5.0]], 1, 3),   # the best option is available: asked once
], ids=["primitive best", "best option unavailable", "best option available"])
def test_a_greedy_choice_asks_as_few_initiation_sets_as_it_needs(weights, asked, choice):
    blocked, open_ = CountingOption(0.5), CountingOption(5.0)   # x = 1: outside, inside
    basis = FourierBasis([0.0], [5.0], order=0)
    agent = HierarchicalAgent.fourier(basis, 2, (blocked, open_), QConfig(epsilon=0.0))
    agent.high.q.weights[:] = weights
    available = agent.available(np.array([1.0]))
    assert agent.high.act(agent.high.features(np.array([1.0])), available,
                          np.random.default_rng(0)) == choice
    assert blocked.asked + open_.asked == asked
    np.testing.assert_array_equal(np.asarray(available), [True, True, False, True])
    assert blocked.asked == 1 and open_.asked == 1            # each asked once at most


def test_a_lazy_mask_gives_the_same_choices_and_targets_as_a_full_one():
    from covering.agent import Availability
    from covering.learners.qlearning import best_available

    rng = np.random.default_rng(0)
    options = tuple(go_right_until(limit) for limit in (1.0, 2.0, 3.0, 4.0))
    for _ in range(200):
        q = rng.integers(0, 4, size=6).astype(float)       # many ties
        lazy = Availability(2, options, np.array([rng.uniform(0, 5)]))
        full = np.asarray(Availability(2, options, lazy.obs))
        np.testing.assert_array_equal(best_available(q, lazy), best_available(q, full))


def test_option_summary():
    env = TimeLimit(Corridor(), max_episode_steps=100)
    agent = agent_that_picks_the_option(go_right_until(3.0))
    run_episode(env, agent, np.random.default_rng(0), learn=False)
    summary = agent.option_summary()[0]
    record = agent.records[0]
    # the option is picked whenever available (Q = 1 > 0) and always reaches x = 3: the first
    # run takes 3 steps, later ones 1 (after a random primitive step back to x = 2)
    assert summary["picked"] >= 1 and summary["reached_fraction"] == 1.0
    assert record.steps == 3 + (record.picked - 1)
    assert summary["mean_duration"] == record.steps / record.picked


def test_runs_cut_by_the_goal_or_the_time_limit_are_counted_apart():
    """An option whose set lies past the goal ends at the goal; one that needs 3 steps in a
    2-step episode ends at the time limit. Neither reached its set, and both were cut short."""
    beyond = agent_that_picks_the_option(go_right_until(10.0))
    run_episode(TimeLimit(Corridor(), max_episode_steps=100), beyond, np.random.default_rng(0),
                learn=False)
    summary = beyond.option_summary()[0]
    assert summary["picked"] == summary["cut"] == 1 and summary["reached_fraction"] == 0.0
    assert summary["reached_fraction_uncut"] is None   # no run ran its course
    short = agent_that_picks_the_option(go_right_until(3.0))
    run_episode(TimeLimit(Corridor(), max_episode_steps=2), short, np.random.default_rng(0),
                learn=False)
    summary = short.option_summary()[0]
    assert summary["picked"] == summary["cut"] == 1 and summary["reached"] == 0


def test_a_capped_option_stops_at_its_cap():
    env = TimeLimit(Corridor(), max_episode_steps=100)
    obs, _ = env.reset()
    never = Option(initiation=lambda obs: np.ones(len(obs), bool),
                   termination=lambda obs: np.zeros(len(obs), bool),
                   policy=lambda obs: np.zeros(len(obs), dtype=np.int64), max_steps=7)
    next_obs, discounted, total, tau, terminated, truncated, reached = run_option(
        env, never, obs, GAMMA)
    assert tau == 7 and not reached and not terminated and not truncated and total == -7.0
    np.testing.assert_array_equal(never.stops(np.zeros((3, 1)), np.array([1, 7, 9])),
                                  [False, True, True])


def test_a_double_dqn_high_level_learns_the_corridor():
    """The same loop with the point tasks' high level: a double DQN over a replay of SMDP
    transitions learns to walk right, where every step costs 1 and x = 5 pays 10."""
    from covering.config import DQNConfig
    from covering.learners.dqn import DQNHighLevel

    config = DQNConfig(hidden=(32,), batch_norm=False, lr=3e-3, batch_size=16, tau=0.05,
                       gamma=0.9, epsilon=0.2)
    high = DQNHighLevel(np.zeros(1), np.full(1, 5.0), 2, config, seed=0, capacity=500)
    agent = HierarchicalAgent(high, primitives=[0, 1])
    env = TimeLimit(Corridor(), max_episode_steps=30)
    rng = np.random.default_rng(0)
    for _ in range(60):
        run_episode(env, agent, rng)
    assert high.replay.size == min(500, high.dqn.updates + config.batch_size - 1)
    values = high.dqn.values(np.arange(5.0)[:, None])
    assert (values.argmax(axis=1) == 1).all()            # right, from every x
    greedy = run_episode(env, agent, rng, learn=False)   # epsilon still explores a little
    assert greedy.terminated and greedy.steps <= 8


def test_the_agent_sends_its_primitives_and_option_actions_as_they_are():
    """Primitives are whatever the env takes (vectors here); an option's vector action goes
    through run_option unchanged."""
    sent = []

    class Recorder(Corridor):
        def step(self, action):
            sent.append(np.array(action, dtype=float))
            return super().step(1 if np.asarray(action).sum() > 0 else 0)

    option = Option(initiation=lambda obs: obs[:, 0] < 2, termination=lambda obs: obs[:, 0] >= 2,
                    policy=lambda obs: np.tile([0.5, 0.25], (len(obs), 1)), threshold=2.0)
    basis = FourierBasis([0.0], [5.0], order=0)
    agent = HierarchicalAgent(FourierHighLevel(basis, 3, QConfig(epsilon=0.0, gamma=GAMMA)),
                              primitives=[np.array([-1.0, 0.0]), np.array([1.0, 0.0])],
                              options=(option,))
    agent.high.q.weights[:] = [[0.0], [0.0], [1.0]]   # the option first, then right
    run_episode(TimeLimit(Recorder(), max_episode_steps=3), agent, np.random.default_rng(0))
    np.testing.assert_array_equal(sent[0], [0.5, 0.25])
    np.testing.assert_array_equal(sent[1], [0.5, 0.25])


def test_the_pick_log_records_where_each_option_run_started_and_ended():
    """With `agent.picks` a list, each option run is logged: the option, the episode's step
    it began at, how long it ran, whether it arrived, and the obs and info at both ends."""
    from covering.agent import Pick

    class Reporting(Corridor):
        def reset(self, *, seed=None, options=None):
            obs, _ = super().reset(seed=seed)
            return obs, {"x": self.x}

        def step(self, action):
            *out, _ = super().step(action)
            return *out, {"x": self.x}

    agent = agent_that_picks_the_option(go_right_until(3.0))
    agent.high.q.weights[:] = [[0.0], [0.5], [1.0]]   # the option while it is available, then right
    env = TimeLimit(Reporting(), max_episode_steps=100)
    unlogged = run_episode(env, agent, np.random.default_rng(0), learn=False)
    assert agent.picks is None                        # off unless asked for
    agent.picks = []
    result = run_episode(env, agent, np.random.default_rng(0), learn=False)
    assert result == unlogged                         # logging changes nothing
    assert result.terminated and result.steps == 5
    (pick,) = agent.picks                             # x = 0 -> 3, then right twice
    assert isinstance(pick, Pick)
    assert (pick.option, pick.at_step, pick.steps, pick.reached, pick.cut) == (1, 0, 3, True,
                                                                                False)
    assert pick.start_obs[0] == 0.0 and pick.end_obs[0] == 3.0
    assert pick.start_info == {"x": 0.0} and pick.end_info == {"x": 3.0}
