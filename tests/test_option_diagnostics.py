"""Option diagnostics: the share of walks near the goal by hand, and noisy runs from the
start that stop at the termination set, the cap or the goal."""

import numpy as np
import pytest

from covering.envs.pinball.config import load_config
from covering.option_diagnostics import near_goal_share, option_diagnostics, reach_trials
from covering.options import Option


@pytest.fixture(scope="module")
def pinball():
    return load_config("pinball_medium_gp1")   # goal at (0.2, 0.2), start at (0.2, 0.9)


def test_near_goal_share_by_hand(pinball):
    nan = [np.nan, np.nan]
    walks = np.array([[[0.2, 0.9], [0.2, 0.34], nan],      # 0.14 from the goal: near
                      [[0.2, 0.9], [0.5, 0.5], [0.36, 0.2]],   # closest 0.16: not near
                      [[0.2, 0.9], nan, nan]])
    assert near_goal_share(pinball, walks) == pytest.approx(1 / 3)
    assert near_goal_share(pinball, walks, radius=0.2) == pytest.approx(2 / 3)


def option(termination, max_steps=None, action=0):
    return Option(initiation=lambda obs: ~termination(obs), termination=termination,
                  policy=lambda obs: np.full(len(obs), action, dtype=np.int64),
                  max_steps=max_steps)


def test_reach_trials_stop_at_the_set_or_the_cap(pinball):
    rng = np.random.default_rng(0)
    # the start itself lies in the set: reached in 0 steps
    at_start = reach_trials(pinball, option(lambda s: s[:, 1] > 0.8), rng, tries=3)
    assert at_start.reached.all() and (at_start.steps == 0).all()
    # a set nowhere: every run goes to the cap
    never = reach_trials(pinball, option(lambda s: np.zeros(len(s), bool), max_steps=12), rng,
                         tries=4, epsilon=0.5)
    assert not never.reached.any() and (never.steps == 12).all()
    assert never.positions.shape == (4, 13, 2) and np.isfinite(never.positions).all()
    # thrusting along x (action 0) moves the ball off the start column
    moved = reach_trials(pinball, option(lambda s: np.abs(s[:, 0] - 0.2) > 0.01, max_steps=200),
                         rng, tries=2, epsilon=0.0)
    assert moved.reached.all() and (moved.steps < 200).all()
    last = moved.positions[0, moved.steps[0]]
    assert abs(last[0] - 0.2) > 0.01 and np.isnan(moved.positions[0, moved.steps[0] + 1:]).all()


def test_option_diagnostics_keys(pinball):
    result = option_diagnostics(pinball, (option(lambda s: s[:, 0] > 0.3, max_steps=50),),
                                np.random.default_rng(1), tries=3, walks=2, length=30)
    assert set(result) == {"reach_rate", "reach_steps_median", "near_goal_without",
                           "near_goal_with", "coverage_without", "coverage_with"}
    assert len(result["reach_rate"]) == 1 and 0 <= result["reach_rate"][0] <= 1


def test_reach_trials_from_given_states(pinball):
    starts = np.array([[0.5, 0.5, 0.0, 0.0], [0.2, 0.9, 0.0, 0.0]])
    trials = reach_trials(pinball, option(lambda s: s[:, 1] < 0.6, max_steps=5),
                          np.random.default_rng(0), epsilon=0.0, starts=starts)
    # the first state is already in the set; the second, at rest, cannot get there in 5 steps
    np.testing.assert_array_equal(trials.reached, [True, False])
    np.testing.assert_array_equal(trials.steps, [0, 5])
