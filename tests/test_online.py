"""Online discovery: the transition log, a growing action set that changes no existing value,
options that appear at the right step counts and match what offline Algorithm 1 builds from
the same data, and a deterministic, rerunnable Pinball run."""

import json

import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit
from test_agent import Corridor, go_right_until

from covering.agent import HierarchicalAgent, run_episode
from covering.config import ConfigError, EigenConfig, OnlineConfig, OptionConfig, QConfig
from covering.eigenfunction import train_eigenfunction
from covering.envs.grid import GridEnv, cell_observations
from covering.envs.gridmap import load_map
from covering.features import FourierBasis
from covering.grid_discovery import grid_online_builder
from covering.learners.tabular import ObservationIndex, TabularQLearner
from covering.online import OnlineDiscovery, Recorder, TransitionLog
from covering.options import build_option

# ---- the transition log ----


def test_the_log_chains_steps_and_cuts_segments_where_episodes_end():
    log = TransitionLog()
    env = Recorder(TimeLimit(Corridor(), max_episode_steps=3), log)
    env.reset()
    for action in (1, 1, 0):
        env.step(action)               # truncated on the third step
    env.reset()
    env.step(1)
    data = log.transitions()
    assert data.obs[:, 0].tolist() == [0, 1, 2, 0]
    assert data.next_obs[:, 0].tolist() == [1, 2, 1, 1]
    assert data.action.tolist() == [1, 1, 0, 1]
    assert data.continues.tolist() == [True, True, False, False]   # the last row ends too
    recent = log.transitions(last=2)
    assert recent.obs[:, 0].tolist() == [2, 0] and recent.continues.tolist() == [False, False]


def test_an_empty_log_says_what_to_do():
    with pytest.raises(ValueError, match="take some steps"):
        TransitionLog().transitions()


def test_a_stopped_log_records_nothing_more():
    log = TransitionLog()
    log.add([0.0], 1, [1.0], False)
    log.stop()
    log.add([1.0], 1, [2.0], False)
    assert log.size == 0 and not log.recording


# ---- a growing action set ----


def test_a_new_action_starts_at_the_primitives_mean_and_changes_no_other_value():
    basis = FourierBasis([0.0], [5.0], order=2)
    agent = HierarchicalAgent.fourier(basis, 2, (go_right_until(3.0),))
    q = agent.high.q
    q.weights[:] = [[1.0, 2.0, 3.0], [3.0, 0.0, -1.0], [7.0, 7.0, 7.0]]
    obs = np.array([[0.0], [1.7], [4.2]])
    before = q.values(basis(obs))
    agent.add_option(go_right_until(4.0))
    after = q.values(basis(obs))
    assert after.shape == (3, 4)
    np.testing.assert_array_equal(after[:, :3], before)
    np.testing.assert_allclose(after[:, 3], before[:, :2].mean(axis=1))
    np.testing.assert_array_equal(q.weights[3], [2.0, 1.0, 1.0])   # by hand
    assert len(agent.records) == 2
    assert np.asarray(agent.available(np.array([3.5]))).tolist() == [True, True, False, True]


def test_an_episode_uses_an_option_added_mid_way():
    basis = FourierBasis([0.0], [5.0], order=0)
    agent = HierarchicalAgent.fourier(basis, 2, (), QConfig(epsilon=0.0))
    agent.high.q.weights[:] = [[0.0], [1.0]]        # right, one step at a time
    decisions = []

    def add_after_two_decisions() -> bool:
        decisions.append(1)
        if len(decisions) != 2:
            return False
        agent.add_option(go_right_until(5.0))
        agent.high.q.weights[2] = [100.0]           # from then on, the option
        return True

    result = run_episode(TimeLimit(Corridor(), max_episode_steps=50), agent,
                         np.random.default_rng(0), learn=False, between=add_after_two_decisions)
    assert result.terminated and result.steps == 5 and result.decisions == 3
    assert agent.records[0].picked == 1 and agent.records[0].steps == 3


def test_bad_online_settings_are_one_line_errors():
    with pytest.raises(ConfigError, match="option_interval must be positive"):
        OnlineConfig(option_interval=0)
    with pytest.raises(ConfigError, match="data must be one of all, recent"):
        OnlineConfig(data="newest")
    with pytest.raises(ConfigError, match="keep must be one of all, latest"):
        OnlineConfig(keep="first")
    with pytest.raises(ValueError, match="max_options >= 1"):
        OnlineDiscovery(None, None, 0)


# ---- online discovery on a grid ----

EIGEN = EigenConfig(train_steps=150, batch_size=64, hidden=(32,))
OPTION = OptionConfig(k=30.0, sweeps=5)
INTERVAL = 300


def grid_online_run(seed: int, data: str = "all", episodes: int = 8, keep: str = "all"):
    grid = load_map("fourroom")
    env = TimeLimit(GridEnv(grid, obs="xy"), max_episode_steps=200)
    basis = FourierBasis([0.0, 0.0], [1.0, 1.0], order=2)
    agent = HierarchicalAgent.fourier(basis, 4, (), QConfig(epsilon=0.1))
    seen = []
    build = grid_online_builder(grid, eigen=EIGEN, option=OPTION, seed=seed)

    def recording_build(data, options, index):
        seen.append(data)
        return build(data, options, index)

    online = OnlineDiscovery(agent, recording_build, 2, OnlineConfig(INTERVAL, data, keep))
    env = online.wrap(env)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    counts, returns = [], []
    for _ in range(episodes):
        returns.append(run_episode(env, agent, rng, between=online.between).episode_return)
        counts.append(len(agent.options))
    return grid, online, seen, counts, returns


@pytest.fixture(scope="module")
def grid_run():
    return grid_online_run(seed=3)


def test_options_appear_at_the_right_step_counts(grid_run):
    grid, online, seen, counts, _ = grid_run
    first, second = online.appeared_at
    assert first == INTERVAL                      # primitives alone before: no overshoot
    assert 2 * INTERVAL <= second < 2 * INTERVAL + 200   # at most one option run late
    assert [d.size for d in seen] == online.appeared_at == [d.data_size for d in online.found]
    assert counts == sorted(counts) and counts[-1] == 2
    assert not online.log.recording               # the last option built: no more logging


def test_the_log_handed_to_discovery_is_the_agents_trajectory(grid_run):
    _, _, seen, _, _ = grid_run
    data = seen[1]
    chained = data.continues[:-1]
    np.testing.assert_array_equal(data.next_obs[:-1][chained], data.obs[1:][chained])
    np.testing.assert_array_equal(seen[0].obs, data.obs[:seen[0].size])
    moves = np.abs(data.next_obs - data.obs).sum(axis=1)
    assert moves.max() <= 1.0 / 9 + 1e-6          # one cell at a time (xy scaled by 1/(W-1))


def test_online_termination_sets_match_offline_algorithm_1_on_the_same_data(grid_run):
    grid, online, seen, _, _ = grid_run
    cells = cell_observations(grid, "xy")
    index = ObservationIndex(cells)
    learner = TabularQLearner(index, alpha=OPTION.alpha, gamma=OPTION.gamma,
                              sweeps=OPTION.sweeps)
    for i, (data, found) in enumerate(zip(seen, online.found, strict=True)):
        data = data._replace(state=index(data.obs), next_state=index(data.next_obs))
        rng = np.random.default_rng([3, 17, i])
        f, _ = train_eigenfunction(data, EIGEN, seed=int(rng.integers(2**31)))
        offline, _ = build_option(data, f, OPTION.k, learner, orient=OPTION.orient, rng=rng)
        online_set = found.option.termination(cells)
        np.testing.assert_array_equal(online_set, offline.termination(cells))
        assert 0 < online_set.sum() < len(cells)
        # the k-th percentile of f over the data's states: about k% of the visits end there
        share = found.option.termination(data.obs).mean()
        assert share == pytest.approx(OPTION.k / 100, abs=0.08)


def test_recent_data_builds_later_options_from_the_last_interval_alone():
    _, online, seen, _, _ = grid_online_run(seed=3, data="recent", episodes=5)
    assert [d.data_size for d in online.found] == [INTERVAL, INTERVAL]
    assert online.appeared_at[1] >= 2 * INTERVAL


def test_a_grid_online_run_is_deterministic_per_seed(grid_run):
    again = grid_online_run(seed=3)
    assert again[4] == grid_run[4] and again[1].appeared_at == grid_run[1].appeared_at


# ---- Pinball through the runner ----

PINBALL_ONLINE = {"method": "dco-online", "options": 2, "episodes": 4, "max_steps": 300,
                  "eigen": {"train_steps": 60, "batch_size": 64, "hidden": [16]},
                  "online": {"option_interval": 400}}


@pytest.fixture(scope="module")
def pinball_online(tmp_path_factory):
    """A tiny pinball sweep, flat and dco-online-2, run twice into two directories."""
    from covering.experiments import Sweep, load_results, run_sweep

    sweep = Sweep(name="online", task="pinball", seeds=(0,), base=PINBALL_ONLINE,
                  axes={"agent": [{"label": "flat", "method": "flat", "options": 0},
                                  {"label": "dco-online-2", "method": "dco-online"}]})
    root = tmp_path_factory.mktemp("pinball-online")
    outs = [root / "first", root / "second"]
    for out in outs:             # a killed run is rerun whole: the same as a new one
        assert run_sweep(sweep, out, backend="serial", progress=False).failed == {}
    return outs, [next(r for r in load_results(out).runs
                       if r["labels"]["agent"] == "dco-online-2") for out in outs]


def test_a_pinball_online_run_reruns_to_the_same_numbers(pinball_online):
    _, runs = pinball_online
    assert runs[0]["metrics"] == runs[1]["metrics"]
    for name in ("metrics.csv", "options.csv", "summary.json"):
        texts = [(run["dir"] / name).read_text() for run in runs]
        if name == "summary.json":     # all but the times and the finishing date
            texts = [{k: v for k, v in json.loads(t).items() if k not in ("finished", "timing")}
                     for t in texts]
        assert texts[0] == texts[1]
    summary = json.loads((runs[0]["dir"] / "summary.json").read_text())
    steps = summary["metrics"]["option_steps"]
    assert len(steps) == 2 and steps[0] >= 400 and steps[1] >= 800
    assert len(summary["timing"]["option_appeared_seconds"]) == 2
    header = (runs[0]["dir"] / "metrics.csv").read_text().splitlines()[0]
    assert header == "episode,episode_return,steps,goal,options"
    assert (runs[0]["dir"] / "options" / "options.json").is_file()


def test_the_online_table_gives_when_options_appeared_and_the_cost(pinball_online):
    from covering.experiments.experiment import online_table

    outs, runs = pinball_online
    lines = online_table(outs[0]).splitlines()
    assert len(lines) == 2 + 2                         # a header, a rule, two options
    steps = runs[0]["metrics"]["option_steps"]
    assert lines[2].startswith("| dco-online-2 | 1 | ") and f"{steps[0]} (" in lines[2]
    assert lines[3].startswith("| dco-online-2 | 2 | ") and f"{steps[1]} (" in lines[3]
    ratio = float(lines[2].split("|")[6].split()[0])   # wall time against flat's
    assert ratio > 0


def test_online_discovery_refuses_an_orientation_it_cannot_compute():
    from covering.config import PinballRunConfig, from_dict

    with pytest.raises(ConfigError, match="farthest-primitive needs walks"):
        from_dict(PinballRunConfig, {"method": "dco-online",
                                     "discovery": {"orient": "farthest-primitive"}})


# ---- a growing double DQN (the point tasks' high level) ----


def dqn_high_level(n_actions: int = 3):
    from covering.config import DQNConfig
    from covering.learners.dqn import DQNHighLevel

    config = DQNConfig(hidden=(16, 16), batch_size=8, train_every=1)
    return DQNHighLevel(np.zeros(2), np.ones(2), n_actions, config, seed=0, capacity=64)


def test_a_new_dqn_action_is_the_primitives_mean_and_moves_no_other_value():
    import torch

    high = dqn_high_level()
    rng = np.random.default_rng(0)
    for _ in range(20):                    # some updates, so that Adam has moments
        obs = rng.random(2).astype(np.float32)
        high.learn(obs, int(rng.integers(3)), float(rng.random()), 0.99,
                   rng.random(2).astype(np.float32), np.ones(3, dtype=bool))
    probe = rng.random((5, 2)).astype(np.float32)
    before = high.dqn.values(probe)
    with torch.no_grad():
        target_before = high.dqn.target(torch.as_tensor(probe)).numpy()
    high.add_action(2, initiation=lambda obs: obs[:, 0] > 0.5)
    after = high.dqn.values(probe)
    assert after.shape == (5, 4) and high.dqn.n_actions == 4
    np.testing.assert_allclose(after[:, :3], before, rtol=1e-6)
    np.testing.assert_allclose(after[:, 3], before[:, :2].mean(axis=1), rtol=1e-5, atol=1e-6)
    with torch.no_grad():
        target_after = high.dqn.target(torch.as_tensor(probe)).numpy()
    np.testing.assert_allclose(target_after[:, :3], target_before, rtol=1e-6)
    np.testing.assert_allclose(high.dqn._one(probe[0]), after[0], rtol=1e-5, atol=1e-6)
    # the stored transitions learn where the new action is available in their next states
    held = high.replay.size
    next_obs = high.replay.column("next_obs")[:held].numpy()
    available = high.replay.column("next_available")[:held].numpy()
    assert available.shape == (held, 4) and available[:, :3].all()
    np.testing.assert_array_equal(available[:, 3], next_obs[:, 0] > 0.5)
    # and learning goes on over four actions, the new one included
    for _ in range(10):
        high.learn(rng.random(2).astype(np.float32), 3, 1.0, 0.99,
                   rng.random(2).astype(np.float32), np.ones(4, dtype=bool))
    assert not np.allclose(high.dqn.values(probe)[:, 3], after[:, 3])


def test_a_grown_dqn_keeps_adams_moments_for_the_old_units():
    high = dqn_high_level()
    rng = np.random.default_rng(1)
    for _ in range(12):
        high.learn(rng.random(2).astype(np.float32), 0, 1.0, 0.5,
                   rng.random(2).astype(np.float32), np.ones(3, dtype=bool))
    last = high.dqn.online.body[-1]
    old_moment = high.dqn.optimiser.state[last.weight]["exp_avg"].clone()
    high.add_action(3)
    grown = high.dqn.online.body[-1]
    moment = high.dqn.optimiser.state[grown.weight]["exp_avg"]
    np.testing.assert_array_equal(moment[:3].numpy(), old_moment.numpy())
    assert not moment[3].any()


def test_keeping_only_the_latest_option_replaces_it_in_place(grid_run):
    grid, latest, _, counts, _ = grid_online_run(seed=3, episodes=6, keep="latest")
    assert counts[-1] == 1 and len(latest.found) == 2
    assert latest.agent.options[0] is latest.found[1].option      # the newest holds the slot
    assert latest.agent.high.q.weights.shape[0] == 4 + 1
    # nothing differs before the second option appears: the first is the one kept beside it
    cells = cell_observations(grid, "xy")
    np.testing.assert_array_equal(latest.found[0].option.termination(cells),
                                  grid_run[1].found[0].option.termination(cells))


def test_a_reset_option_action_starts_again_at_the_primitives_mean():
    basis = FourierBasis([0.0], [5.0], order=1)
    agent = HierarchicalAgent.fourier(basis, 2, (go_right_until(3.0), go_right_until(4.0)))
    agent.high.q.weights[:] = [[1.0, 2.0], [3.0, 0.0], [9.0, 9.0], [7.0, 7.0]]
    agent.replace_option(0, go_right_until(1.0))
    np.testing.assert_array_equal(agent.high.q.weights,
                                  [[1.0, 2.0], [3.0, 0.0], [2.0, 1.0], [7.0, 7.0]])
    assert agent.options[0].threshold == 1.0 and len(agent.records) == 2
    with pytest.raises(ValueError, match="only an option's action"):
        agent.high.q.reset_action(1, 2)


def test_a_reset_dqn_action_is_the_primitives_mean_again_and_relearns_availability():
    high = dqn_high_level()
    rng = np.random.default_rng(2)
    high.add_action(3, initiation=lambda obs: obs[:, 0] > 0.5)
    for _ in range(20):
        high.learn(rng.random(2).astype(np.float32), int(rng.integers(4)), 1.0, 0.99,
                   rng.random(2).astype(np.float32), np.ones(4, dtype=bool))
    probe = rng.random((5, 2)).astype(np.float32)
    before = high.dqn.values(probe)
    high.reset_action(3, 3, initiation=lambda obs: obs[:, 1] > 0.5)
    after = high.dqn.values(probe)
    np.testing.assert_allclose(after[:, :3], before[:, :3], rtol=1e-6)
    np.testing.assert_allclose(after[:, 3], before[:, :3].mean(axis=1), rtol=1e-5, atol=1e-6)
    held = high.replay.size
    next_obs = high.replay.column("next_obs")[:held].numpy()
    np.testing.assert_array_equal(high.replay.column("next_available")[:held, 3].numpy(),
                                  next_obs[:, 1] > 0.5)
    moment = high.dqn.optimiser.state[high.dqn.online.body[-1].weight]["exp_avg"]
    assert not moment[3].any() and moment[:3].any()
