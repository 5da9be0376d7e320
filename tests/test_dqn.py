"""Double DQN: targets by hand, Q* of a chain, an option that walks a corridor, determinism,
files."""

import numpy as np
import pytest
import torch
from mdps import GAMMA, chain_dataset, chain_q_star, corridor_data, walk_corridor

from covering.config import ConfigError, DQNConfig
from covering.io import CheckpointError
from covering.learners.dqn import DoubleDQN, DQNPolicyLearner, double_dqn_targets
from covering.options import build_option

TINY = DQNConfig(hidden=(32, 32), batch_norm=False, lr=3e-3, batch_size=32, tau=0.05,
                 gamma=GAMMA, train_steps=1500, huber=False)


def chain_dqn(config=TINY, seed=0):
    obs, action, reward, next_obs, terminal = chain_dataset()
    dqn = DoubleDQN(obs.shape[1], 2, config, obs_low=np.zeros(6), obs_high=np.ones(6),
                    generator=torch.Generator().manual_seed(seed))
    dqn.fit_offline(obs, action, reward, next_obs, terminal,
                    torch.Generator().manual_seed(seed + 1))
    return dqn, obs


def test_double_dqn_targets_by_hand():
    """The online net picks the action in s', the target net values it."""
    next_online = torch.tensor([[1.0, 2.0], [3.0, 0.0]])
    next_target = torch.tensor([[10.0, 20.0], [30.0, 40.0]])
    reward, discount = torch.tensor([0.0, 1.0]), torch.tensor([0.9, 0.0])
    targets = double_dqn_targets(reward, discount, next_online, next_target)
    torch.testing.assert_close(targets, torch.tensor([18.0, 1.0]))
    only_first = torch.tensor([[True, False], [True, True]])
    torch.testing.assert_close(
        double_dqn_targets(reward, discount, next_online, next_target, only_first),
        torch.tensor([9.0, 1.0]))


def test_offline_double_dqn_learns_q_star_of_a_chain():
    dqn, obs = chain_dqn()
    q = dqn.values(obs[::2])          # one row per state 0..4
    np.testing.assert_allclose(q, chain_q_star(), atol=0.05)
    assert (q.argmax(axis=1) == 1).all()


def test_offline_double_dqn_is_deterministic_per_seed():
    first, obs = chain_dqn(seed=3)
    second, _ = chain_dqn(seed=3)
    other, _ = chain_dqn(seed=4)
    assert np.array_equal(first.values(obs), second.values(obs))
    assert not np.array_equal(first.values(obs), other.values(obs))


def test_goal_reward_dqn_option_walks_a_corridor_to_its_set():
    """The corridor of the fitted-Q test: f = x, the set is the low end, 18 steps away at
    most. The network policy must lead every start there."""
    rng = np.random.default_rng(0)
    learner = DQNPolicyLearner(2, (0.0,), (1.0,), DQNConfig(
        hidden=(32, 32), batch_norm=False, lr=3e-3, batch_size=64, tau=0.05, gamma=0.9,
        train_steps=3000))
    option, _ = build_option(corridor_data(rng), lambda x: x[:, 0], 10, learner,
                             orient="none", reward="goal", rng=rng)
    assert option.policy.info["updates"] == 3000
    assert option.termination(walk_corridor(option, steps=25)).all()


def test_batch_norm_network_trains_and_acts_on_one_observation():
    config = DQNConfig(hidden=(16,), batch_size=8, train_steps=20)
    dqn, obs = chain_dqn(config)
    assert dqn.updates == 20
    greedy = int(np.argmax(dqn.values(obs[:1])[0]))
    assert dqn.act(obs[0], np.array([True, True]), np.random.default_rng(0), epsilon=0.0) == greedy
    assert dqn.act(obs[0], np.array([False, True]), np.random.default_rng(0)) == 1


def test_save_and_load_round_trip(tmp_path):
    dqn, obs = chain_dqn(DQNConfig(hidden=(16,), batch_size=8, train_steps=50, gamma=GAMMA))
    dqn.save(tmp_path / "net")
    loaded = DoubleDQN.load(tmp_path / "net")
    assert np.array_equal(loaded.values(obs), dqn.values(obs))
    assert loaded.updates == 50 and loaded.config == dqn.config
    for name in ("online", "target"):
        a, b = getattr(loaded, name).state_dict(), getattr(dqn, name).state_dict()
        assert all(torch.equal(a[k], b[k]) for k in b)


def test_corrupted_checkpoint_is_refused(tmp_path):
    dqn, _ = chain_dqn(DQNConfig(hidden=(16,), batch_size=8, train_steps=5))
    dqn.save(tmp_path / "net")
    weights = tmp_path / "net" / "dqn.safetensors"
    weights.write_bytes(weights.read_bytes()[:100])
    with pytest.raises(CheckpointError, match="corrupted"):
        DoubleDQN.load(tmp_path / "net")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "dqn.json").write_text('{"format": "something else"}')
    with pytest.raises(CheckpointError, match="does not hold a double DQN"):
        DoubleDQN.load(tmp_path / "other")


def test_bad_input_gets_a_clear_error():
    dqn, obs = chain_dqn(DQNConfig(hidden=(16,), batch_size=8, train_steps=1))
    with pytest.raises(ValueError, match=r"shape \(N, 6\)"):
        dqn.values(obs[:, :3])
    with pytest.raises(ValueError, match="NaN"):
        dqn.fit_offline(obs, np.zeros(len(obs), int), np.full(len(obs), np.nan), obs,
                        np.zeros(len(obs), bool), torch.Generator())
    with pytest.raises(ValueError, match="no transitions"):
        dqn.fit_offline(obs[:0], np.zeros(0, int), np.zeros(0), obs[:0], np.zeros(0, bool),
                        torch.Generator())
    for bad in ({"tau": 0.0}, {"gamma": 1.0}, {"hidden": ()}, {"batch_size": 1}):
        with pytest.raises(ConfigError):
            DQNConfig(**bad)


def test_acting_in_numpy_follows_the_network_through_updates_and_loading(tmp_path):
    """`act` reads the online net through numpy views: after training (weights and batch-norm
    statistics moved in place) and after loading, its values equal the torch forward."""
    from covering.nets import numpy_forward

    config = DQNConfig(hidden=(16, 16), batch_norm=True, batch_size=8, train_steps=30)
    dqn, obs = chain_dqn(config)
    one = numpy_forward([dqn.online.scale, *dqn.online.body])
    for row in obs[:5]:
        np.testing.assert_allclose(one(row), dqn.values(row[None])[0], rtol=1e-5, atol=1e-6)
    dqn.save(tmp_path / "net")
    loaded = DoubleDQN.load(tmp_path / "net")
    row = obs[3]
    greedy = int(np.argmax(loaded.values(row[None])[0]))
    assert loaded.act(row, np.array([True, True]), np.random.default_rng(0), epsilon=0.0) == greedy
    with pytest.raises(ValueError, match=r"one observation of shape \(6,\), got \(3,\)"):
        loaded.act(np.zeros(3), np.array([True, True]), np.random.default_rng(0))


def test_numpy_forward_refuses_a_layer_it_cannot_run():
    from covering.nets import numpy_forward

    with pytest.raises(TypeError, match="cannot run a Tanh layer"):
        numpy_forward([torch.nn.Tanh()])


def test_the_high_level_updates_once_per_train_every_transitions():
    from covering.learners.dqn import DQNHighLevel

    def updates(train_every):
        config = DQNConfig(hidden=(8,), batch_norm=False, batch_size=4, train_every=train_every)
        high = DQNHighLevel(np.zeros(2), np.ones(2), 3, config, seed=0, capacity=50)
        for i in range(20):
            high.learn(np.full(2, 0.05 * i), i % 3, 1.0, 0.9, np.full(2, 0.05 * i + 0.05),
                       np.ones(3, dtype=bool))
        return high.dqn.updates

    # updates start once the replay holds a minibatch (4 transitions)
    assert updates(1) == 17 and updates(4) == 5
    with pytest.raises(ConfigError, match="train_every must be at least 1"):
        DQNConfig(train_every=0)


def test_the_defaults_are_the_papers_high_level():
    """Appendix A.2 (../shared/specs/learners.md): two layers of 400 with batch norm and ReLU,
    Adam 1e-4, batch 64, the target tracking at 0.001 per step, epsilon 0.05."""
    config = DQNConfig()
    assert (config.lr, config.batch_size, config.tau, config.epsilon) == (1e-4, 64, 0.001, 0.05)
    dqn = DoubleDQN(7, 9, obs_low=-np.ones(7), obs_high=np.ones(7),
                    generator=torch.Generator().manual_seed(0))
    layers = list(dqn.online.body)
    widths = [m.out_features for m in layers if isinstance(m, torch.nn.Linear)]
    assert widths == [400, 400, 9]
    kinds = [type(m).__name__ for m in layers]
    assert kinds.count("BatchNorm1d") == 2 and kinds.count("ReLU") == 2
    assert kinds.index("BatchNorm1d") < kinds.index("ReLU")   # batch norm before each ReLU
    assert dqn.optimiser.param_groups[0]["lr"] == 1e-4
