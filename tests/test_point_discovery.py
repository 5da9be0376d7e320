"""The point tasks' data and ground truth: random-action sampling, the free space as a grid of
squares (its Fiedler vector runs along PointMaze's U), and per-square means by hand."""

import numpy as np
import pytest

from covering.envs.point.layouts import LAYOUTS
from covering.point_discovery import (
    cell_means,
    free_space_grid,
    point_reach_trials,
    sample_point,
    square_of,
)
from covering.spectral import fiedler_of_map

# PointMaze's free cells along the U, from the start to the goal
U = [(1, 1), (1, 2), (1, 3), (2, 3), (3, 3), (3, 2), (3, 1)]


def test_the_maze_free_space_is_the_u_and_its_fiedler_vector_runs_along_it():
    maze = LAYOUTS["maze"]
    grid = free_space_grid(maze, per_cell=1)
    assert grid.n_states == 7
    assert sorted(map(tuple, grid.cells)) == sorted(U)
    v = fiedler_of_map(grid).vector
    along = np.array([v[grid.index_of(*cell)] for cell in U])
    steps = np.diff(along * np.sign(along[-1] - along[0]))
    assert (steps > 0).all()                          # monotone from one end to the other
    np.testing.assert_allclose(along, -along[::-1], atol=1e-9)   # odd about the middle cell
    assert free_space_grid(maze, per_cell=4).n_states == 7 * 16


def test_free_space_holds_the_block_cell_and_refuses_a_chasm():
    push = free_space_grid(LAYOUTS["push"], per_cell=1)
    # Push: 11111 / 10r11 / 10B01 / 11011 / 11111
    assert sorted(map(tuple, push.cells)) == [(1, 1), (1, 2), (2, 1), (2, 2), (2, 3), (3, 2)]
    with pytest.raises(ValueError, match="chasm cuts its free space"):
        free_space_grid(LAYOUTS["fall"])


def test_square_of_and_cell_means_by_hand():
    maze = LAYOUTS["maze"]
    grid = free_space_grid(maze, per_cell=2)   # squares of 2; cell (1, 1) spans [-2, 2]^2
    xy = np.array([[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [-0.5, 1.5], [0.0, 4.0], [8.0, 8.0]])
    squares = square_of(maze, grid, xy, per_cell=2)
    assert squares[0] == grid.index_of(2, 2) and squares[1] == grid.index_of(2, 3)
    assert squares[2] == squares[3] == grid.index_of(3, 2)
    assert squares[4] == -1                      # (0, 4) lies in the wall cell (2, 1)
    assert squares[5] == grid.index_of(7, 7)
    means, counts = cell_means(np.array([1.0, 2.0, 3.0, 5.0, 7.0, 9.0]), squares, grid.n_states)
    assert means[squares[2]] == 4.0 and counts[squares[2]] == 2
    assert means[squares[0]] == 1.0 and counts.sum() == 5
    assert np.isnan(means[grid.index_of(2, 6)])   # no state fell there


def test_sample_point_shapes_segments_and_determinism():
    data = sample_point("push", 3, 50, np.random.default_rng(0), observe_block=True)
    assert data.obs.shape == (150, 10) and data.action.shape == (150, 2)
    assert np.abs(data.action[:, 0]).max() <= 1 and np.abs(data.action[:, 1]).max() <= 0.25
    np.testing.assert_array_equal(data.obs[1:50], data.next_obs[:49])   # one episode
    assert data.continues.sum() == 3 * 49 and not data.continues[[49, 99, 149]].any()
    again = sample_point("push", 3, 50, np.random.default_rng(0), observe_block=True)
    np.testing.assert_array_equal(data.obs, again.obs)
    uniform = sample_point("maze", 4, 10, np.random.default_rng(1), starts="uniform")
    starts = uniform.obs[::10, :2]
    assert len({tuple(s) for s in starts}) == 4 and not np.allclose(starts, 0)
    with pytest.raises(ValueError, match="starts must be fixed or uniform"):
        sample_point("maze", 1, 1, np.random.default_rng(0), starts="random")
    with pytest.raises(ValueError, match="must be positive"):
        sample_point("maze", 0, 1, np.random.default_rng(0))


def test_an_action_repeat_holds_each_random_action_and_walks_further():
    """With action_repeat 5, rows 5i to 5i + 4 of an episode share one action and the next
    block draws a new one; held actions carry the robot further from the start."""
    held = sample_point("maze", 2, 50, np.random.default_rng(0), action_repeat=5)
    blocks = held.action.reshape(2, 10, 5, 2)
    assert (blocks == blocks[:, :, :1]).all()
    assert (np.abs(np.diff(blocks[:, :, 0], axis=1)) > 0).all()
    fresh = sample_point("maze", 20, 200, np.random.default_rng(1))
    longer = sample_point("maze", 20, 200, np.random.default_rng(1), action_repeat=20)

    def reach(data):
        return np.linalg.norm(data.obs[:, :2] - data.obs[:1, :2], axis=1).reshape(20, -1).max(1)

    assert np.median(reach(longer)) > 1.3 * np.median(reach(fresh))   # 2.3 against 1.6
    with pytest.raises(ValueError, match="action_repeat must be at least 1"):
        sample_point("maze", 1, 1, np.random.default_rng(0), action_repeat=0)


def east(obs):
    """Drive east: turn to heading 0, then move at full speed."""
    return np.stack([np.where(np.abs(obs[:, 2]) < 0.3, 1.0, 0.0),
                     np.clip(-obs[:, 2], -0.25, 0.25)], axis=1)


def east_option(max_steps: int):
    """An option that drives east until x > 6, available west of it."""
    from covering.options import Option

    return Option(initiation=lambda obs: obs[:, 0] <= 6, termination=lambda obs: obs[:, 0] > 6,
                  policy=east, threshold=6.0, max_steps=max_steps)


def test_reach_trials_of_an_option_that_drives_east():
    """An option that drives along +x (the start faces a random way: turn first) and ends
    past x = 3: reached every time, in a few dozen steps; a cap of 2 steps reaches nothing."""
    from covering.options import Option

    option = Option(initiation=lambda obs: obs[:, 0] <= 3, termination=lambda obs: obs[:, 0] > 3,
                    policy=east, threshold=3.0, max_steps=200)
    trials = point_reach_trials("maze", option, np.random.default_rng(0), tries=5, epsilon=0.0)
    assert trials.reached.all() and (trials.steps < 60).all()
    final = trials.positions[np.arange(5), trials.steps]
    assert (final[:, 0] > 3).all()
    np.testing.assert_array_equal(trials.final_obs[:, :2], final)
    assert trials.final_obs.shape == (5, 7) and not trials.fell.any()
    capped = point_reach_trials("maze", option, np.random.default_rng(0), tries=5, epsilon=0.0,
                                max_steps=2)
    assert not capped.reached.any() and (capped.steps == 2).all() and capped.after is None

    def go_on(env, obs, info):   # called at the arrival, with the env still running
        next_obs, *_ = env.step(np.array([1.0, 0.0]))
        return obs[0], next_obs[0]
    followed = point_reach_trials("maze", option, np.random.default_rng(0), tries=5,
                                  epsilon=0.0, on_arrival=go_on)
    np.testing.assert_array_equal([x for x, _ in followed.after], trials.final_obs[:, 0])
    assert all(after > x for x, after in followed.after)
    never = point_reach_trials("maze", option, np.random.default_rng(0), tries=5, epsilon=0.0,
                               max_steps=2, on_arrival=go_on)
    assert never.after == [None] * 5


def test_reach_trials_record_a_fall_into_the_chasm():
    """In PointFall the chasm lies north of the start: an option that drives north and never
    arrives ends every run fallen, below the platforms, with the block untouched at z = 3."""
    from covering.options import Option

    def north(obs):
        error = (np.pi / 2 - obs[:, 2] + np.pi) % (2 * np.pi) - np.pi
        return np.stack([np.where(np.abs(error) < 0.3, 1.0, 0.0),
                         np.clip(error, -0.25, 0.25)], axis=1)

    option = Option(initiation=lambda obs: np.ones(len(obs), dtype=bool),
                    termination=lambda obs: np.zeros(len(obs), dtype=bool),
                    policy=north, threshold=0.0, max_steps=300)
    trials = point_reach_trials("fall", option, np.random.default_rng(0), tries=3,
                                epsilon=0.0, observe_block=True)
    assert trials.fell.all() and not trials.reached.any()
    assert trials.final_obs.shape == (3, 10)
    np.testing.assert_allclose(trials.final_obs[:, 9], 3.0, atol=0.1)


def test_sampling_with_an_option_runs_it_to_its_set():
    """With an option that drives east until x > 6 available west of x = 6, the behaviour
    runs it there: the data reach further east than the primitives alone do."""
    option = east_option(100)
    alone = sample_point("maze", 4, 300, np.random.default_rng(0))
    with_option = sample_point("maze", 4, 300, np.random.default_rng(0), options=(option,))
    assert with_option.obs[:, 0].max() > 6 > alone.obs[:, 0].max()
    assert with_option.action.shape == (1200, 2)
    assert np.abs(with_option.action[:, 1]).max() <= 0.25


def test_discover_point_options_gives_two_deterministic_options():
    """Two options on a tiny budget: each has a termination set inside the sampled data and a
    DDPG policy of the robot's action shape, and one seed gives the same options twice."""
    from covering.config import DDPGConfig, EigenConfig, PointDiscoveryConfig
    from covering.point_discovery import discover_point_options

    kwargs = {"discovery": PointDiscoveryConfig(episodes=3, steps=200, max_option_steps=50),
              "eigen": EigenConfig(eta=1.0, hidden=(16,), train_steps=30, batch_size=64),
              "ddpg": DDPGConfig(actor_hidden=(16,), critic_hidden=(16, 16), batch_size=32,
                                 train_steps=20), "seed": 3}
    found = discover_point_options(2, "maze", **kwargs)
    again = discover_point_options(2, "maze", **kwargs)
    states = sample_point("maze", 2, 100, np.random.default_rng(9)).obs
    for first, second in zip(found, again, strict=True):
        assert first.eigenfunction.columns == (0, 1, 2, 3, 4, 5)   # f never sees time
        assert first.option.policy(states).shape == (len(states), 2)
        assert first.option.max_steps == 50 and first.data_size == 600
        np.testing.assert_array_equal(first.option.policy(states), second.option.policy(states))
        assert first.option.threshold == second.option.threshold
        assert 0 < first.option.termination(states).mean() < 1


def test_f_columns_leave_out_time_by_default():
    from covering.point_discovery import f_columns

    assert f_columns("without-time", 7) == (0, 1, 2, 3, 4, 5)
    assert f_columns("without-time", 10) == (0, 1, 2, 3, 4, 5, 7, 8, 9)
    assert f_columns("observation", 10) is None and f_columns("position", 7) == (0, 1)
    assert f_columns("positions", 10) == (0, 1, 7, 8, 9) and f_columns("positions", 7) == (0, 1)


def test_corridor_distance_and_walks_by_hand():
    """Path distances through PointMaze's U from the start (0, 0): one cell (4) east, two, up
    the far arm, and back west along the top to the goal (0, 8); a point in a wall has none."""
    from covering.point_discovery import corridor_distance, farthest_along, walk_positions
    from covering.types import Transitions

    maze = LAYOUTS["maze"]
    points = np.array([[0, 0], [4, 0], [8, 0], [8, 4], [8, 8], [0, 8], [0, 4]])
    np.testing.assert_array_equal(corridor_distance(maze, points),
                                  [0, 4, 8, 12, 16, 20, np.nan])
    walks = np.full((2, 3, 2), np.nan)
    walks[0, :, :] = [[0, 0], [4, 0], [8, 4]]
    walks[1, :2, :] = [[0, 0], [4, 0]]
    np.testing.assert_array_equal(farthest_along(maze, walks), [12, 4])
    # two episodes, the second ended early: 3 steps then 1
    obs = np.zeros((4, 7))
    obs[:, 0] = [0, 1, 2, 5]
    data = Transitions(obs, np.zeros((4, 2)), obs + [[1, 0, 0, 0, 0, 0, 0]],
                       np.array([True, True, False, False]))
    positions = walk_positions(data, 3)
    np.testing.assert_array_equal(positions[0, :, 0], [0, 1, 2, 3])
    np.testing.assert_array_equal(positions[1, :2, 0], [5, 6])
    assert np.isnan(positions[1, 2:]).all()


def test_discovered_point_options_are_cached_saved_and_refused_elsewhere(tmp_path):
    """dco-1's option is dco-2's first: the cache computes it once, and reads back the same
    DDPG policy and f; saved options are refused by another task."""
    from covering.cache import DiscoveryCache
    from covering.config import DDPGConfig, EigenConfig, PointDiscoveryConfig
    from covering.envs.point.env import PointEnv
    from covering.io import CheckpointError
    from covering.point_discovery import discover_point_options, point_env_name
    from covering.saved_options import load_options, save_options

    kwargs = {"discovery": PointDiscoveryConfig(episodes=2, steps=150, max_option_steps=30),
              "eigen": EigenConfig(eta=1.0, hidden=(8,), train_steps=20, batch_size=64),
              "ddpg": DDPGConfig(actor_hidden=(8,), critic_hidden=(8, 8), batch_size=16,
                                 train_steps=10), "seed": 1}
    cache = DiscoveryCache(tmp_path / "cache")
    two = discover_point_options(2, "maze", cache=cache, **kwargs)
    assert cache.misses == 2
    one = discover_point_options(1, "maze", cache=cache, **kwargs)
    assert cache.misses == 2 and cache.hits >= 1
    plain = discover_point_options(1, "maze", **kwargs)
    states = sample_point("maze", 2, 50, np.random.default_rng(4)).obs
    for option in (one[0].option, plain[0].option):
        np.testing.assert_allclose(option.policy(states), two[0].option.policy(states),
                                   atol=1e-6)
        np.testing.assert_array_equal(option.termination(states),
                                      two[0].option.termination(states))
    save_options(tmp_path / "saved", two, env=point_env_name("maze"), basis=None,
                 policy={"learner": "ddpg", "gamma": 0.99})
    loaded = load_options(tmp_path / "saved", env="PointMaze")
    np.testing.assert_allclose(loaded[1].policy(states), two[1].option.policy(states), atol=1e-6)
    with pytest.raises(CheckpointError, match="holds options for 'PointMaze', not 'PointFall'"):
        load_options(tmp_path / "saved", env=point_env_name("fall"))
    assert len(load_options(tmp_path / "saved", env=PointEnv("maze"))) == 2   # or the env
    with pytest.raises(CheckpointError, match="not 'PointPush'"):
        load_options(tmp_path / "saved", env=PointEnv("push"))


def test_an_option_outside_traps_keeps_its_region_through_the_cache(tmp_path):
    """initiation outside-traps: the option does not start where the data's trap region says,
    and the region comes back from the discovery cache (saved with the option) unchanged."""
    from covering.cache import DiscoveryCache
    from covering.config import DDPGConfig, EigenConfig, PointDiscoveryConfig
    from covering.point_discovery import discover_point_options
    from covering.traps import TrapRegion

    kwargs = {"discovery": PointDiscoveryConfig(episodes=3, steps=200, max_option_steps=30,
                                                action_repeat=10, initiation="outside-traps",
                                                traps="unrewarded", trap_clusters=12,
                                                trap_dwell=20),
              "eigen": EigenConfig(eta=1.0, hidden=(8,), train_steps=20, batch_size=64),
              "ddpg": DDPGConfig(actor_hidden=(8,), critic_hidden=(8, 8), batch_size=16,
                                 train_steps=10), "seed": 3, "observe_block": True}
    cache = DiscoveryCache(tmp_path / "cache")
    (built,) = discover_point_options(1, "fall", cache=cache, **kwargs)
    (read,) = discover_point_options(1, "fall", cache=cache, **kwargs)
    assert cache.misses == 1 and cache.hits == 1
    region = built.option.avoid
    assert isinstance(region, TrapRegion) and isinstance(read.option.avoid, TrapRegion)
    for field in ("mean", "scale", "centres", "trapped"):
        np.testing.assert_array_equal(getattr(read.option.avoid, field), getattr(region, field))
    assert read.option.avoid.columns == region.columns
    states = sample_point("fall", 2, 100, np.random.default_rng(4), observe_block=True,
                          action_repeat=10).obs
    inside = region(states)
    assert inside.any() and not inside.all()   # (a region of this tiny data, not the chasm)
    expected = ~built.option.termination(states) & ~inside
    np.testing.assert_array_equal(built.option.initiation(states), expected)
    np.testing.assert_array_equal(read.option.initiation(states), expected)


def test_later_k_sets_the_percentile_of_the_options_after_the_first_only():
    """discovery.later_k: option 1 keeps k (the same option as without it), option 2's set is
    the later_k-th percentile of the same f on the same data, so a subset of the k-th."""
    from covering.config import DDPGConfig, EigenConfig, PointDiscoveryConfig
    from covering.point_discovery import discover_point_options

    def discover(**later):
        return discover_point_options(
            2, "fall", discovery=PointDiscoveryConfig(episodes=3, steps=200, max_option_steps=30,
                                                      action_repeat=10, **later),
            eigen=EigenConfig(eta=1.0, hidden=(8,), train_steps=20, batch_size=64),
            ddpg=DDPGConfig(actor_hidden=(8,), critic_hidden=(8, 8), batch_size=16,
                            train_steps=10), seed=3, observe_block=True)

    alike, later = discover(), discover(later_k=2.0)
    assert [d.option.k for d in alike] == [10.0, 10.0]
    assert [d.option.k for d in later] == [10.0, 2.0]
    assert later[0].option.threshold == alike[0].option.threshold
    assert later[1].option.threshold < alike[1].option.threshold
    states = sample_point("fall", 2, 100, np.random.default_rng(4), observe_block=True,
                          action_repeat=10).obs
    small, large = later[1].option.termination(states), alike[1].option.termination(states)
    assert not (small & ~large).any() and small.sum() < large.sum()


@pytest.mark.parametrize("later_k", [100.5, float("nan")])
def test_a_later_k_outside_the_percentiles_is_refused(later_k):
    from covering.config import ConfigError, PointDiscoveryConfig

    with pytest.raises(ConfigError, match=r"later_k must be in \[0, 100\] \(negative: k\)"):
        PointDiscoveryConfig(later_k=later_k)
    assert PointDiscoveryConfig(later_k=-1.0).for_option(1).k == 10.0


def test_for_option_leaves_the_first_option_alone_and_sets_the_later_ones():
    from covering.config import PointDiscoveryConfig

    config = PointDiscoveryConfig(later_k=0.5, later_f_inputs="position", later_orient="distant",
                                  later_data="outside-traps")
    assert tuple(config.for_option(0)) == (10.0, "without-time", "away", "all")
    assert tuple(config.for_option(2)) == (0.5, "position", "distant", "outside-traps")
    assert tuple(PointDiscoveryConfig().for_option(1)) == (10.0, "without-time", "away", "all")
    first = PointDiscoveryConfig(first_data="outside-traps")
    assert first.for_option(0).data == "outside-traps" and first.for_option(1).data == "all"
    assert first.finds_traps(0) and not first.finds_traps(1)


def assert_beta_outside_traps(found, config, index: int, seed: int = 3) -> None:
    """Option `index` of `found` (discovered with `config` from `seed` in PointFall): its beta'
    is the k-th percentile of f over the states outside its data's traps (found with the
    option's first policy draw), not over all of them."""
    from covering.options import percentile_threshold, trapped_states
    from covering.point_discovery import discovery_traps, option_data

    data = option_data("fall", tuple(d.option for d in found[:index]), config,
                       np.random.default_rng([seed, 7, index]), seed=seed, index=index,
                       observe_block=True)
    first_draw = np.random.default_rng([seed, 8, index]).integers(2**31)   # the policy's
    trapped = discovery_traps(data, config, np.random.default_rng(first_draw))
    outside = ~trapped_states(trapped, data.continues)
    assert 0 < (~outside).sum() < data.size
    f_s = found[index].eigenfunction(data.obs)
    assert found[index].option.threshold == percentile_threshold(f_s[outside], 10.0)
    assert found[index].option.threshold != percentile_threshold(f_s, 10.0)


def discover_tiny_fall(config, n_options: int):
    from covering.config import DDPGConfig, EigenConfig
    from covering.point_discovery import discover_point_options

    return discover_point_options(
        n_options, "fall", discovery=config,
        eigen=EigenConfig(eta=1.0, hidden=(8,), train_steps=20, batch_size=64),
        ddpg=DDPGConfig(actor_hidden=(8,), critic_hidden=(8, 8), batch_size=16, train_steps=10),
        seed=3, observe_block=True)


def tiny_trap_discovery(**settings):
    from covering.config import PointDiscoveryConfig

    return PointDiscoveryConfig(episodes=3, steps=200, max_option_steps=30, action_repeat=10,
                                trap_clusters=12, trap_dwell=20, **settings)


def test_later_options_made_outside_traps_take_beta_from_the_states_outside_them():
    """later_data outside-traps: option 2's f reads later_f_inputs, and beta' is the k-th
    percentile of f over the states outside the data's traps (found with the option's first
    policy draw), not over all of them; option 1 is the option made without the settings."""
    config = tiny_trap_discovery(later_f_inputs="position", later_data="outside-traps")
    plain, later = discover_tiny_fall(tiny_trap_discovery(), 2), discover_tiny_fall(config, 2)
    assert later[0].option.threshold == plain[0].option.threshold
    assert later[0].eigenfunction.columns != (0, 1) and later[1].eigenfunction.columns == (0, 1)
    assert_beta_outside_traps(later, config, 1)


def test_first_data_outside_traps_takes_option_1s_beta_from_the_states_outside_them():
    """first_data outside-traps: option 1's beta' is the k-th percentile of f over the states
    outside its data's traps (found with the option's first policy draw), and f is learned
    there, not on all the data (same samples and seed); a bad choice, or one with the
    pseudo-reward, is refused in one line."""
    from covering.config import ConfigError, PointDiscoveryConfig

    config = tiny_trap_discovery(first_data="outside-traps")
    (plain,), found = discover_tiny_fall(tiny_trap_discovery(), 1), discover_tiny_fall(config, 1)
    assert_beta_outside_traps(found, config, 0)
    obs = sample_point("fall", 1, 50, np.random.default_rng(0), observe_block=True).obs
    assert not np.allclose(found[0].eigenfunction(obs), plain.eigenfunction(obs))   # f too
    with pytest.raises(ConfigError, match="first_data must be one of"):
        PointDiscoveryConfig(first_data="some")
    with pytest.raises(ConfigError, match="first_data outside-traps changes the goal reward"):
        PointDiscoveryConfig(first_data="outside-traps", option_reward="pseudo")


def test_the_first_option_is_cached_once_for_any_later_settings(tmp_path):
    from covering.cache import DiscoveryCache
    from covering.config import DDPGConfig, EigenConfig, PointDiscoveryConfig
    from covering.point_discovery import discover_point_options

    cache = DiscoveryCache(tmp_path / "cache")
    for later in ({}, {"later_k": 2.0, "later_f_inputs": "position"}):
        discover_point_options(
            2, "fall", discovery=PointDiscoveryConfig(episodes=2, steps=100, max_option_steps=30,
                                                      action_repeat=10, **later),
            eigen=EigenConfig(eta=1.0, hidden=(8,), train_steps=20, batch_size=64),
            ddpg=DDPGConfig(actor_hidden=(8,), critic_hidden=(8, 8), batch_size=16,
                            train_steps=10), seed=3, observe_block=True, cache=cache)
    assert (cache.hits, cache.misses) == (1, 3)   # option 1 once, option 2 per setting


def test_later_options_restarted_at_traps_sample_the_same_steps_in_more_episodes():
    """later_restart traps: option 2's data is a second sample of the same steps whose episodes
    end in the traps of the first (`sample_env(restart=)`); option 1 is unchanged."""
    import re

    from covering.config import ConfigError, DDPGConfig, EigenConfig, PointDiscoveryConfig
    from covering.point_discovery import discover_point_options

    def discover(**later):
        messages = []
        found = discover_point_options(
            2, "fall", discovery=PointDiscoveryConfig(
                episodes=3, steps=200, max_option_steps=30, action_repeat=10, trap_clusters=12,
                trap_dwell=20, **later),
            eigen=EigenConfig(eta=1.0, hidden=(8,), train_steps=20, batch_size=64),
            ddpg=DDPGConfig(actor_hidden=(8,), critic_hidden=(8, 8), batch_size=16,
                            train_steps=10), seed=3, observe_block=True, log=messages.append)
        return found, messages

    (plain, _), (restarted, messages) = discover(), discover(later_restart="traps")
    assert restarted[0].option.threshold == plain[0].option.threshold
    assert restarted[1].data_size == 3 * 200 and plain[1].data_size <= 3 * 200
    (line,) = [m for m in messages if "restarted there" in m]
    clusters, first, second = map(int, re.search(
        r"(\d+) trap clusters in the first sample \((\d+) episodes\); the second, restarted "
        r"there: (\d+) episodes", line).groups())
    assert clusters > 0 and first == 3 and second > first
    assert restarted[1].option.threshold != plain[1].option.threshold
    with pytest.raises(ConfigError, match="later_restart must be one of"):
        PointDiscoveryConfig(later_restart="always")


def test_policy_fits_keep_the_option_with_the_best_score_and_the_first_fit_is_the_single_one():
    """fits 3: three DDPG fits, the kept one the first with the highest score; the first fit
    is the one fits 1 gives (same generator), so one fit is Algorithm 1 unchanged."""
    from covering.config import DDPGConfig, EigenConfig, PointDiscoveryConfig
    from covering.point_discovery import point_option

    data = sample_point("maze", 3, 200, np.random.default_rng(4))
    settings = {"discovery": PointDiscoveryConfig(episodes=3, steps=200, max_option_steps=30),
                "eigen": EigenConfig(eta=1.0, hidden=(8,), train_steps=20, batch_size=64),
                "ddpg": DDPGConfig(actor_hidden=(8,), critic_hidden=(8, 8), batch_size=16,
                                   train_steps=10)}
    scored = []

    def score(option):   # the second fit scores best, the third ties it
        scored.append(option)
        return [0, 2, 2][len(scored) - 1]

    def build(fits, score=None):
        return point_option(data, settings["discovery"], settings["eigen"], settings["ddpg"],
                            np.random.default_rng(1), np.random.default_rng(2), 0, 0.0,
                            fits=fits, score=score).option

    single, kept = build(1), build(3, score)
    states = data.obs[:50]
    assert len(scored) == 3 and kept is scored[1]
    np.testing.assert_array_equal(scored[0].policy(states), single.policy(states))
    assert not np.array_equal(scored[1].policy(states), single.policy(states))
    assert kept.threshold == single.threshold   # one f, one set: only the policy differs
    with pytest.raises(ValueError, match="need a score"):
        build(2)


def test_first_policy_fits_choose_option_1_by_arrivals_from_the_start():
    """discovery.first_policy_fits 2: option 1's two fits are scored by their arrivals without
    falling in 20 tries from the start (logged), option 2 is fitted once."""
    import re

    from covering.config import ConfigError, DDPGConfig, EigenConfig, PointDiscoveryConfig
    from covering.point_discovery import discover_point_options

    messages = []
    discover_point_options(
        2, "fall", discovery=PointDiscoveryConfig(episodes=3, steps=200, max_option_steps=30,
                                                  first_policy_fits=2),
        eigen=EigenConfig(eta=1.0, hidden=(8,), train_steps=20, batch_size=64),
        ddpg=DDPGConfig(actor_hidden=(8,), critic_hidden=(8, 8), batch_size=16, train_steps=10),
        seed=3, observe_block=True, log=messages.append)
    (line,) = [m for m in messages if "policy fits" in m]
    first, second, kept = map(int, re.search(
        r"option 1: 2 policy fits score \[(\d+), (\d+)\], fit (\d) kept", line).groups())
    assert 0 <= first <= 20 and 0 <= second <= 20
    assert kept == (2 if second > first else 1)
    with pytest.raises(ConfigError, match="first_policy_fits must be at least 1"):
        PointDiscoveryConfig(first_policy_fits=0)


def test_later_ends_both_makes_option_3_the_other_end_of_option_2():
    """later_ends both: option 3 is option 2's f flipped, over option 2's data (the same size),
    its set at the other end; options 1 and 2 are those of later_ends one."""
    from covering.config import ConfigError, DDPGConfig, EigenConfig, PointDiscoveryConfig
    from covering.config.point import PointRunConfig
    from covering.point_discovery import discover_point_options

    def discover(later_ends):
        return discover_point_options(
            3, "fall", discovery=PointDiscoveryConfig(
                episodes=3, steps=200, max_option_steps=30, action_repeat=10, trap_clusters=12,
                trap_dwell=20, later_data="outside-traps", later_ends=later_ends),
            eigen=EigenConfig(eta=1.0, hidden=(8,), train_steps=20, batch_size=64),
            ddpg=DDPGConfig(actor_hidden=(8,), critic_hidden=(8, 8), batch_size=16,
                            train_steps=10), seed=3, observe_block=True)

    one, both = discover("one"), discover("both")
    states = sample_point("fall", 2, 100, np.random.default_rng(9), observe_block=True).obs
    for i in (0, 1):
        assert both[i].option.threshold == one[i].option.threshold
    np.testing.assert_allclose(both[2].eigenfunction(states), -both[1].eigenfunction(states))
    assert both[2].data_size == both[1].data_size
    ends = [both[i].option.termination(states) for i in (1, 2)]
    assert not (ends[0] & ends[1]).any()   # the two ends of one f do not meet
    assert PointDiscoveryConfig(later_ends="both").other_end(2)
    assert not PointDiscoveryConfig(later_ends="both").other_end(1)
    assert not PointDiscoveryConfig().other_end(2)
    with pytest.raises(ConfigError, match="offline only"):
        PointRunConfig(method="dco-online", discovery=PointDiscoveryConfig(later_ends="both"))


def test_an_opening_option_runs_first_in_every_episode():
    """sample_point(opening=): each episode runs the option (east to x > 6) before the random
    walk, so every episode gets past x = 6, which 4 random walks of 300 steps never do; the
    first action of each episode is the option's."""
    from covering.options import segment_starts

    option = east_option(300)
    alone = sample_point("maze", 4, 300, np.random.default_rng(0))
    opened = sample_point("maze", 4, 300, np.random.default_rng(0), opening=(option,))
    starts = segment_starts(opened)
    assert len(starts) == 4 and alone.next_obs[:, 0].max() < 6
    ends = np.append(starts[1:], opened.size)
    assert all(opened.next_obs[a:b, 0].max() > 6 for a, b in zip(starts, ends, strict=True))
    np.testing.assert_allclose(opened.action[starts], east(opened.obs[starts]))


def test_opening_options_run_in_turn():
    """sample_point(opening=(to 3, to 6)): the second runs from where the first stopped, so
    the step after an episode first gets past x = 3 is the second option's (east), not a
    random primitive; and every episode then gets past x = 6."""
    from covering.options import Option, segment_starts

    to_3 = Option(initiation=lambda obs: obs[:, 0] <= 3, termination=lambda obs: obs[:, 0] > 3,
                  policy=east, threshold=3.0, max_steps=300)
    opened = sample_point("maze", 3, 300, np.random.default_rng(1),
                          opening=(to_3, east_option(300)))
    starts = segment_starts(opened)
    ends = np.append(starts[1:], opened.size)
    for a, b in zip(starts, ends, strict=True):
        past_3 = a + int(np.argmax(opened.obs[a:b, 0] > 3))
        assert opened.obs[past_3 - 1, 0] <= 3 < opened.obs[past_3, 0]
        np.testing.assert_allclose(opened.action[past_3], east(opened.obs[past_3:past_3 + 1])[0])
        assert opened.next_obs[a:b, 0].max() > 6


def test_later_opening_and_walk_choose_what_option_2s_episodes_run():
    """later_opening: none runs nothing first, previous the last option, all each in turn;
    later_walk primitives samples option 2's data as the primitives-only walk, options (the
    default) with the options so far; the first option's data is never changed."""
    import dataclasses

    from covering.config import ConfigError, PointDiscoveryConfig
    from covering.config.point import PointRunConfig
    from covering.point_discovery import option_data

    a, b = east_option(50), east_option(60)
    assert PointDiscoveryConfig().opening((a, b)) == ()
    assert PointDiscoveryConfig(later_opening="previous").opening((a, b)) == (b,)
    assert PointDiscoveryConfig(later_opening="all").opening((a, b)) == (a, b)
    settings = PointDiscoveryConfig(episodes=2, steps=120)

    def data(discovery, index=1):
        return option_data("maze", (a,), discovery, np.random.default_rng(4), seed=0,
                           index=index, observe_block=False)

    alone = sample_point("maze", 2, 120, np.random.default_rng(4))
    primitives = data(dataclasses.replace(settings, later_walk="primitives"))
    np.testing.assert_array_equal(primitives.obs, alone.obs)
    assert not np.array_equal(data(settings).obs, alone.obs)
    np.testing.assert_array_equal(
        data(dataclasses.replace(settings, later_walk="primitives", later_opening="previous"),
             index=0).obs, data(settings, index=0).obs)
    with pytest.raises(ConfigError, match="offline only"):
        PointRunConfig(method="dco-online",
                       discovery=PointDiscoveryConfig(later_walk="primitives"))
    with pytest.raises(ConfigError, match="later_walk must be one of"):
        PointDiscoveryConfig(later_walk="none")


def test_latest_untrapped_needs_the_traps_found():
    """orient latest-untrapped compares sets outside the data's traps: refused in one line
    where no traps are found, accepted where they are."""
    from covering.config import ConfigError, PointDiscoveryConfig

    for settings in ({"orient": "latest-untrapped"}, {"later_orient": "latest-untrapped"}):
        with pytest.raises(ConfigError, match="latest-untrapped compares sets outside"):
            PointDiscoveryConfig(**settings)
    assert PointDiscoveryConfig(orient="latest-untrapped", traps="unrewarded").finds_traps(0)
    assert PointDiscoveryConfig(later_orient="latest-untrapped",
                                later_data="outside-traps").finds_traps(1)


def test_later_opening_previous_opens_option_2s_episodes_with_option_1():
    """later_opening previous changes option 2's data only (option 1 is the same); online
    discovery refuses it in one line."""
    from covering.config import ConfigError, DDPGConfig, EigenConfig, PointDiscoveryConfig
    from covering.config.point import PointRunConfig
    from covering.point_discovery import discover_point_options

    def discover(opening):
        return discover_point_options(
            2, "maze", discovery=PointDiscoveryConfig(episodes=3, steps=200, max_option_steps=30,
                                                      later_opening=opening),
            eigen=EigenConfig(eta=1.0, hidden=(8,), train_steps=20, batch_size=64),
            ddpg=DDPGConfig(actor_hidden=(8,), critic_hidden=(8, 8), batch_size=16,
                            train_steps=10), seed=3)

    plain, opened = discover("none"), discover("previous")
    assert opened[0].option.threshold == plain[0].option.threshold
    assert opened[1].option.threshold != plain[1].option.threshold
    with pytest.raises(ConfigError, match="offline only"):
        PointRunConfig(method="dco-online",
                       discovery=PointDiscoveryConfig(later_opening="previous"))
    with pytest.raises(ConfigError, match="later_opening must be one of"):
        PointDiscoveryConfig(later_opening="first")
