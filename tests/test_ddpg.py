"""DDPG: a one-step problem whose best action is known, an option that walks a continuous
corridor to its set, target smoothing, determinism, files and bad input."""

import numpy as np
import pytest
import torch
from mdps import continuous_corridor_data, continuous_corridor_step, walk_corridor

from covering.config import ConfigError, DDPGConfig
from covering.io import CheckpointError
from covering.learners.ddpg import DDPG, DDPGPolicyLearner
from covering.options import build_option

TINY = DDPGConfig(actor_hidden=(32, 32), critic_hidden=(32, 32), actor_lr=1e-3, critic_lr=3e-3,
                  batch_size=64, tau=0.05, gamma=0.9, train_steps=1500)


def bandit(config=TINY, seed=0, steps=None):
    """One step from s in [-1, 1], reward -(a - s / 2)^2, then the end: mu*(s) = s / 2."""
    rng = np.random.default_rng(seed)
    obs = rng.uniform(-1, 1, size=(2000, 1))
    action = rng.uniform(-1, 1, size=(2000, 1))
    reward = -((action - obs / 2) ** 2)[:, 0]
    ddpg = DDPG(-np.ones(1), np.ones(1), -np.ones(1), np.ones(1), config,
                generator=torch.Generator().manual_seed(seed))
    losses = ddpg.fit_offline(obs, action, reward, obs, np.ones(2000, bool),
                              torch.Generator().manual_seed(seed + 1), steps=steps)
    return ddpg, losses


STATES = np.linspace(-1, 1, 21)[:, None]


@pytest.mark.parametrize("target_noise", [0.0, 0.2], ids=["ddpg", "td3-smoothing"])
def test_offline_ddpg_finds_the_best_action_of_a_one_step_problem(target_noise):
    ddpg, losses = bandit(DDPGConfig(**{**TINY.__dict__, "target_noise": target_noise}))
    error = np.abs(ddpg.actions(STATES) - STATES / 2)   # a ReLU critic's maximiser: near
    assert error.max() < 0.13 and error.mean() < 0.06   # s / 2, not on it (breaks give ~0.5)
    assert np.mean(losses[-100:]) < 0.2 * np.mean(losses[:100])
    # the critic has the right shape: Q(s, a) = -(a - s / 2)^2
    with torch.no_grad():
        q = ddpg.critic(torch.zeros(3, 1), torch.tensor([[0.0], [0.5], [-0.5]])).numpy()
    np.testing.assert_allclose(q, [0.0, -0.25, -0.25], atol=0.06)


def test_goal_reward_ddpg_option_walks_a_continuous_corridor_to_its_set():
    """f = x, the set is the lowest tenth, up to 18 steps of 0.05 away; the actor must lead
    every start there (the best action is -1 everywhere)."""
    rng = np.random.default_rng(0)
    learner = DDPGPolicyLearner((0.0,), (1.0,), (-1.0,), (1.0,),
                                DDPGConfig(**{**TINY.__dict__, "train_steps": 3000}),
                                bounds=(0.0, 1.0))
    option, _ = build_option(continuous_corridor_data(rng), lambda x: x[:, 0], 10, learner,
                             orient="none", reward="goal", rng=rng)
    assert option.policy.info["updates"] == 3000
    assert option.policy(np.array([[0.5]])).shape == (1, 1)
    assert option.termination(walk_corridor(option, 30, continuous_corridor_step)).all()


def test_an_option_policy_over_some_columns_ignores_the_others():
    """The corridor with a second, random column (a clock, say): with columns=(0,) the
    networks never see it, so the actions do not depend on it, the option still walks to its
    set (best action -1), the columns survive saving, and too narrow an observation gets a
    clear error."""
    from covering.learners.ddpg import ActorPolicy
    from covering.saved_options import load_policy, policy_tensors
    from covering.types import Transitions

    rng = np.random.default_rng(0)
    data = continuous_corridor_data(rng)
    clock = rng.uniform(0, 2, size=(data.size, 1))
    wide = Transitions(np.c_[data.obs, clock], data.action, np.c_[data.next_obs, clock + 0.001],
                       data.continues)
    learner = DDPGPolicyLearner((0.0,), (1.0,), (-1.0,), (1.0,),
                                DDPGConfig(**{**TINY.__dict__, "train_steps": 3000}),
                                bounds=(0.0, 1.0), columns=(0,))
    option, _ = build_option(wide, lambda x: x[:, 0], 10, learner, orient="none",
                             reward="goal", rng=rng)
    x = np.linspace(0.2, 1.0, 9)[:, None]
    early, late = option.policy(np.c_[x, np.zeros_like(x)]), option.policy(np.c_[x, 2 + x])
    np.testing.assert_array_equal(early, late)
    assert (early < 0).all()
    np.testing.assert_allclose(option.policy(np.array([[0.5, 7.0]])), early[3:4], atol=1e-6)
    kind, tensors, described = policy_tensors(option.policy)
    loaded = load_policy({"policy_kind": kind, **described}, tensors, None, 0.9)
    assert isinstance(loaded, ActorPolicy) and loaded.columns == (0,)
    np.testing.assert_allclose(loaded(np.c_[x, x]), early, atol=1e-6)
    with pytest.raises(ValueError, match=r"reads observation columns \(1,\)"):
        ActorPolicy(option.policy.ddpg, columns=(1,))(np.zeros((2, 1)))


def test_act_adds_noise_within_the_bounds():
    ddpg, _ = bandit(steps=5)
    obs = np.array([0.3])
    np.testing.assert_array_equal(ddpg.act(obs, np.random.default_rng(0), noise=0.0),
                                  ddpg.actions(obs[None])[0])
    noisy = np.array([ddpg.act(obs, np.random.default_rng(i), noise=5.0) for i in range(50)])
    assert noisy.min() >= -1 and noisy.max() <= 1 and noisy.std() > 0.3


def test_offline_ddpg_is_deterministic_per_seed():
    first, second, other = bandit(seed=3, steps=200)[0], bandit(seed=3, steps=200)[0], \
        bandit(seed=4, steps=200)[0]
    np.testing.assert_array_equal(first.actions(STATES), second.actions(STATES))
    assert not np.array_equal(first.actions(STATES), other.actions(STATES))


def test_save_and_load_round_trip(tmp_path):
    ddpg, _ = bandit(steps=50)
    ddpg.save(tmp_path / "ddpg")
    loaded = DDPG.load(tmp_path / "ddpg")
    np.testing.assert_array_equal(loaded.actions(STATES), ddpg.actions(STATES))
    assert loaded.updates == 50 and loaded.config == ddpg.config
    for name, net in ddpg._nets().items():
        a, b = loaded._nets()[name].state_dict(), net.state_dict()
        assert all(torch.equal(a[k], b[k]) for k in b), name


def test_corrupted_checkpoint_is_refused(tmp_path):
    ddpg, _ = bandit(steps=2)
    ddpg.save(tmp_path / "ddpg")
    weights = tmp_path / "ddpg" / "ddpg.safetensors"
    weights.write_bytes(weights.read_bytes()[:100])
    with pytest.raises(CheckpointError, match="corrupted"):
        DDPG.load(tmp_path / "ddpg")


def test_bad_input_gets_a_clear_error():
    ddpg, _ = bandit(steps=1)
    with pytest.raises(ValueError, match=r"shape \(N, 1\)"):
        ddpg.actions(np.zeros((3, 2)))
    obs = np.zeros((4, 1))
    with pytest.raises(ValueError, match="NaN"):
        ddpg.fit_offline(obs, obs, np.full(4, np.nan), obs, np.zeros(4, bool), torch.Generator())
    with pytest.raises(ValueError, match="no transitions"):
        ddpg.fit_offline(obs[:0], obs[:0], np.zeros(0), obs[:0], np.zeros(0, bool),
                         torch.Generator())
    with pytest.raises(ValueError, match="action_high must exceed action_low"):
        DDPG(-np.ones(1), np.ones(1), np.ones(1), np.ones(1), generator=torch.Generator())
    for bad in ({"tau": 0.0}, {"gamma": 1.0}, {"actor_hidden": ()}, {"critic_hidden": (3,)},
                {"batch_size": 1}, {"target_noise": -0.1}, {"critic_lr": 0.0}):
        with pytest.raises(ConfigError):
            DDPGConfig(**bad)


class OneStepBandit:
    """The bandit above as an environment: observe s, act, get -(a - s / 2)^2, end."""

    def __init__(self):
        import gymnasium as gym

        self.observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
        self.action_space = gym.spaces.Box(-1, 1, (1,), np.float32)
        self.rng = np.random.default_rng(0)

    def reset(self, seed=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.s = self.rng.uniform(-1, 1, size=1).astype(np.float32)
        return self.s, {}

    def step(self, action):
        return self.s, float(-(action[0] - self.s[0] / 2) ** 2), True, False, {}


def test_online_ddpg_learns_the_one_step_problem_and_is_deterministic():
    def learn():
        ddpg = DDPG(-np.ones(1), np.ones(1), -np.ones(1), np.ones(1), TINY,
                    generator=torch.Generator().manual_seed(0))
        returns = ddpg.train_online(OneStepBandit(), 1500, np.random.default_rng(1),
                                    torch.Generator().manual_seed(2), learning_starts=200,
                                    seed=3)
        return ddpg, returns

    ddpg, returns = learn()
    assert len(returns) == 1500   # every step ends an episode
    error = np.abs(ddpg.actions(STATES) - STATES / 2)
    assert error.max() < 0.15 and error.mean() < 0.07
    # random actions pay about -0.42 on average; the learned ones, with 0.1 noise, far less
    assert np.mean(returns[:200]) < -0.2 and np.mean(returns[-200:]) > -0.03
    again, returns_again = learn()
    assert returns == returns_again
    np.testing.assert_array_equal(ddpg.actions(STATES), again.actions(STATES))


def test_the_actor_policy_on_one_observation_equals_the_batch_forward():
    """An option running asks for one action at a time, through numpy: the same actions as
    the torch forward over a batch, up to float32 rounding, and in the bounds."""
    from covering.learners.ddpg import ActorPolicy

    ddpg, _ = bandit(steps=200)
    policy = ActorPolicy(ddpg)
    one_by_one = np.concatenate([policy(s[None]) for s in STATES])
    np.testing.assert_allclose(one_by_one, policy(STATES), atol=1e-6)
    assert one_by_one.shape == (len(STATES), 1) and np.abs(one_by_one).max() <= 1


def test_leading_to_marks_each_entry_and_the_steps_before_it_in_its_segment():
    """Two segments of 5 (rows 0-4, 5-9); entries at rows 3 and 6, horizon 2: rows 1-3 and
    5-6 (row 4 comes after the entry; the second entry's window stops at its segment's
    start); horizon 0 marks the entries alone."""
    from covering.learners.offline import leading_to

    events = np.zeros(10, dtype=bool)
    events[[3, 6]] = True
    continues = np.ones(10, dtype=bool)
    continues[[4, 9]] = False
    np.testing.assert_array_equal(leading_to(events, continues, 2), [1, 2, 3, 5, 6])
    np.testing.assert_array_equal(leading_to(events, continues, 0), [3, 6])
    with pytest.raises(ValueError, match="horizon >= 0"):
        leading_to(events, continues, -1)


def test_entries_are_terminal_transitions_from_outside_the_set():
    """One segment of 6 (rows 0-5) then one of 3 (rows 6-8): rows 1-2 end inside, so row 1
    enters and row 2 does not; row 4 enters again; row 6 is terminal at a segment's start,
    so it enters too."""
    from covering.learners.offline import entries

    terminal = np.array([0, 1, 1, 0, 1, 0, 1, 1, 0], dtype=bool)
    continues = np.array([1, 1, 1, 1, 1, 0, 1, 1, 0], dtype=bool)
    np.testing.assert_array_equal(np.flatnonzero(entries(terminal, continues)), [1, 4, 6])


def test_a_success_share_draws_that_share_of_each_minibatch_from_the_favoured_rows():
    from covering.learners.offline import offline_data

    data = offline_data(np.arange(100.0)[:, None], np.zeros((100, 1)), np.zeros(100),
                        np.arange(100.0)[:, None], np.zeros(100, bool), 0.9,
                        action_dtype=np.float32)
    batches = list(data.minibatches(20, 50, torch.Generator().manual_seed(0),
                                    favoured=np.array([7, 8]), share=0.25))
    rows = torch.stack([b[0][:, 0] for b in batches]).numpy()
    assert np.isin(rows[:, -5:], [7, 8]).all()           # 5 of 20 from the favoured rows
    assert len(np.unique(rows[:, :15])) > 90              # the rest uniform over all 100
    uniform = list(data.minibatches(20, 50, torch.Generator().manual_seed(0)))
    again = list(data.minibatches(20, 50, torch.Generator().manual_seed(0), favoured=None,
                                  share=0.25))
    np.testing.assert_array_equal(uniform[0][0], again[0][0])   # no rows: uniform as before
    with pytest.raises(ConfigError, match="success_share must be in"):
        DDPGConfig(success_share=1.0)


def test_a_success_share_fit_records_what_it_favoured():
    """In the corridor data every transition is its own segment, so the transitions leading
    into the set are the entries alone: the tenth whose next state is in it."""
    rng = np.random.default_rng(0)
    data = continuous_corridor_data(rng)
    config = DDPGConfig(**{**TINY.__dict__, "train_steps": 50, "success_share": 0.25})
    learner = DDPGPolicyLearner((0.0,), (1.0,), (-1.0,), (1.0,), config, bounds=(0.0, 1.0))
    option, _ = build_option(data, lambda x: x[:, 0], 10, learner, orient="none",
                             reward="goal", rng=rng)
    entries = np.mean(data.next_obs[:, 0] < option.threshold)
    assert option.policy.info["favoured_share"] == pytest.approx(entries)
    assert 0.05 < entries < 0.15


def test_segment_returns_stop_at_a_terminal_transition_and_a_segments_end():
    """Rows 0-3 one segment, rows 4-6 another; gamma 0.5. Row 2 is terminal, so the reward
    of row 3 does not reach it; row 3 ends its segment, so row 5's reward does not reach
    row 3."""
    from covering.learners.offline import segment_returns

    reward = np.array([0, 0, 1, 1, 0, 1, 0], dtype=float)
    terminal = np.array([0, 0, 1, 0, 0, 0, 0], dtype=bool)
    continues = np.array([1, 1, 1, 0, 1, 1, 0], dtype=bool)
    np.testing.assert_allclose(segment_returns(reward, terminal, continues, 0.5),
                               [0.25, 0.5, 1, 1, 0.5, 1, 0])
    with pytest.raises(ValueError, match="one shape"):
        segment_returns(reward, terminal[:3], continues, 0.5)


def drifting_walks(rng, segments=40, length=150):
    """Walks of the continuous corridor from x = 1 with actions uniform in [-1, 0.6] (a slow
    drift down), the set x < 0.1 terminal, +1 on entering it."""
    obs = np.empty((segments, length))
    action = rng.uniform(-1, 0.6, size=(segments, length))
    x = np.ones(segments)
    for t in range(length):
        obs[:, t] = x
        x = continuous_corridor_step(x, action[:, t])
    next_obs = np.c_[obs[:, 1:], x]
    continues = np.ones((segments, length), dtype=bool)
    continues[:, -1] = False
    terminal = next_obs < 0.1
    reward = (terminal & (obs >= 0.1)).astype(float)
    obs, reward, next_obs, terminal, continues = (
        a.ravel() for a in (obs, reward, next_obs, terminal, continues))
    return obs, action.reshape(-1, 1), reward, next_obs, terminal, continues


def test_the_return_bound_carries_a_far_sets_value_back_in_few_updates():
    """After 300 updates the plain critic still underrates the far states (the set's value
    has not propagated); with the data's returns as a floor it is near the optimal
    Q(x, -1) = gamma^(n - 1), n the steps of 0.05 to below 0.1, everywhere."""
    obs, action, reward, next_obs, terminal, continues = drifting_walks(
        np.random.default_rng(0))
    xs = np.linspace(0.2, 1.0, 9)
    optimal = 0.99 ** np.floor((xs - 0.1) / 0.05 + 1e-9)
    errors = {}
    for bound in (False, True):
        config = DDPGConfig(**{**TINY.__dict__, "gamma": 0.99, "train_steps": 300,
                               "return_bound": bound})
        ddpg = DDPG(np.zeros(1), np.ones(1), -np.ones(1), np.ones(1), config,
                    generator=torch.Generator().manual_seed(0))
        ddpg.fit_offline(obs[:, None], action, reward, next_obs[:, None], terminal,
                         torch.Generator().manual_seed(1), bounds=(0.0, 1.0),
                         continues=continues)
        with torch.no_grad():
            q = ddpg.critic(torch.tensor(xs[:, None], dtype=torch.float32),
                            -torch.ones(len(xs), 1)).numpy().ravel()
        errors[bound] = np.abs(q - optimal).mean()
    assert errors[True] < 0.15 and errors[True] < 0.5 * errors[False]
    with pytest.raises(ValueError, match="needs rewards >= 0"):
        DDPG(np.zeros(1), np.ones(1), -np.ones(1), np.ones(1), config,
             generator=torch.Generator().manual_seed(0)).fit_offline(
            obs[:, None], action, -reward, next_obs[:, None], terminal,
            torch.Generator().manual_seed(1), continues=continues)


def test_td3_bc_keeps_the_actor_near_the_datas_actions():
    """The one-step problem again, but the data only holds actions near a = -s (a poor
    behaviour): with a small bc_alpha the actor copies it; plain DDPG leaves it."""
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, size=(2000, 1))
    action = np.clip(-obs + 0.05 * rng.standard_normal((2000, 1)), -1, 1)
    reward = -((action - obs / 2) ** 2)[:, 0]
    gaps = {}
    for alpha in (0.0, 0.05):
        ddpg = DDPG(-np.ones(1), np.ones(1), -np.ones(1), np.ones(1),
                    DDPGConfig(**{**TINY.__dict__, "bc_alpha": alpha}),
                    generator=torch.Generator().manual_seed(0))
        ddpg.fit_offline(obs, action, reward, obs, np.ones(2000, bool),
                         torch.Generator().manual_seed(1))
        gaps[alpha] = np.abs(ddpg.actions(STATES) + STATES).mean()
    assert gaps[0.05] < 0.15 < gaps[0.0]
    with pytest.raises(ConfigError, match="bc_alpha must be >= 0"):
        DDPGConfig(bc_alpha=-1.0)


def test_the_defaults_are_the_proxy_settings():
    """HIRO's proxy (../shared/specs/learners.md): actor 2 x 300, critic 300 on the state then
    300 on (that, action), Adam 1e-4 and 1e-3, batch 100, gamma 0.99, tau 0.001, noise 0.1."""
    config = DDPGConfig()
    assert (config.batch_size, config.gamma, config.tau, config.exploration_noise) == \
        (100, 0.99, 0.001, 0.1)
    ddpg = DDPG(-np.ones(7), np.ones(7), -np.ones(2), np.ones(2),
                generator=torch.Generator().manual_seed(0))
    actor = [(m.in_features, m.out_features) for m in ddpg.actor.body
             if isinstance(m, torch.nn.Linear)]
    assert actor == [(7, 300), (300, 300), (300, 2)]
    critic = [(m.in_features, m.out_features) for m in ddpg.critic.modules()
              if isinstance(m, torch.nn.Linear)]
    assert critic == [(7, 300), (302, 300), (300, 1)]
    assert ddpg.actor_optimiser.param_groups[0]["lr"] == 1e-4
    assert ddpg.critic_optimiser.param_groups[0]["lr"] == 1e-3
