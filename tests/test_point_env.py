"""The MuJoCo point tasks, pinned down by scripted controllers rather than learners: a waypoint
controller reaches every goal (PointPush: the block moved sideways first; PointFall: the block
pushed into the chasm first), the greedy dense-reward controller fails in all three (in
PointFall it ends in the chasm, for good); walls stop the robot at full speed; the block moves
only by contact; plus `check_env`, layouts by hand, determinism, pickling, images and bad input.
"""

import math
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import covering  # noqa: F401  (registers the ids)
from covering.envs.point import render
from covering.envs.point.env import GOAL_REWARD, PointEnv
from covering.envs.point.layouts import GOAL_RADIUS, LAYOUTS, Layout, LayoutError
from covering.envs.point.waypoints import follow, toward

IDS = {"maze": "covering/PointMaze-v0", "push": "covering/PointPush-v0",
       "fall": "covering/PointFall-v0"}
WAYPOINTS = {
    "maze": [(8, 0), (8, 8), (0, 8)],                                 # round the U
    "push": [(-4, 0), (-4, 4), (1.6, 4), (0, 4), (0, 8), (0, 9.5)],   # block pushed east first
    "fall": [(4, 0), (4, 1), (4, 5.6), (4, 12), (0, 12.5)],           # block into the chasm
}


def drive(env, waypoints, seed: int, steps: int = 2000):
    """Follow `waypoints` from a reset (the last one is held); returns the step the goal was
    reached (None if never) and the infos of every step."""
    obs, _ = env.reset(seed=seed)
    reached, infos = follow(env, obs, waypoints, steps)
    if reached is not None:
        assert infos[-1]["goal_reached"] and infos[-1]["reward"] == GOAL_REWARD
    return reached, infos


# --- layouts by hand -------------------------------------------------------------------------


def test_the_waypoint_controller_by_hand():
    obs = np.zeros(7)                                   # at the origin, facing +x
    action, distance = toward(obs, (3, 4))              # 0.927 rad to the left: turn only
    assert distance == pytest.approx(5) and action[0] == 0 and action[1] == pytest.approx(0.25)
    action, _ = toward(obs, (2, 0.2))                   # 0.0997 rad: within 0.3, so move
    assert action[0] == 1 and action[1] == pytest.approx(math.atan2(0.2, 2))
    obs[2] = math.pi - 0.1                              # facing -x: the bearing wraps round
    action, _ = toward(obs, (-1, -0.1))                 # 0.1 + 0.0997 rad to the left
    assert action[0] == 1 and action[1] == pytest.approx(0.1 + math.atan2(0.1, 1), abs=1e-9)


def test_cell_centres_put_the_start_at_the_origin():
    maze = LAYOUTS["maze"]
    assert maze.start_cell == (1, 1) and maze.centre(1, 1) == (0.0, 0.0)
    assert maze.centre(3, 1) == (0.0, 8.0) and maze.centre(1, 3) == (8.0, 0.0)
    np.testing.assert_array_equal(maze.cell_of(np.array([[0.0, 0.0], [8.4, 7.9], [-1.9, 1.9]])),
                                  [[1, 1], [3, 3], [1, 1]])


def test_max_goal_distance_by_hand():
    # PointMaze: the far corner of cell (1, 3) is (10, -2); the goal is (0, 8).
    assert LAYOUTS["maze"].max_goal_distance == pytest.approx(math.hypot(10, 10))
    # PointFall: the far corners of cell (1, 2), (6, -2), from the goal (0, 13.5).
    assert LAYOUTS["fall"].max_goal_distance == pytest.approx(math.hypot(6, 15.5))


@pytest.mark.parametrize("rows, kwargs, match", [
    (("111", "1r1", "11"), {}, "different lengths"),
    (("111", "1x1", "1r1"), {}, r"unknown cell characters \['x'\]"),
    (("111", "1r1", "1r1"), {}, "exactly one start 'r', got 2"),
    (("111", "1rB", "111"), {}, "1 blocks 'B' and block axes ''"),
    (("111", "1rC", "111"), {}, "chasm cells 'C' but is not elevated"),
])
def test_bad_layouts_are_refused(rows, kwargs, match):
    with pytest.raises(LayoutError, match=match):
        Layout("bad", rows, goal=(0.0, 0.0), **kwargs)


# --- scripted controllers --------------------------------------------------------------------


@pytest.mark.parametrize("task", list(WAYPOINTS))
@pytest.mark.parametrize("seed", [0, 1])
def test_a_waypoint_controller_reaches_every_goal(task, seed):
    env = PointEnv(task, observe_block=task != "maze")
    reached, infos = drive(env, WAYPOINTS[task], seed)
    assert reached is not None and reached < 400
    assert not any(info["fell"] for info in infos)
    final = infos[-1]["xy"]
    assert np.linalg.norm(final - np.asarray(env.layout.goal)) <= GOAL_RADIUS
    if task == "push":   # the block went sideways, out of the corridor to the goal
        assert env.block_position[0] > 3.5 and env.block_position[1] == pytest.approx(4, abs=0.1)
    if task == "fall":   # the block dropped into the chasm: its top is level with the platforms
        top = env.block_position[2] + 0.25 * env.layout.cell_size
        assert env.block_position[1] > 6 + 0.45 * env.layout.cell_size - 0.05
        assert top == pytest.approx(env.layout.platform_height, abs=0.01)


@pytest.mark.parametrize("task", list(WAYPOINTS))
def test_the_greedy_controller_fails(task):
    env = PointEnv(task)
    reached, infos = drive(env, [env.layout.goal], seed=0, steps=1500)
    assert reached is None
    if task == "fall":   # into the chasm, and never out again
        first = next(t for t, info in enumerate(infos) if info["fell"])
        assert first < 200 and all(info["fell"] for info in infos[first:])
    else:
        assert not any(info["fell"] for info in infos)


def test_a_fallen_robot_never_climbs_out():
    env = PointEnv("fall")
    env.reset(seed=0)
    _, infos = drive(env, [env.layout.goal], seed=0, steps=300)
    assert infos[-1]["fell"]
    rng = np.random.default_rng(0)
    for _ in range(1500):   # full speed in every direction, turning at random
        _, _, terminated, _, info = env.step(np.array([1.0, rng.uniform(-0.25, 0.25)]))
        assert info["fell"] and not terminated


def _distance_to_walls(layout, xy: np.ndarray) -> float:
    """The distance from point `xy` to the nearest wall cell (a square of side s)."""
    half = layout.cell_size / 2
    gaps = [np.linalg.norm(np.maximum(np.abs(xy - layout.centre(i, j)) - half, 0.0))
            for i, j in layout.cells("1")]
    return min(gaps)


@pytest.mark.parametrize("heading", np.linspace(-math.pi, math.pi, 8, endpoint=False))
def test_walls_stop_the_robot_at_full_speed(heading):
    env = PointEnv("maze")
    env.reset(seed=0)
    env.data.qpos[env._heading] = heading
    for _ in range(200):   # into the wall ahead, then along it
        _, _, _, _, info = env.step(np.array([1.0, 0.0]))
        assert _distance_to_walls(env.layout, info["xy"]) >= 0.5 - 0.1


def test_the_block_moves_only_by_contact():
    env = PointEnv("push", observe_block=True)
    obs, _ = env.reset(seed=0)
    block = obs[7:].copy()
    for target in [(-4, 0), (-4, 0.5), (0, 0)]:   # about the start cell, never near the block
        for _ in range(100):
            obs, *_ = env.step(toward(obs, target)[0])
            np.testing.assert_array_equal(obs[7:], block)
    for _ in range(100):                           # straight at it: now it moves
        obs, *_ = env.step(toward(obs, (0, 6))[0])
    assert obs[8] > block[1] + 1.0


# --- the Gymnasium interface -----------------------------------------------------------------


@pytest.mark.parametrize("task, observe_block", [("maze", False), ("push", False),
                                                 ("push", True), ("fall", False),
                                                 ("fall", True)])
def test_check_env(task, observe_block):
    env = gym.make(IDS[task], observe_block=observe_block).unwrapped
    check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (10 if observe_block else 7,)


@pytest.mark.parametrize("task", IDS)
def test_registered_time_limit_is_2000_steps(task):
    env = gym.make(IDS[task])
    assert env.spec.max_episode_steps == 2000


@pytest.mark.parametrize("offset, reached", [(GOAL_RADIUS - 0.1, True), (GOAL_RADIUS + 0.1, False)])
def test_the_goal_counts_within_its_radius(offset, reached):
    """PointMaze's goal (0, 8) with the robot still, just inside and just outside the radius
    (east of it, in the free cell beside the goal's)."""
    env = PointEnv("maze")
    env.reset(seed=0, options={"xy": (LAYOUTS["maze"].goal[0] + offset, LAYOUTS["maze"].goal[1])})
    _, reward, terminated, truncated, info = env.step(np.zeros(2))
    assert info["goal_reached"] is reached and terminated is reached and not truncated
    dense = pytest.approx(-offset / LAYOUTS["maze"].max_goal_distance, abs=1e-3)
    assert reward == (GOAL_REWARD if reached else dense)


def test_reset_and_step_give_the_info_a_controller_needs():
    env = PointEnv("fall", observe_block=True)
    obs, info = env.reset(seed=3)
    assert set(info) == {"xy", "fell", "goal_reached"}
    np.testing.assert_array_equal(info["xy"], [0.0, 0.0])
    assert -math.pi <= obs[2] < math.pi and obs[6] == 0.0
    np.testing.assert_allclose(obs[7:], [4.0, 4.0, 3.0], atol=1e-3)   # block on its platform
    obs, reward, terminated, truncated, info = env.step(np.zeros(2))
    assert set(info) == {"xy", "fell", "goal_reached"} and not (terminated or truncated)
    assert obs[6] == pytest.approx(0.001)
    distance = np.linalg.norm(info["xy"] - np.asarray(env.layout.goal))
    assert reward == pytest.approx(-distance / env.layout.max_goal_distance)
    assert reward == pytest.approx(-13.5 / math.hypot(6, 15.5), abs=1e-6)


@pytest.mark.parametrize("task", IDS)
def test_same_seed_same_episode_and_the_heading_is_random(task):
    def episode(seed):
        env = PointEnv(task, observe_block=task != "maze")
        obs = [env.reset(seed=seed)[0]]
        rng = np.random.default_rng(seed)
        for _ in range(200):
            obs.append(env.step(env.action_space.low + rng.random(2) * (
                env.action_space.high - env.action_space.low))[0])
        return np.array(obs)

    np.testing.assert_array_equal(episode(5), episode(5))
    assert not np.array_equal(episode(5)[0], episode(6)[0])


def test_a_pickled_env_goes_on_exactly_as_the_original():
    env = PointEnv("fall", observe_block=True)
    drive(env, WAYPOINTS["fall"][:3], seed=0, steps=80)   # mid-push: contacts are active
    copy = pickle.loads(pickle.dumps(env))
    for t in range(50):
        action = np.array([1.0, 0.1 * math.sin(t)])
        a, b = env.step(action), copy.step(action)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1]


# --- images ----------------------------------------------------------------------------------


def test_state_drawing_shows_the_robot_the_block_and_the_goal():
    env = PointEnv("push", observe_block=True, render_mode="rgb_array", render_size=100,
                   renderer="state")
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (100, 100, 3) and image.dtype == np.uint8
    colours = {tuple(c) for c in image.reshape(-1, 3)}
    for name in ("wall", "free", "block", "goal", "robot", "arrow"):
        assert render.COLOURS[name] in colours, name
    # the maze is 5 x 5 cells of 4, 20 wide in 100 pixels: the start cell's centre (the robot)
    # is cell (1, 2), pixel column 2.5 * 5 = 50, row from the top 100 - 1.5 * 20 = 70
    assert tuple(image[70, 50]) == render.COLOURS["robot"]


def test_the_mujoco_renderer_or_a_clear_fallback():
    env = PointEnv("maze", render_mode="rgb_array", render_size=64)
    env.reset(seed=0)
    try:
        camera = render.MujocoCamera(env, 64)
    except Exception:
        with pytest.warns(UserWarning, match="drawing the state with numpy"):
            image = env.render()
        with pytest.raises(RuntimeError, match="needs an OpenGL context"):
            render.make_renderer(env, "mujoco", 64)
    else:
        image = camera(env)
        assert image.std() > 0   # a real picture, not a blank
        camera.close()
    assert image.shape == (64, 64, 3) and image.dtype == np.uint8
    env.close()


def test_auto_falls_back_to_the_state_drawing(monkeypatch):
    def no_context(*args):
        raise RuntimeError("no OpenGL")

    monkeypatch.setattr(render, "MujocoCamera", no_context)
    env = PointEnv("maze", render_mode="rgb_array", render_size=32)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="drawing the state"):
        image = env.render()
    assert image.shape == (32, 32, 3)


@pytest.mark.parametrize("platform, display, libraries, backend", [
    ("linux", None, {"EGL", "OSMesa"}, "egl"),
    ("linux", None, {"OSMesa"}, "osmesa"),
    ("linux", None, set(), None),          # neither: the state drawing
    ("linux", ":0", {"EGL"}, None),        # a screen: MuJoCo's own choice
    ("darwin", None, {"EGL"}, None),
])
def test_the_offscreen_backend_is_egl_else_osmesa(platform, display, libraries, backend):
    from covering.envs.point import offscreen_backend

    def find(name):
        return f"lib{name}.so" if name in libraries else None

    assert offscreen_backend(platform, display, find) == backend


# --- bad input -------------------------------------------------------------------------------


def test_bad_arguments_are_refused_in_one_line():
    with pytest.raises(ValueError, match="unknown point task 'ant'"):
        PointEnv("ant")
    with pytest.raises(ValueError, match="PointMaze has no block"):
        PointEnv("maze", observe_block=True)
    with pytest.raises(ValueError, match="render_mode must be None or 'rgb_array'"):
        PointEnv("maze", render_mode="human")


@pytest.mark.parametrize("action, match", [
    (np.zeros(3), "must be 2 numbers"),
    (np.zeros((2, 1)), "must be 2 numbers"),
    (np.array([1.5, 0.0]), "not in the action space"),
    (np.array([0.0, -0.3]), "not in the action space"),
    (np.array([np.nan, 0.0]), "not in the action space"),
    ("go", "must be 2 numbers"),
])
def test_actions_outside_the_space_are_refused(action, match):
    env = PointEnv("maze")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


def test_clearance_and_uniform_free_points_by_hand():
    maze = LAYOUTS["maze"]
    # the start cell (1, 1) spans [-2, 2]^2; the wall cell (0, 1) spans y in [-6, -2]
    np.testing.assert_allclose(maze.clearance(np.array([[0.0, 0.0], [0.0, -1.5], [4.0, 0.0]])),
                               [2.0, 0.5, 2.0])
    points = maze.sample_free(np.random.default_rng(0), 500, margin=0.5)
    assert points.shape == (500, 2) and (maze.clearance(points) >= 0.5).all()
    cells = {tuple(c) for c in maze.cell_of(points)}
    assert cells == set(maze.cells("0r"))   # every free cell gets starts


def test_reset_at_a_given_start():
    env = PointEnv("push", observe_block=True)
    obs, info = env.reset(seed=0, options={"xy": (-4.0, 4.0)})
    np.testing.assert_array_equal(obs[:2], [-4.0, 4.0])
    np.testing.assert_array_equal(info["xy"], [-4.0, 4.0])
    for bad, match in [((0.0, 4.0), "is not free"), ((0.0, -1.8), "is not free"),
                       ((np.nan, 0.0), "2 finite numbers"), ((1.0,), "2 finite numbers")]:
        with pytest.raises(ValueError, match=match):
            env.reset(seed=0, options={"xy": bad})
