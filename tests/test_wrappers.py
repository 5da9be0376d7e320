"""OptionsWrapper on a corridor whose numbers are known by hand: a 1 x 6 corridor, start at
the left end, goal at the right end (reward 1 there, -0.1 a step elsewhere), and an option
that walks right until the fourth cell."""

import pickle

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from covering.envs.grid import GridEnv
from covering.envs.gridmap import parse_map
from covering.options import Option
from covering.wrappers import OptionsWrapper

CORRIDOR = "XXXXXXXX\nXa    gX\nXXXXXXXX\n"
RIGHT = 1


def corridor() -> GridEnv:
    return GridEnv(parse_map(CORRIDOR), step_reward=-0.1)


def column(obs: np.ndarray) -> np.ndarray:
    """The corridor cell of an "xy" observation: x is the column scaled to [0, 1] over 8."""
    return np.rint(np.asarray(obs)[:, 0] * 7).astype(int)


def walk_right(until: int = 4, **kwargs) -> Option:
    """Walk right until column `until` (the corridor's cells are columns 1-6)."""
    return Option(initiation=lambda o: column(o) < until, termination=lambda o: column(o) >= until,
                  policy=lambda o: np.full(len(o), RIGHT), **kwargs)


def test_an_option_returns_its_discounted_sum_and_what_happened():
    env = OptionsWrapper(corridor(), [walk_right()], gamma=0.9)
    assert env.action_space.n == 5                       # 4 moves, then the option
    obs, _ = env.reset(seed=0)
    assert column(obs[None])[0] == 1
    obs, reward, terminated, truncated, info = env.step(4)
    # three steps right, from column 1 to 4, each -0.1: -0.1 (1 + 0.9 + 0.81) = -0.271
    assert reward == pytest.approx(-0.271)
    assert (info["option"], info["option_steps"], info["option_reached"]) == (0, 3, True)
    assert info["discount"] == pytest.approx(0.9**3)
    assert column(obs[None])[0] == 4 and not terminated and not truncated
    steps = info["transitions"]
    np.testing.assert_array_equal(column(steps["obs"]), [1, 2, 3])
    np.testing.assert_array_equal(column(steps["next_obs"]), [2, 3, 4])
    np.testing.assert_array_equal(steps["action"], [RIGHT] * 3)
    np.testing.assert_allclose(steps["reward"], [-0.1] * 3)
    assert list(steps) == ["obs", "action", "reward", "next_obs", "terminated", "truncated"]
    assert not steps["obs"].flags.writeable and "3 steps" in repr(steps)
    again = pickle.loads(pickle.dumps(info["transitions"]))      # as a SubprocVecEnv sends it
    np.testing.assert_array_equal(again["next_obs"], steps["next_obs"])
    assert not again["reward"].flags.writeable


def test_primitive_actions_pass_through_and_the_goal_ends_an_option():
    env = OptionsWrapper(corridor(), [walk_right(until=9)], gamma=0.5)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(RIGHT)
    assert reward == pytest.approx(-0.1) and info["option"] is None
    assert info["option_steps"] == 1 and info["discount"] == 0.5 and "transitions" not in info
    # from column 2 the option never reaches its set: the goal at column 6 ends it
    _, reward, terminated, truncated, info = env.step(4)
    assert terminated and not truncated and not info["option_reached"]
    assert info["option_steps"] == 4                     # columns 3, 4, 5, then the goal
    steps = dict(info["transitions"])
    np.testing.assert_array_equal(steps["terminated"], [False, False, False, True])
    np.testing.assert_array_equal(steps["truncated"], [False] * 4)
    assert reward == pytest.approx(-0.1 * (1 + 0.5 + 0.25) + 0.9 * 0.125)


def test_duration_caps_and_chance_stops():
    env = OptionsWrapper(corridor(), [walk_right(until=9)], max_option_steps=2)
    env.reset(seed=0)
    _, _, _, _, info = env.step(4)
    assert info["option_steps"] == 2 and not info["option_reached"]
    always = walk_right(until=9, stop_probability=1.0)
    env = OptionsWrapper(corridor(), [always], seed=0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(4)
    assert info["option_steps"] == 1 and info["option_reached"]


def test_an_option_outside_its_initiation_set_errors_or_steps_once():
    env = OptionsWrapper(corridor(), [walk_right(until=1)])      # terminates everywhere
    env.reset(seed=0)
    np.testing.assert_array_equal(env.action_masks(), [True] * 4 + [False])
    with pytest.raises(ValueError, match="cannot start here"):
        env.step(4)
    env = OptionsWrapper(corridor(), [walk_right(until=1)], unavailable="step")
    env.reset(seed=0)
    obs, _, _, _, info = env.step(4)
    assert info["option_steps"] == 1 and column(obs[None])[0] == 2


def test_one_seed_gives_one_run_of_chance_stops():
    def lengths(seed: int) -> list[int]:
        env = OptionsWrapper(corridor(), [walk_right(until=9, stop_probability=0.5)])
        out = []
        for episode in range(20):
            env.reset(seed=seed + episode)
            out.append(env.step(4)[4]["option_steps"])
        return out

    assert lengths(3) == lengths(3)
    assert len(set(lengths(3))) > 1 and lengths(3) != lengths(50)


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped")
def test_passes_check_env_and_options_alone():
    check_env(OptionsWrapper(corridor(), [walk_right()], unavailable="step"),
              skip_render_check=True)
    alone = OptionsWrapper(corridor(), [walk_right()], primitives=False)
    assert alone.action_space.n == 1
    alone.reset(seed=0)
    assert alone.step(0)[4]["option_steps"] == 3


def test_bad_input_gets_one_line_errors():
    env = OptionsWrapper(corridor(), [walk_right()])
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="0-3 are the primitives, 4-4 the options"):
        env.step(5)
    for bad in (-1, 1.5, "1", True, np.array([1, 2])):
        with pytest.raises(ValueError, match="is not one of this wrapper's 5"):
            env.step(bad)
    assert env.step(np.int64(1))[4]["option"] is None and env.step(np.array(4))[4]["option"] == 0
    with pytest.raises(ValueError, match="unavailable must be one of"):
        OptionsWrapper(corridor(), [walk_right()], unavailable="ignore")
    with pytest.raises(TypeError, match="covering Options"):
        OptionsWrapper(corridor(), ["right"])
    with pytest.raises(ValueError, match="at least one option"):
        OptionsWrapper(corridor(), [], primitives=False)
