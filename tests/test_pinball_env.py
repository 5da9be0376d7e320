"""Tests for covering.envs.pinball.env and .vector: `covering/Pinball-v0`, its variants and the
vector env over the batched kernel."""

import json
import pickle
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from benchmark_scripts import load_benchmark
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import covering  # noqa: F401  (registers the environments)
from covering.envs.pinball import bundled_configs, load_config, parse_config, step
from covering.envs.pinball.env import REWARD_SCHEMES, PinballEnv, RewardScheme
from covering.envs.pinball.vector import PinballVectorEnv

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT.parent / "shared" / "data" / "pinball" / "golden"
needs_golden = pytest.mark.skipif(not GOLDEN.is_dir(),
                                  reason=f"{GOLDEN} not found (shared/ beside the clone)")
PINBALL_IDS = sorted(k for k, spec in gym.registry.items()
                     if str(spec.entry_point).startswith("covering.envs.pinball"))
HEADLESS_WARNING = "render_mode='human' has no display"
PLUS_X, PLUS_Y, MINUS_X, MINUS_Y, NONE = 0, 1, 2, 3, 4

WALLS = """polygon 0.0 0.0 0.0 0.01 1.0 0.01 1.0 0.0
polygon 0.0 0.0 0.01 0.0 0.01 1.0 0.0 1.0
polygon 0.0 1.0 0.0 0.99 1.0 0.99 1.0 1.0
polygon 1.0 1.0 0.99 1.0 0.99 0.0 1.0 0.0
"""
# Configurations no golden file uses: a box with one triangle; a box with a concave polygon
# listed twice, a smaller ball and two starts.
NEW_CONFIGS = {
    "triangle": "ball 0.02\ntarget 0.85 0.15 0.05\nstart 0.2 0.8\n" + WALLS
                + "polygon 0.35 0.3 0.7 0.35 0.5 0.7\n",
    "concave_twice": "ball 0.018\ntarget 0.8 0.8 0.06\nstart 0.15 0.15 0.5 0.9\n" + WALLS
                     + "polygon 0.3 0.3 0.7 0.3 0.7 0.6 0.5 0.45 0.3 0.6\n" * 2,
}
# The ball starts 0.02 left of the goal circle's edge: +x thrusts move it 0.004, 0.00798,
# then 0.01194 (x = 0.45392 > 0.45), so the third reaches the goal.
NEAR_GOAL = "ball 0.02\ntarget 0.5 0.5 0.05\nstart 0.43 0.5\n" + WALLS


def _check_env_strict(env: gym.Env) -> None:
    """check_env, with any warning but the headless 'human' one counted as a failure."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=f".*{HEADLESS_WARNING}")
        check_env(env)


# --- registration and the Gymnasium API --------------------------------------------------------


def test_every_bundled_config_is_registered_with_a_1000_step_limit():
    configs = {gym.spec(i).kwargs["config"] for i in PINBALL_IDS}
    assert configs == set(bundled_configs())
    assert len(PINBALL_IDS) == len(bundled_configs()) + 1
    assert gym.spec("covering/Pinball-v0").kwargs == {"config": "pinball_medium_gp1"}
    assert all(gym.spec(i).max_episode_steps == 1000 for i in PINBALL_IDS)
    env = gym.make("covering/Pinball-v0", max_episode_steps=500)
    assert env.spec.max_episode_steps == 500


@pytest.mark.parametrize("env_id", PINBALL_IDS)
def test_check_env_on_every_registered_variant(env_id):
    env = gym.make(env_id)
    assert env.unwrapped.config.name == gym.spec(env_id).kwargs["config"]
    _check_env_strict(env.unwrapped)


@pytest.mark.parametrize("kwargs", [{"render_mode": "rgb_array"}, {"reward": "classic"},
                                    {"action_noise": 0.3}])
def test_check_env_with_options(kwargs):
    _check_env_strict(gym.make("covering/Pinball-v0", **kwargs).unwrapped)


def test_observation_space_allows_reflected_velocities():
    env = gym.make("covering/PinballHardSingle-v0").unwrapped
    space = env.observation_space
    assert space.dtype == np.float64 and space.shape == (4,)
    np.testing.assert_array_equal(space.low, [0, 0, -3, -3])
    np.testing.assert_array_equal(space.high, [1, 1, 3, 3])
    assert env.action_space == gym.spaces.Discrete(5)
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    fastest = 0.0
    for _ in range(3000):
        obs, *_ = env.step(int(rng.integers(5)))
        assert space.contains(obs), obs
        fastest = max(fastest, np.abs(obs[2:]).max())
    assert fastest > 2.0  # reflections do rotate a component past the clip


def test_observation_space_widens_to_a_target_poking_out():
    config = parse_config("ball 0.02\ntarget 0.98 0.5 0.05\nstart 0.5 0.5\n" + WALLS)
    space = PinballEnv(config).observation_space
    np.testing.assert_allclose(space.high, [1.03, 1, 3, 3])


# --- configs by path: new files match the reference physics ------------------------------------


@pytest.mark.parametrize("name", sorted(NEW_CONFIGS))
def test_config_path_matches_single_step_and_pure_python_baseline(tmp_path, name):
    path = tmp_path / f"{name}.cfg"
    path.write_text(NEW_CONFIGS[name])
    env = gym.make("covering/Pinball-v0", config=str(path), max_episode_steps=-1)
    config = load_config(path)
    assert env.unwrapped.config.name == name
    baseline = load_benchmark("pinball_speed").PyPinball(config)
    obs, _ = env.reset(seed=0)
    pure = reference = tuple(config.start_state.tolist())
    rng = np.random.default_rng(7)
    effects = np.array([(1, 0), (0, 1), (-1, 0), (0, -1), (0, 0)]) / 5
    collisions = 0
    for _ in range(2500):
        action = int(rng.integers(5))
        obs, _, terminated, _, _ = env.step(action)
        pure_state, pure_done = step(pure, action, config)
        reference, ref_done = baseline.step(reference, action)
        np.testing.assert_array_equal(obs, pure_state)
        np.testing.assert_allclose(obs, reference, rtol=0, atol=1e-9)
        assert terminated == pure_done == ref_done
        # Any velocity but thrust, clip and drag means the ball bounced.
        free = np.clip(np.array(pure[2:]) + effects[action], -2, 2) * 0.995
        collisions += bool(np.abs(obs[2:] - free).max() > 1e-6)
        pure = reference = tuple(obs.tolist())
        if terminated:
            obs, _ = env.reset()
            pure = reference = tuple(config.start_state.tolist())
    assert collisions > 5


@needs_golden
@pytest.mark.parametrize("path", sorted(GOLDEN.glob("edge_*.json")) if GOLDEN.is_dir() else [],
                         ids=lambda p: p.stem)
def test_env_replays_edge_goldens_or_refuses_their_start(path):
    golden = json.loads(path.read_text())
    env = PinballEnv(golden["config"].removesuffix(".cfg"), reward="classic")
    config = env.config
    if config.inside_obstacle(np.array([golden["start_state"]]))[0]:
        with pytest.raises(ValueError, match="inside an obstacle"):
            env.reset(options={"state": golden["start_state"]})
        return
    obs, _ = env.reset(options={"state": golden["start_state"]})
    np.testing.assert_array_equal(obs, golden["start_state"])
    for t, action in enumerate(golden["actions"]):
        obs, reward, terminated, truncated, _ = env.step(action)
        np.testing.assert_allclose(obs, golden["states"][t], rtol=0, atol=1e-9)
        assert reward == golden["rewards_classic"][t]
        assert terminated == (t == golden["terminated_at"]) and not truncated


# --- reset, step, rewards ----------------------------------------------------------------------


@pytest.mark.parametrize("state, match", [
    ([0.5, 0.5, 0.0], r"4 numbers"),
    ([[0.5, 0.5, 0.0, 0.0]], r"4 numbers"),
    ([0.5, np.nan, 0.0, 0.0], "NaN or infinite"),
    ([0.5, 0.5, np.inf, 0.0], "NaN or infinite"),
    ([1.2, 0.5, 0.0, 0.0], "outside the arena"),
    ([0.5, -0.1, 0.0, 0.0], "outside the arena"),
    ([0.5, 0.995, 0.0, 0.0], "inside an obstacle"),
    ([0.5, 0.15, 0.0, 0.0], "inside an obstacle"),  # the large bottom-centre polygon
    ([0.5, 0.5, 3.5, 0.0], "velocity"),
])
def test_reset_refuses_bad_states(state, match):
    env = gym.make("covering/Pinball-v0").unwrapped
    with pytest.raises(ValueError, match=match):
        env.reset(options={"state": state})


def test_reset_from_a_state_and_the_default_start():
    env = gym.make("covering/Pinball-v0")
    obs, info = env.reset(seed=3)
    np.testing.assert_array_equal(obs, [0.2, 0.9, 0.0, 0.0])
    assert obs.dtype == np.float64 and info == {}
    obs, _ = env.reset(options={"state": [0.8, 0.8, 0.1, -0.2]})
    np.testing.assert_array_equal(obs, [0.8, 0.8, 0.1, -0.2])
    obs, *_ = env.step(PLUS_Y)
    np.testing.assert_array_equal(obs, step([0.8, 0.8, 0.1, -0.2], PLUS_Y,
                                            load_config("pinball_medium_gp1"))[0])
    env.reset()
    np.testing.assert_array_equal(env.unwrapped.state, [0.2, 0.9, 0.0, 0.0])


@pytest.mark.parametrize("reward, none, thrust, goal", [
    ("paper", -0.001, -0.001, 10.0), ("classic", -1.0, -5.0, 10000.0),
    (RewardScheme(none=0.0, thrust=-0.5, goal=1.0), 0.0, -0.5, 1.0)])
def test_reward_schemes(reward, none, thrust, goal):
    env = PinballEnv(parse_config(NEAR_GOAL), reward=reward)
    env.reset(seed=0)
    assert env.step(NONE)[1] == none
    assert env.step(PLUS_Y)[1] == thrust
    env.reset()
    rewards, terminated = [], False
    while not terminated:
        _, r, terminated, truncated, _ = env.step(PLUS_X)
        rewards.append(r)
        assert not truncated
    assert rewards == [thrust] * (len(rewards) - 1) + [goal]
    assert len(rewards) == 3
    assert REWARD_SCHEMES["paper"].goal == 10.0


def test_time_limit_truncates_at_max_episode_steps():
    env = gym.make("covering/PinballEmpty-v0", max_episode_steps=5)
    env.reset(seed=0)
    flags = [env.step(NONE)[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]


def test_actions_are_validated():
    env = gym.make("covering/Pinball-v0").unwrapped
    env.reset(seed=0)
    for good in (0, np.int64(4), np.array(2)):
        env.step(good)
    for bad in (5, -1, 1.0, True, "1", np.array([1])):
        with pytest.raises(ValueError, match="not in Discrete"):
            env.step(bad)


def test_constructor_errors():
    with pytest.raises(ValueError, match="unknown reward scheme 'dense'"):
        PinballEnv(reward="dense")
    with pytest.raises(ValueError, match="probability"):
        PinballEnv(action_noise=1.5)
    with pytest.raises(ValueError, match="unknown render_mode 'ansi'"):
        PinballEnv(render_mode="ansi")
    with pytest.raises(ValueError, match="no Pinball config named"):
        gym.make("covering/Pinball-v0", config="pinball_huge")


# --- noise, determinism, pickling --------------------------------------------------------------


def test_action_noise_uses_np_random_only():
    noise, seed = 0.4, 11
    env = PinballEnv("pinball_medium_gp1", action_noise=noise)
    obs, _ = env.reset(seed=seed)
    config = env.config
    rng = np.random.default_rng(seed)  # what gymnasium seeds np_random with
    state = config.start_state
    replaced = 0
    for t in range(300):
        action = t % 5
        if rng.random() < noise:
            action = int(rng.integers(5))
            replaced += 1
        state, _ = step(state, action, config)
        obs, *_ = env.step(t % 5)
        np.testing.assert_array_equal(obs, state)
    assert 60 < replaced < 180


def _rollout(env: gym.Env, seed: int, n: int = 200) -> np.ndarray:
    env.reset(seed=seed)
    return np.array([env.step(t % 5)[0] for t in range(n)])


def test_seeded_determinism():
    a = _rollout(gym.make("covering/Pinball-v0", action_noise=0.3), 5)
    b = _rollout(gym.make("covering/Pinball-v0", action_noise=0.3), 5)
    c = _rollout(gym.make("covering/Pinball-v0", action_noise=0.3), 6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_pickle_round_trip_mid_episode():
    env = gym.make("covering/PinballMedium-v0", action_noise=0.2, render_mode="rgb_array")
    env.reset(seed=2)
    for t in range(50):
        env.step(t % 5)
    env.render()
    clone = pickle.loads(pickle.dumps(env))
    np.testing.assert_array_equal(clone.unwrapped.state, env.unwrapped.state)
    for t in range(100):
        ours, theirs = env.step(t % 5), clone.step(t % 5)
        np.testing.assert_array_equal(ours[0], theirs[0])
        assert ours[1:4] == theirs[1:4]
    np.testing.assert_array_equal(clone.render(), env.render())


# --- vector env --------------------------------------------------------------------------------


def test_make_vec_uses_the_batched_vector_env():
    envs = gym.make_vec("covering/PinballHardSingle-v0", num_envs=3)
    assert isinstance(envs.unwrapped, PinballVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.unwrapped.max_episode_steps == 1000
    assert envs.single_observation_space == PinballEnv("pinball_hard_single").observation_space
    assert envs.observation_space.shape == (3, 4) and envs.observation_space.dtype == np.float64
    assert envs.action_space == gym.spaces.MultiDiscrete([5, 5, 5])
    obs, info = envs.reset(seed=0)
    assert envs.observation_space.contains(obs) and info == {}


def test_vector_env_matches_single_envs_step_for_step():
    # pinball_empty reaches its goal within 150 steps often, so both autoresets happen.
    n, horizon, limit = 6, 600, 150
    envs = gym.make_vec("covering/PinballEmpty-v0", num_envs=n, max_episode_steps=limit,
                        reward="classic")
    singles = [gym.make("covering/PinballEmpty-v0", max_episode_steps=limit, reward="classic")
               for _ in range(n)]
    obs, _ = envs.reset(seed=0)
    for e in singles:
        e.reset(seed=0)
    actions = np.random.default_rng(3).integers(0, 5, (horizon, n))
    pending = [False] * n  # the single env ended last step: NEXT_STEP resets it now
    ends = {"terminated": 0, "truncated": 0}
    for t in range(horizon):
        obs, rewards, terminated, truncated, _ = envs.step(actions[t])
        for i, e in enumerate(singles):
            if pending[i]:
                o, _ = e.reset()
                r, term, trunc = 0.0, False, False
            else:
                o, r, term, trunc, _ = e.step(int(actions[t, i]))
                ends["terminated"] += term
                ends["truncated"] += trunc and not term
            pending[i] = term or trunc
            np.testing.assert_array_equal(obs[i], o)
            assert (rewards[i], terminated[i], truncated[i]) == (r, term, trunc)
    assert ends["terminated"] > 0 and ends["truncated"] > 0
    assert obs.dtype == np.float64 and rewards.dtype == np.float64


def test_vector_env_next_step_autoreset_after_termination_and_truncation():
    config = parse_config(NEAR_GOAL)
    envs = PinballVectorEnv(2, config, max_episode_steps=4)
    start = config.start_state
    envs.reset(seed=0)
    # Ball 0 thrusts +x and reaches the goal on step 3; ball 1 idles and is truncated at 4.
    seen = [envs.step(np.array([PLUS_X, NONE])) for _ in range(3)]
    obs, rewards, terminated, truncated, _ = seen[-1]
    np.testing.assert_array_equal(terminated, [True, False])
    assert rewards[0] == 10.0 and np.hypot(obs[0, 0] - 0.5, obs[0, 1] - 0.5) < 0.05
    # Next call: ball 0 is reset (its action ignored, reward 0, flags False); ball 1 truncates.
    obs, rewards, terminated, truncated, _ = envs.step(np.array([MINUS_Y, NONE]))
    np.testing.assert_array_equal(obs[0], start)
    assert rewards[0] == 0.0 and not terminated[0] and not truncated[0]
    assert truncated[1] and not terminated[1] and rewards[1] == -0.001
    # Next call: ball 0 steps again from the start; ball 1 is reset.
    obs, rewards, terminated, truncated, _ = envs.step(np.array([MINUS_Y, PLUS_X]))
    np.testing.assert_array_equal(obs[0], step(start, MINUS_Y, config)[0])
    np.testing.assert_array_equal(obs[1], start)
    assert rewards[1] == 0.0 and not truncated[1]
    np.testing.assert_array_equal(envs.unwrapped.elapsed, [1, 0])


def test_vector_reset_options_and_errors():
    envs = PinballVectorEnv(3, "pinball_box")
    obs, _ = envs.reset(seed=0, options={"state": [0.3, 0.3, 0.5, 0.0]})
    np.testing.assert_array_equal(obs, [[0.3, 0.3, 0.5, 0.0]] * 3)
    states = [[0.3, 0.3, 0, 0], [0.7, 0.7, 0, 0], [0.2, 0.8, 1, 1]]
    obs, _ = envs.reset(options={"state": states})
    np.testing.assert_array_equal(obs, states)
    obs, _ = envs.reset(options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(obs, [states[0], [0.2, 0.9, 0, 0], states[2]])
    with pytest.raises(ValueError, match="inside an obstacle"):
        envs.reset(options={"state": [0.5, 0.5, 0.0, 0.0]})
    with pytest.raises(ValueError, match=r"\(3, 4\)"):
        envs.reset(options={"state": np.zeros((2, 4))})
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"reset_mask": [1, 0, 1]})
    for bad in (np.array([0, 1]), np.array([0, 1, 5]), np.array([0.0, 1.0, 2.0])):
        with pytest.raises(ValueError, match="3 integers in 0..4"):
            envs.step(bad)
    with pytest.raises(ValueError, match="num_envs"):
        PinballVectorEnv(0)
    with pytest.raises(ValueError, match="does not render"):
        PinballVectorEnv(2, render_mode="rgb_array")


def test_vector_env_noise_is_seeded():
    def run(seed):
        envs = PinballVectorEnv(8, action_noise=0.5)
        envs.reset(seed=seed)
        return np.array([envs.step(np.full(8, PLUS_X))[0] for _ in range(100)])

    a, b = run(1), run(1)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, run(2))
    assert not np.array_equal(a[:, 0], a[:, 1])  # balls draw their own noise
