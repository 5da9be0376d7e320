"""Tests for covering.envs.grid: the Gymnasium grid world `covering/Grid-v0`."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import covering  # noqa: F401  (registers covering/Grid-v0)
from covering.envs import MapError, load_map, parse_map
from covering.envs.grid import IMAGE_AGENT, IMAGE_FREE, IMAGE_WALL, GridEnv, cell_observations

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3

# 2 x 3:   "S- "   free 0:(0,0)S 1:(0,1) 2:(0,2)
#          "X-G"   free 3:(1,1)  4:(1,2)G; wall (1,0)
SMALL = "S- \nX-G\n"
# xy = (col / (width - 1), row / (height - 1)) = (col / 2, row / 1)
SMALL_XY = [(0.0, 0.0), (0.5, 0.0), (1.0, 0.0), (0.5, 1.0), (1.0, 1.0)]


def _small_env(**kwargs) -> GridEnv:
    return GridEnv(map=parse_map(SMALL, name="small"), **kwargs)


def _check_env_strict(env: gym.Env) -> None:
    """check_env, with any warning it raises counted as a failure."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env)


# --- Gymnasium API -----------------------------------------------------------------------------


@pytest.mark.parametrize("start", ["fixed", "uniform"])
@pytest.mark.parametrize("obs", ["xy", "onehot", "image"])
def test_check_env_on_registered_env(obs, start):
    env = gym.make("covering/Grid-v0", map="fourroom", obs=obs, start=start)
    _check_env_strict(env.unwrapped)


@pytest.mark.parametrize("render_mode", ["rgb_array", "ansi"])
def test_check_env_with_render_modes(render_mode):
    env = gym.make("covering/Grid-v0", map="tworoom", render_mode=render_mode)
    _check_env_strict(env.unwrapped)


def test_check_env_on_map_without_goal_and_user_map():
    _check_env_strict(gym.make("covering/Grid-v0", map="GridMaze-19").unwrapped)
    _check_env_strict(gym.make("covering/Grid-v0", map=parse_map(SMALL), obs="onehot").unwrapped)


def test_make_accepts_a_map_path(tmp_path):
    path = tmp_path / "small.txt"
    path.write_text(SMALL)
    env = gym.make("covering/Grid-v0", map=str(path)).unwrapped
    assert env.grid.name == "small"
    assert env.grid.n_states == 5


# --- observations ------------------------------------------------------------------------------


@pytest.mark.parametrize("obs, shape, dtype, high", [
    ("xy", (2,), np.float32, 1.0),
    ("onehot", (104,), np.float32, 1.0),
    ("image", (11, 11, 1), np.uint8, 255),
])
def test_observation_space_shape_dtype_bounds(obs, shape, dtype, high):
    env = gym.make("covering/Grid-v0", map="fourroom", obs=obs).unwrapped
    space = env.observation_space
    assert isinstance(space, gym.spaces.Box)
    assert space.shape == shape and space.dtype == dtype
    assert np.all(space.low == 0) and np.all(space.high == high)
    assert env.action_space == gym.spaces.Discrete(4)
    table = cell_observations(env.grid, obs)
    assert table.shape == (104, *shape) and table.dtype == dtype
    assert all(space.contains(o) for o in table)
    first, _ = env.reset(seed=0)
    assert first.shape == shape and first.dtype == dtype
    np.testing.assert_array_equal(first, table[env.grid.starts[0]])


def test_xy_observations_by_hand():
    np.testing.assert_allclose(cell_observations(parse_map(SMALL), "xy"), SMALL_XY)
    env = _small_env()
    for i, (r, c) in enumerate([(0, 0), (0, 1), (0, 2), (1, 1), (1, 2)]):
        obs, info = env.reset(options={"cell": (r, c)})
        np.testing.assert_allclose(obs, SMALL_XY[i])
        assert info == {"cell": i, "pos": (r, c)}


def test_xy_on_single_row_and_column_maps():
    # A width or height of 1 gives 0 on that axis instead of dividing by zero.
    np.testing.assert_allclose(cell_observations(parse_map("---\n"), "xy"),
                               [(0, 0), (0.5, 0), (1, 0)])
    np.testing.assert_allclose(cell_observations(parse_map("-\n-\n"), "xy"), [(0, 0), (0, 1)])


def test_onehot_and_image_observations_by_hand():
    grid = parse_map(SMALL)
    np.testing.assert_array_equal(cell_observations(grid, "onehot"), np.eye(5))
    images = cell_observations(grid, "image")
    assert images.shape == (5, 2, 3, 1)
    free, wall, agent = IMAGE_FREE, IMAGE_WALL, IMAGE_AGENT
    assert (wall, free, agent) == (0, 128, 255)
    # Agent on cell 3 = (1,1).
    np.testing.assert_array_equal(images[3, ..., 0], [[free, free, free], [wall, agent, free]])
    assert np.all((images == agent).sum(axis=(1, 2, 3)) == 1)


def test_unknown_obs_start_or_render_mode_raise():
    with pytest.raises(MapError, match="unknown observation kind 'pixels'"):
        _small_env(obs="pixels")
    with pytest.raises(MapError, match="unknown start 'random'"):
        _small_env(start="random")
    with pytest.raises(MapError, match="unknown render_mode 'human'"):
        _small_env(render_mode="human")


# --- reset and step ----------------------------------------------------------------------------


def test_reset_fixed_uses_map_start():
    env = gym.make("covering/Grid-v0", map="tworoom").unwrapped
    _, info = env.reset(seed=1)
    assert info["pos"] == (0, 7)          # tworoom marks 'a' at the end of the first row


def test_reset_with_cell_option():
    env = gym.make("covering/Grid-v0", map="fourroom", start="uniform").unwrapped
    obs, info = env.reset(seed=0, options={"cell": (2, 5)})
    assert info["pos"] == (2, 5)
    assert info["cell"] == env.grid.index_of(2, 5)
    np.testing.assert_allclose(obs, [0.5, 0.2])          # (col / 10, row / 10)
    with pytest.raises(MapError, match=r"cell \(0, 5\) is not a free cell"):
        env.reset(options={"cell": (0, 5)})              # a 'w' in fourroom
    with pytest.raises(MapError, match="not a free cell"):
        env.reset(options={"cell": (11, 0)})             # off the map


def test_step_to_goal_rewards_and_terminates():
    env = _small_env()
    env.reset()
    assert env.step(RIGHT)[1:4] == (0.0, False, False)
    assert env.step(RIGHT)[1:4] == (0.0, False, False)
    obs, reward, terminated, truncated, info = env.step(DOWN)
    np.testing.assert_allclose(obs, SMALL_XY[4])
    assert (reward, terminated, truncated) == (1.0, True, False)
    assert info == {"cell": 4, "pos": (1, 2)}


def test_goal_and_step_rewards_add():
    env = _small_env(goal_reward=5.0, step_reward=-0.5)
    env.reset(options={"cell": (1, 1)})
    _, reward, terminated, _, _ = env.step(RIGHT)
    assert (reward, terminated) == (4.5, True)
    env.reset()
    assert env.step(RIGHT)[1] == -0.5


def test_goal_without_termination():
    env = _small_env(terminate_at_goal=False)
    env.reset(options={"cell": (0, 2)})
    _, reward, terminated, truncated, _ = env.step(DOWN)
    assert (reward, terminated, truncated) == (1.0, False, False)


@pytest.mark.parametrize("action", [UP, LEFT, DOWN])
def test_blocked_moves_stay(action):
    # From (0,0): up and left leave the map, down is the wall at (1,0).
    env = _small_env()
    obs0, _ = env.reset()
    obs, reward, terminated, truncated, info = env.step(action)
    np.testing.assert_array_equal(obs, obs0)
    assert (reward, terminated, truncated, info["pos"]) == (0.0, False, False, (0, 0))


def test_step_follows_next_cell_table():
    env = gym.make("covering/Grid-v0", map="fourroom", obs="onehot").unwrapped
    grid = env.grid
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    cell = grid.starts[0]
    for a in rng.integers(4, size=300):
        obs, _, terminated, _, info = env.step(int(a))
        cell = int(grid.next_cell[cell, a])
        assert info["cell"] == cell and obs.argmax() == cell
        if terminated:
            cell = env.reset()[1]["cell"]


def test_numpy_integer_actions_are_accepted():
    env = _small_env()
    env.reset()
    assert env.step(np.int64(RIGHT))[4]["pos"] == (0, 1)
    assert env.step(np.array(RIGHT))[4]["pos"] == (0, 2)


@pytest.mark.parametrize("action", [4, -1, 1.5, "up", None])
def test_invalid_action_raises(action):
    env = _small_env()
    env.reset()
    with pytest.raises(ValueError, match=r"is not in Discrete\(4\)"):
        env.step(action)


def test_uniform_starts_are_seeded():
    def starts(seed):
        env = gym.make("covering/Grid-v0", map="fourroom", start="uniform").unwrapped
        first = env.reset(seed=seed)[1]["cell"]
        return [first] + [env.reset()[1]["cell"] for _ in range(30)]

    assert starts(3) == starts(3)
    assert starts(3) != starts(4)


def test_uniform_starts_cover_every_cell_evenly():
    env = _small_env(start="uniform")
    env.reset(seed=0)
    counts = np.bincount([env.reset()[1]["cell"] for _ in range(5000)], minlength=5)
    np.testing.assert_allclose(counts / 5000, 0.2, atol=0.03)


def test_fixed_start_ignores_seed():
    env = gym.make("covering/Grid-v0", map="fourroom").unwrapped
    assert {env.reset(seed=s)[1]["cell"] for s in range(5)} == {env.grid.starts[0]}


# --- render ------------------------------------------------------------------------------------


def test_render_rgb_array_by_hand():
    env = _small_env(render_mode="rgb_array")
    env.reset()
    image = env.render()
    assert image.shape == (2 * 8, 3 * 8, 3) and image.dtype == np.uint8

    def block(r, c):
        return np.unique(image[8 * r:8 * r + 8, 8 * c:8 * c + 8].reshape(-1, 3), axis=0).tolist()

    assert block(0, 0) == [[30, 30, 220]]      # agent
    assert block(0, 1) == [[255, 255, 255]]    # free
    assert block(1, 0) == [[0, 0, 0]]          # wall
    assert block(1, 2) == [[220, 30, 30]]      # goal
    env.step(RIGHT)
    assert env.render()[0:8, 8:16].reshape(-1, 3).tolist()[0] == [30, 30, 220]
    assert env.render()[0:8, 0:8].reshape(-1, 3).tolist()[0] == [255, 255, 255]


def test_render_ansi_by_hand():
    env = _small_env(render_mode="ansi")
    env.reset()
    assert env.render() == "@  \nX G\n"
    env.step(RIGHT)
    assert env.render() == "S@ \nX G\n"
    text = gym.make("covering/Grid-v0", map="fourroom", render_mode="ansi")
    text.reset()
    assert "@" in text.render()


def test_render_without_mode_returns_none():
    env = _small_env()
    env.reset()
    assert env.render() is None


# --- pickling and time limits ------------------------------------------------------------------


def test_pickled_env_steps_the_same():
    env = gym.make("covering/Grid-v0", map="fourroom", start="uniform", obs="image").unwrapped
    env.reset(seed=11)
    for a in (RIGHT, DOWN, DOWN):
        env.step(a)
    copy = pickle.loads(pickle.dumps(env))
    assert copy.cell == env.cell
    actions = np.random.default_rng(0).integers(4, size=50)
    for a in actions:
        out, out_copy = env.step(int(a)), copy.step(int(a))
        np.testing.assert_array_equal(out[0], out_copy[0])
        assert out[1:] == out_copy[1:]
    # The random generator travels too: unseeded resets agree.
    for _ in range(5):
        assert env.reset()[1] == copy.reset()[1]


def test_pickled_made_env_with_wrappers():
    env = gym.make("covering/Grid-v0", map="tworoom", max_episode_steps=10)
    env.reset(seed=0)
    copy = pickle.loads(pickle.dumps(env))
    for a in (LEFT, LEFT, DOWN):
        assert env.step(a)[4] == copy.step(a)[4]


def test_max_episode_steps_truncates_at_five():
    env = gym.make("covering/Grid-v0", map="fourroom", max_episode_steps=5)
    env.reset(seed=0)
    flags = [env.step(UP)[2:4] for _ in range(5)]       # up from (0,0) stays put
    assert flags == [(False, False)] * 4 + [(False, True)]


def test_env_accepts_a_gridmap_object():
    grid = load_map("fourroom")
    env = GridEnv(map=grid)
    assert env.grid is grid
