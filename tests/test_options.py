"""Tests for covering.options (Algorithm 1, lines 3-7) and covering.grid_discovery.

Pure functions against hand-computed numbers; `build_option` with a stub eigenfunction and a
recording policy learner, so the threshold, sets, pseudo-reward, terminal flags and orientation
can be checked exactly; then deep covering options discovered for real on small grids.
"""

import dataclasses

import numpy as np
import pytest
from scipy import stats

from covering.config import ConfigError, DiscoveryConfig, EigenConfig, OptionConfig
from covering.cover_time import TabularOption, execute_option
from covering.envs import load_map, parse_map
from covering.envs.grid import cell_observations
from covering.grid_discovery import (
    coverage_pair,
    discover_grid_options,
    mean_ci95,
    visited_fraction,
)
from covering.learners.tabular import ObservationIndex, TabularQLearner
from covering.options import (
    Option,
    build_option,
    candidate_entry_steps,
    distant_needs_flip,
    farther_needs_flip,
    first_entry_steps,
    goal_reward,
    needs_flip,
    percentile_threshold,
    pseudo_reward,
    segment_starts,
    trapped_states,
)
from covering.sampling import random_walk_cells, sample_grid_transitions
from covering.types import Transitions

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
TINY_EIGEN = EigenConfig(hidden=(32, 32), train_steps=200, batch_size=128)
TINY_DISCOVERY = DiscoveryConfig(trajectories=10, trajectory_length=200, start="fixed")


# --- percentile_threshold ----------------------------------------------------------------------

@pytest.mark.parametrize(("values", "k", "expected"), [
    (np.arange(11.0), 30, 3.0),          # position 0.3 * 10 = 3
    (np.arange(11.0), 0, 0.0),
    (np.arange(11.0), 100, 10.0),
    ([4.0, 1.0, 3.0, 2.0], 50, 2.5),     # unsorted input, halfway between 2 and 3
    ([0.0, 10.0], 25, 2.5),              # linear interpolation
    ([-1.0, -1.0, -1.0, 5.0], 30, -1.0),  # ties
    ([7, 1, 4], 50, 4.0),                # integers are accepted
    ([2.5], 30, 2.5),
])
def test_percentile_threshold_hand_values(values, k, expected):
    got = percentile_threshold(np.asarray(values), k)
    assert isinstance(got, float)
    assert got == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("k", [-5, -1e-9, 100.5, 150, float("nan")])
def test_percentile_threshold_rejects_k_outside_0_100(k):
    with pytest.raises(ConfigError, match="percentile"):
        percentile_threshold(np.arange(5.0), k)


def test_percentile_threshold_rejects_empty_values():
    with pytest.raises(ValueError, match="empty"):
        percentile_threshold(np.array([]), 30)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_percentile_threshold_rejects_non_finite_values(bad):
    with pytest.raises(ValueError, match="NaN or infinite"):
        percentile_threshold(np.array([0.0, 1.0, bad]), 30)


# --- pseudo_reward, segment_starts, needs_flip -------------------------------------------------

def test_pseudo_reward_is_f_s_minus_f_next():
    got = pseudo_reward(np.array([3.0, 1.0, -2.0, 0.25]), np.array([1.0, 1.0, 0.5, -0.75]))
    np.testing.assert_array_equal(got, [2.0, 0.0, -2.5, 1.0])
    assert got.dtype == np.float64


def test_pseudo_reward_of_integers_is_float():
    got = pseudo_reward(np.array([1, 2], dtype=np.int32), np.array([3, 0], dtype=np.int32))
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, [-2.0, 2.0])


def _transitions(obs, next_obs, continues):
    obs = np.asarray(obs, dtype=np.float64).reshape(-1, 1)
    next_obs = np.asarray(next_obs, dtype=np.float64).reshape(-1, 1)
    return Transitions(obs=obs, action=np.zeros(len(obs), dtype=np.int64), next_obs=next_obs,
                       continues=np.asarray(continues, dtype=bool))


def test_segment_starts_on_hand_made_continues():
    #            0     1     2      3     4      5      6     7
    continues = [True, True, False, True, False, False, True, True]
    data = _transitions(np.arange(8), np.arange(1, 9), continues)
    # row 0 always starts; then every row after a False.
    np.testing.assert_array_equal(segment_starts(data), [0, 3, 5, 6])


def test_segment_starts_of_one_trajectory_and_of_single_steps():
    one = _transitions(np.arange(4), np.arange(1, 5), [True, True, True, False])
    np.testing.assert_array_equal(segment_starts(one), [0])
    singles = _transitions(np.arange(3), np.arange(1, 4), [False, False, False])
    np.testing.assert_array_equal(segment_starts(singles), [0, 1, 2])


@pytest.mark.parametrize(("starts", "expected"), [
    ([1.0, 2.0], True),     # mean 1.5 below the median 5
    ([0.0, 9.0], True),     # mean 4.5 < 5
    ([5.0], False),         # at the median: no flip
    ([0.0, 10.0], False),   # mean 5
    ([9.0], False),
])
def test_needs_flip_hand_values(starts, expected):
    assert needs_flip(np.arange(11.0), np.array(starts)) is expected


@pytest.mark.parametrize(("starts", "expected"), [
    ([2.0], True),    # the high end (10) is 8 away, the low end (0) 2: the set goes high
    ([8.0], False),
    ([5.0], False),   # a tie keeps the sign
])
def test_distant_needs_flip_hand_values(starts, expected):
    assert distant_needs_flip(np.arange(11.0), np.array(starts), 0.0) is expected


def test_distant_orientation_is_not_pulled_into_a_crowded_trap():
    # 60% of the data sits in a trap at f = 0.5, next to the start (0.1); the far end is -1.7.
    # The median lies in the trap, so `needs_flip` points the set there; `distant` does not.
    f_values = np.array([-1.7] * 10 + [0.0] * 30 + [0.5] * 60)
    starts = np.array([0.1])
    assert needs_flip(f_values, starts) is True
    assert distant_needs_flip(f_values, starts, 5.0) is False   # |0.5 - 0.1| < |0.1 + 1.7|


# --- build_option with stubs -------------------------------------------------------------------

class StubEigenfunction:
    """f(obs) = sign * obs[:, 0]; `flipped()` returns the negated one and remembers it."""

    def __init__(self, sign=1.0):
        self.sign = sign
        self.flipped_to = None

    def __call__(self, obs):
        return self.sign * np.asarray(obs, dtype=np.float64)[:, 0]

    def flipped(self):
        self.flipped_to = StubEigenfunction(-self.sign)
        return self.flipped_to


class RecordingLearner:
    """A PolicyLearner that records what `fit` got and returns a fixed policy."""

    def __init__(self):
        self.calls = []

    @staticmethod
    def policy(obs):
        return np.full(len(obs), LEFT, dtype=np.int64)

    def fit(self, data, reward, terminal, rng):
        self.calls.append({"data": data, "reward": np.array(reward),
                           "terminal": np.array(terminal), "rng": rng})
        return self.policy


# States 0..10 (f = identity); next states chosen so that the percentile over obs (3.0)
# differs from the one over obs and next_obs together (2.3).
STUB_OBS = np.arange(11.0)
STUB_NEXT = np.array([2.0, 0, 5, 1, 4, 9, 3, 8, 10, 6, -5])
ONE_SEGMENT = [True] * 10 + [False]


def test_build_option_without_orientation_hand_values():
    data = _transitions(STUB_OBS, STUB_NEXT, ONE_SEGMENT)
    f = StubEigenfunction()
    learner = RecordingLearner()
    rng = np.random.default_rng(7)
    option, returned = build_option(data, f, 30, learner, orient="none", rng=rng)

    assert isinstance(option, Option)
    assert option.threshold == pytest.approx(3.0)       # 30th percentile of 0..10, obs only
    assert option.k == 30.0
    assert returned is f and f.flipped_to is None
    (call,) = learner.calls
    assert call["data"] is data
    assert call["rng"] is rng
    np.testing.assert_array_equal(call["reward"], [-2, 1, -3, 2, 0, -4, 3, -1, -2, 3, 15])
    np.testing.assert_array_equal(
        call["terminal"], [True, True, False, True, False, False, False, False, False, False,
                           True])
    assert option.policy is RecordingLearner.policy

    probe = np.array([[-1.0], [2.9], [3.0], [3.1], [10.0]])
    np.testing.assert_array_equal(option.termination(probe), [True, True, False, False, False])
    np.testing.assert_array_equal(option.initiation(probe), [False, False, True, True, True])


def test_build_option_orients_f_away_from_the_starts():
    # One segment from row 0, whose f (0) lies below the median (5): f must be flipped.
    data = _transitions(STUB_OBS, STUB_NEXT, ONE_SEGMENT)
    f = StubEigenfunction()
    learner = RecordingLearner()
    option, returned = build_option(data, f, 30, learner, orient="away")

    assert f.flipped_to is not None and returned is f.flipped_to
    assert returned.sign == -1.0
    # Now the start lies above the median of the oriented f.
    assert returned(data.obs[:1])[0] >= np.median(returned(data.obs))
    assert option.threshold == pytest.approx(-7.0)      # 30th percentile of -10..0
    (call,) = learner.calls
    # r_o = f(s) - f(s') with f = -x, i.e. s' - s.
    np.testing.assert_array_equal(call["reward"], STUB_NEXT - STUB_OBS)
    # terminal: -s' < -7, i.e. s' > 7.
    np.testing.assert_array_equal(call["terminal"], STUB_NEXT > 7)
    probe = np.array([[0.0], [7.0], [7.5], [10.0]])
    np.testing.assert_array_equal(option.termination(probe), [False, False, True, True])
    np.testing.assert_array_equal(option.initiation(probe), [True, True, False, False])
    np.testing.assert_array_equal(option.initiation(data.obs[:1]), [True])


def test_build_option_keeps_f_when_segment_starts_are_high():
    # Segments start at rows 0, 9 and 10: mean f at the starts is 19 / 3 > 5, no flip.
    continues = [True] * 8 + [False, False, False]
    data = _transitions(STUB_OBS, STUB_NEXT, continues)
    f = StubEigenfunction()
    option, returned = build_option(data, f, 30, RecordingLearner(), orient="away")
    assert returned is f and f.flipped_to is None
    assert option.threshold == pytest.approx(3.0)


def test_build_option_distant_keeps_the_set_out_of_a_crowded_trap():
    # 60% of the states at f = 0.45..0.55 beside the start (0.1), the far end at -2..-1.5.
    x = np.concatenate([np.linspace(-2.0, -1.5, 10), np.zeros(30), np.linspace(0.45, 0.55, 60)])
    data = _transitions(x, x, [True] * 99 + [False])
    starts = np.array([[0.1]])
    away, away_f = build_option(data, StubEigenfunction(), 5, RecordingLearner(),
                                orient="away", start_obs=starts)
    distant, distant_f = build_option(data, StubEigenfunction(), 5, RecordingLearner(),
                                      orient="distant", start_obs=starts)
    assert away_f.sign == -1.0 and distant_f.sign == 1.0
    probe = np.array([[-1.9], [0.55]])
    np.testing.assert_array_equal(distant.termination(probe), [True, False])
    np.testing.assert_array_equal(away.termination(probe), [False, True])


@pytest.mark.parametrize(("start", "flips"), [(10.0, False), (1.0, True)])
def test_build_option_uses_explicit_start_obs(start, flips):
    # The only segment start (row 0, f = 0) would flip f; explicit starts decide instead.
    data = _transitions(STUB_OBS, STUB_NEXT, ONE_SEGMENT)
    f = StubEigenfunction()
    option, returned = build_option(data, f, 30, RecordingLearner(), orient="away",
                                    start_obs=np.array([[start]]))
    assert (returned is not f) is flips
    assert option.threshold == pytest.approx(-7.0 if flips else 3.0)


def test_build_option_with_orientation_off_ignores_starts():
    data = _transitions(STUB_OBS, STUB_NEXT, ONE_SEGMENT)
    f = StubEigenfunction()
    _, returned = build_option(data, f, 30, RecordingLearner(), orient="none",
                               start_obs=np.array([[0.0]]))
    assert returned is f and f.flipped_to is None


def test_build_option_refuses_bad_k():
    data = _transitions(STUB_OBS, STUB_NEXT, ONE_SEGMENT)
    with pytest.raises(ConfigError, match="percentile"):
        build_option(data, StubEigenfunction(), 101, RecordingLearner())


# --- build_option with tabular Q-learning and a known f -----------------------------------------

class ColumnEigenfunction:
    """f = the x (column) coordinate of an xy observation."""

    def __init__(self, sign=1.0):
        self.sign = sign

    def __call__(self, obs):
        return self.sign * np.asarray(obs, dtype=np.float64)[:, 0]

    def flipped(self):
        return ColumnEigenfunction(-self.sign)


def test_option_from_known_f_on_a_corridor_heads_for_its_termination_set():
    # 1 x 10 corridor, f = column. Unoriented, the termination set is the left end.
    corridor = parse_map("a--------g\n", name="corridor")
    rng = np.random.default_rng(0)
    data = sample_grid_transitions(corridor, 4000, 40, rng, obs_kind="xy", start="uniform")
    learner = TabularQLearner(ObservationIndex(cell_observations(corridor, "xy")), gamma=0.9)
    option, _ = build_option(data, ColumnEigenfunction(), 30, learner, orient="none", rng=rng)
    obs = cell_observations(corridor, "xy")
    term = option.termination(obs)
    # Cells 0..2 have x < 30th percentile of x over (roughly uniform) visits.
    assert term[:2].all() and not term[4:].any()
    init = option.initiation(obs)
    np.testing.assert_array_equal(init, ~term)
    np.testing.assert_array_equal(option.policy(obs[init]), LEFT)

    # Oriented from the start cell 'a' (column 0): the termination set moves to the right end.
    option, flipped = build_option(data, ColumnEigenfunction(), 30, learner, orient="away",
                                   start_obs=obs[[corridor.starts[0]]], rng=rng)
    assert flipped.sign == -1.0
    term = option.termination(obs)
    assert term[-2:].all() and not term[:6].any()
    np.testing.assert_array_equal(option.policy(obs[~term]), RIGHT)


# --- deep covering options discovered on grids ---------------------------------------------------

def _discover(name, seed, orient="away"):
    grid = load_map(name)
    found = discover_grid_options(grid, 1, eigen=TINY_EIGEN, discovery=TINY_DISCOVERY,
                                  option=OptionConfig(orient=orient), seed=seed)
    return grid, found[0]


@pytest.mark.parametrize(("name", "seed"), [("tworoom", 0), ("tworoom", 1), ("GridRoom-4", 0)])
def test_discovered_option_reaches_its_termination_set(name, seed):
    grid, found = _discover(name, seed)
    option = found.option
    assert isinstance(option, TabularOption) and option.n_states == grid.n_states
    starts = np.flatnonzero(option.initiation)
    assert 0 < starts.size < grid.n_states
    reached = [option.termination[execute_option(grid, option, int(s))[-1]] for s in starts]
    assert np.mean(reached) >= 0.9
    # The tabulated sets are f < threshold and its complement.
    f_cells = found.eigenfunction(cell_observations(grid, TINY_DISCOVERY.obs))
    np.testing.assert_array_equal(option.termination, f_cells < found.threshold)
    np.testing.assert_array_equal(option.initiation, ~option.termination)


@pytest.mark.parametrize(("name", "seed"), [("tworoom", 0), ("GridRoom-4", 1)])
def test_termination_set_holds_about_k_percent_of_sampled_states(name, seed):
    grid, found = _discover(name, seed)
    # discover_grid_options draws H first from default_rng(seed): redraw the same H.
    data = sample_grid_transitions(grid, 2000, 200, np.random.default_rng(seed), obs_kind="xy",
                                   start="fixed")
    f_data = found.eigenfunction(data.obs)
    assert found.threshold == pytest.approx(np.percentile(f_data, 30), abs=1e-9)
    fraction = found.option.termination[data.state].mean()
    # The set is f < threshold, strictly below the 30th percentile. Repeated states make
    # ties at it, and f of one state evaluated in another batch may differ in its last bits,
    # so a state whose f is the threshold may fall either side.
    noise = 1e-6 * max(1.0, abs(found.threshold))
    below = np.mean(f_data < found.threshold - noise)
    at_most = np.mean(f_data <= found.threshold + noise)
    assert below <= fraction <= at_most
    assert 0.2 <= fraction and below <= 0.3 + 1 / data.size


def test_orientation_puts_the_start_cell_in_the_initiation_set():
    flipped_somewhere = False
    for seed in range(3):
        grid, oriented = _discover("tworoom", seed, orient="away")
        _, plain = _discover("tworoom", seed, orient="none")
        start = grid.starts[0]
        assert oriented.option.initiation[start] and not oriented.option.termination[start]
        obs = cell_observations(grid, "xy")
        f_oriented, f_plain = oriented.eigenfunction(obs), plain.eigenfunction(obs)
        # Same data and network for one seed: only the sign may differ.
        sign = 1.0 if np.allclose(f_oriented, f_plain) else -1.0
        np.testing.assert_allclose(f_oriented, sign * f_plain, rtol=0, atol=1e-6)
        flipped_somewhere |= sign < 0
    # Otherwise the check above would hold without orienting anything.
    assert flipped_somewhere


# --- visited_fraction, coverage_pair, mean_ci95 -------------------------------------------------

@pytest.fixture(scope="module")
def corridor():
    return parse_map("a--------g\n", name="corridor")


def test_visited_fraction_hand_values(corridor):
    assert visited_fraction(corridor, np.array([[0, 1, 2], [2, 3, 3]])) == pytest.approx(0.4)
    # The union over several walk arrays, each cell counted once.
    assert visited_fraction(corridor, np.array([[0, 1]]), np.array([[9, 9, 1]])) == \
        pytest.approx(0.3)
    assert visited_fraction(corridor, np.arange(10).reshape(2, 5)) == 1.0


def _right_to_the_end(n):
    init = np.arange(n) < n - 1
    return TabularOption(init, ~init, np.full(n, RIGHT, dtype=np.int64))


def test_coverage_pair_is_a_pair_of_fractions_and_deterministic(corridor):
    options = (_right_to_the_end(corridor.n_states),)
    a = coverage_pair(corridor, options, 8, np.random.default_rng(3))
    b = coverage_pair(corridor, options, 8, np.random.default_rng(3))
    assert a == b
    for value in a:
        assert 0.0 <= value <= 1.0
        # a fraction of 10 cells
        assert value * corridor.n_states == pytest.approx(round(value * corridor.n_states))


def test_coverage_pair_hand_values(corridor):
    # No step: only the start cell is visited, by either measurement.
    assert coverage_pair(corridor, (), 0, np.random.default_rng(0)) == (0.1, 0.1)
    # Long walks on a 10-cell corridor visit every cell.
    without, with_options = coverage_pair(corridor, (_right_to_the_end(10),), 400,
                                          np.random.default_rng(0))
    assert (without, with_options) == (1.0, 1.0)


def test_coverage_pair_follows_the_figure_4_protocol():
    # Without: `walks` plain walks. With: walks - walks // 2 plain walks plus walks // 2 walks
    # with the options, drawn in that order from the one generator, all from the start cell.
    grid = load_map("fourroom")
    options = (_right_to_the_end(grid.n_states),)
    for walks in (10, 5):
        got = coverage_pair(grid, options, 30, np.random.default_rng(0), walks)
        rng = np.random.default_rng(0)
        start = np.full(walks, grid.starts[0], dtype=np.int64)
        without, _ = random_walk_cells(grid, start, 30, rng)
        plain, _ = random_walk_cells(grid, start[:walks - walks // 2], 30, rng)
        with_options, _ = random_walk_cells(grid, start[:walks // 2], 30, rng, options)
        visited = np.zeros(grid.n_states, dtype=bool)
        visited[plain.ravel()] = True
        visited[with_options.ravel()] = True
        assert got == (np.unique(without).size / grid.n_states, visited.mean())
        # both halves add cells here, so neither alone gives the second number
        assert np.unique(plain).size < visited.sum() > np.unique(with_options).size


def test_mean_ci95_against_student_t():
    mean, (low, high) = mean_ci95([1.0, 2.0, 3.0])
    # sample std of 1, 2, 3 is 1; t(0.975, 2) = 4.3027
    half = stats.t.ppf(0.975, 2) * 1.0 / np.sqrt(3)
    assert half == pytest.approx(4.302653 / np.sqrt(3), rel=1e-6)
    assert mean == pytest.approx(2.0)
    assert low == pytest.approx(2.0 - half)
    assert high == pytest.approx(2.0 + half)


def test_mean_ci95_of_one_value_is_the_value():
    assert mean_ci95([0.7]) == (0.7, (0.7, 0.7))


class _ConstantTable:
    """f given by a lookup of obs[:, 0]; flipped() negates it."""

    def __init__(self, values, sign=1.0):
        self.values, self.sign = np.asarray(values, dtype=float), sign

    def __call__(self, obs):
        return self.sign * self.values[np.asarray(obs)[:, 0].astype(int)]

    def flipped(self):
        return _ConstantTable(self.values, -self.sign)


class _RecordingLearner:
    def fit(self, data, reward, terminal, rng):
        self.terminal = terminal
        return lambda obs: np.zeros(len(obs), dtype=np.int64)


def test_ties_at_the_minimum_fall_back_to_an_inclusive_termination_set():
    # State 0 (f = 0) holds half the samples, so the 30th percentile is 0 and f < 0 is empty.
    states = np.array([0, 0, 0, 0, 0, 1, 2, 3, 4, 5])
    obs = states[:, None].astype(float)
    data = Transitions(obs=obs, action=np.zeros(10, dtype=np.int64), next_obs=obs[::-1].copy(),
                       continues=np.ones(10, dtype=bool))
    f = _ConstantTable([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    learner = _RecordingLearner()
    with pytest.warns(UserWarning, match="f <= beta'"):
        option, _ = build_option(data, f, 30, learner, orient="none")
    assert option.threshold == 0.0 and option.inclusive
    np.testing.assert_array_equal(option.termination(np.arange(6.0)[:, None]),
                                  [True, False, False, False, False, False])
    np.testing.assert_array_equal(learner.terminal, obs[::-1, 0] == 0)


def test_orient_toward_keeps_the_start_below_the_median_and_bad_values_are_refused():
    data = _transitions(STUB_OBS, STUB_NEXT, ONE_SEGMENT)
    f = StubEigenfunction()
    # f at the start (0) already lies below the median: "toward" keeps the sign.
    option, returned = build_option(data, f, 30, RecordingLearner(), orient="toward")
    assert returned is f and f.flipped_to is None
    assert option.threshold == pytest.approx(3.0)
    with pytest.raises(ConfigError, match="orient must be"):
        build_option(data, f, 30, RecordingLearner(), orient="sideways")
    with pytest.raises(ConfigError, match="orient must be"):
        OptionConfig(orient="up")


def test_first_entry_steps_per_segment():
    in_set = np.array([0, 0, 1, 0, 1, 1, 0, 0, 0], dtype=bool)
    continues = np.array([1, 1, 1, 0, 1, 0, 1, 1, 0], dtype=bool)   # segments of 4, 2, 3
    np.testing.assert_array_equal(first_entry_steps(in_set, continues), [2, 0, 3])


def test_farthest_orientation_takes_the_set_the_walks_enter_later():
    """Ten walks x = 0, 0.1, ..., 0.9 from x = 0: with f = x the k = 30 set is x < 0.3,
    entered at step 0; with -f it is x > 0.6, entered at step 7. farthest flips f."""
    x = np.tile(np.arange(10) / 10, 10)[:, None]
    continues = np.tile(np.r_[np.ones(9, bool), False], 10)
    data = Transitions(x, np.zeros(100, dtype=np.int64), x + 0.1, continues)
    assert farther_needs_flip(x[:, 0], continues, 30) is True
    assert farther_needs_flip(-x[:, 0], continues, 30) is False
    learner = RecordingLearner()
    option, f = build_option(data, ColumnEigenfunction(), 30, learner, orient="farthest",
                             reward="goal")
    assert f.sign == -1 and option.termination(np.array([[0.9]]))[0]
    assert not option.termination(np.array([[0.0]]))[0]
    # the goal reward is 1 exactly on the transitions that enter the set
    call = learner.calls[0]
    np.testing.assert_array_equal(call["reward"], goal_reward(call["terminal"]))
    assert call["terminal"].any() and set(np.unique(call["reward"])) == {0.0, 1.0}


def test_latest_orientation_breaks_the_median_tie_by_the_mean_entry():
    """Five segments of 10 steps; f is -1 at step 1 of segments 0 and 1, +1 at steps 5 and 8
    of them, 0 elsewhere: the k = 5 sets are f < 0 and f > 0. Three segments enter neither,
    so the median entries tie at 10 ("farthest" falls back to "away"); the means are 6.4 and
    8.6, so "latest" takes the set of f > 0."""
    f_values = np.zeros(50)
    f_values[[1, 11]], f_values[[5, 18]] = -1.0, 1.0
    continues = np.tile(np.r_[np.ones(9, bool), False], 5)
    assert farther_needs_flip(f_values, continues, 5) is None
    assert farther_needs_flip(f_values, continues, 5, statistic=np.mean) is True
    assert farther_needs_flip(-f_values, continues, 5, statistic=np.mean) is False
    x = f_values[:, None]
    data = Transitions(x, np.zeros(50, dtype=np.int64), x, continues)
    option, f = build_option(data, ColumnEigenfunction(), 5, RecordingLearner(), orient="latest",
                             reward="goal")
    assert f.sign == -1 and option.termination(np.array([[1.0]]))[0]
    assert not option.termination(np.array([[-1.0]]))[0]


def test_latest_untrapped_times_the_sets_outside_the_traps():
    """Five segments of 10 steps. Segments 0, 1 and 4 fall into a trap at step 1 (f 3.0, 3.1
    and 3.2 there, 2 after); segments 2 and 3 stay outside, with f -1 at steps 1 and 2 and +1
    at steps 8 and 9. Over all 50 states the k = 5 sets are f > 2.55 (the three trap
    entries, entered at step 1: mean entry (1 + 1 + 10 + 10 + 1) / 5 = 4.6) and f < 0 (6.6),
    so "latest" keeps f. Over the 23 states outside the trap they are f > 0.9 (9.4) and
    f < -0.9 (6.6), so "latest-untrapped" flips it, and the set is f > 0.9."""
    f_values = np.zeros(50)
    trapped = np.zeros(50, dtype=bool)
    for segment, entry in ((0, 3.0), (1, 3.1), (4, 3.2)):
        f_values[segment * 10 + 1:segment * 10 + 10] = 2.0
        f_values[segment * 10 + 1] = entry
        trapped[segment * 10:segment * 10 + 10] = True   # the next state is in the trap
    f_values[[21, 32]], f_values[[28, 39]] = -1.0, 1.0
    continues = np.tile(np.r_[np.ones(9, bool), False], 5)
    outside = ~trapped_states(trapped, continues)
    assert outside.sum() == 23
    assert candidate_entry_steps(f_values, continues, 5, statistic=np.mean) == (6.6, 4.6)
    assert candidate_entry_steps(f_values, continues, 5, statistic=np.mean,
                                 among=outside) == (6.6, 9.4)
    assert farther_needs_flip(f_values, continues, 5, statistic=np.mean) is False
    assert farther_needs_flip(f_values, continues, 5, statistic=np.mean, among=outside) is True
    x = f_values[:, None]
    data = Transitions(x, np.zeros(50, dtype=np.int64), x, continues)
    option, f = build_option(data, ColumnEigenfunction(), 5, RecordingLearner(),
                             orient="latest-untrapped", reward="goal", trapped=trapped)
    assert f.sign == -1
    assert option.termination(np.array([[1.0]]))[0] and not option.termination(np.array([[0.5]]))[0]
    with pytest.raises(ConfigError, match="pass trapped="):
        build_option(data, ColumnEigenfunction(), 5, RecordingLearner(),
                     orient="latest-untrapped", reward="goal")
    with pytest.raises(ConfigError, match="not both"):
        candidate_entry_steps(f_values, continues, 5, (f_values, continues), among=outside)


def test_farthest_primitive_times_the_sets_on_reference_walks():
    """The sets are the data's (x < 0.3 and x > 0.6, as above), but the walks timed are the
    reference's: walks from x = 0.9 down to 0 enter x > 0.6 at once and x < 0.3 at step 7, so
    f keeps its sign, where the data's own walks (from 0 up) flip it."""
    x = np.tile(np.arange(10) / 10, 10)[:, None]
    continues = np.tile(np.r_[np.ones(9, bool), False], 10)
    data = Transitions(x, np.zeros(100, dtype=np.int64), x + 0.1, continues)
    down = x[::-1].copy()
    reference = Transitions(down, np.zeros(100, dtype=np.int64), down - 0.1, continues)
    assert farther_needs_flip(x[:, 0], continues, 30, (down[:, 0], continues)) is False
    option, f = build_option(data, ColumnEigenfunction(), 30, RecordingLearner(),
                             orient="farthest-primitive", reference=reference)
    assert f.sign == 1 and option.termination(np.array([[0.0]]))[0]
    with pytest.raises(ConfigError, match="pass reference="):
        build_option(data, ColumnEigenfunction(), 30, RecordingLearner(),
                     orient="farthest-primitive")
    with pytest.raises(ConfigError, match="orient must be"):
        OptionConfig(orient="farthest-primitive")   # grids sample no reference walks


def test_build_option_refuses_an_unknown_reward():
    data = Transitions(np.zeros((4, 1)), np.zeros(4, np.int64), np.zeros((4, 1)),
                       np.ones(4, bool))
    with pytest.raises(ConfigError, match="reward must be one of"):
        build_option(data, ColumnEigenfunction(), 30, RecordingLearner(), reward="bonus")


def test_capped_cuts_runs_at_the_shorter_cap():
    from covering.options import capped

    option = Option(initiation=lambda o: np.ones(len(o), bool),
                    termination=lambda o: np.zeros(len(o), bool),
                    policy=lambda o: np.zeros(len(o), int), max_steps=500)
    assert capped(option, 100).max_steps == 100
    assert capped(option, 800).max_steps == 500
    assert capped(dataclasses.replace(option, max_steps=None), 100).max_steps == 100
    assert not capped(option, 100).stops(np.zeros((1, 2)), 99)[0]
    assert capped(option, 100).stops(np.zeros((1, 2)), 100)[0]
    with pytest.raises(ConfigError, match="at least 1 step"):
        capped(option, 0)


# --- traps (build_option's trapped=) -----------------------------------------------------------

def test_trapped_states_shift_the_next_state_mask_within_segments():
    trapped_next = np.array([1, 0, 1, 1, 0], dtype=bool)
    continues = np.array([1, 1, 0, 1, 0], dtype=bool)
    np.testing.assert_array_equal(trapped_states(trapped_next, continues), [0, 1, 0, 0, 1])


def _stub_data_with_rows_1_and_3_trapped():
    """The stub transitions, and a mask saying rows 1 and 3 end in a trap."""
    trapped = np.zeros(11, dtype=bool)
    trapped[[1, 3]] = True
    return _transitions(STUB_OBS, STUB_NEXT, ONE_SEGMENT), trapped


def test_build_option_leaves_trap_states_out_of_the_threshold_and_the_goal_reward():
    # Rows 1 and 3 end in a trap, so the states of rows 2 and 4 (f = 2, 4) lie in it: beta' is
    # the 30th percentile of the other nine, 0 1 3 5 6 7 8 9 10: 3 + 0.4 * (5 - 3) = 3.8.
    data, trapped = _stub_data_with_rows_1_and_3_trapped()
    learner = RecordingLearner()
    option, _ = build_option(data, StubEigenfunction(), 30, learner, orient="none",
                             reward="goal", trapped=trapped)
    assert option.threshold == pytest.approx(3.8)
    (call,) = learner.calls
    # next f below 3.8: rows 0 (2), 1 (0), 3 (1), 6 (3) and 10 (-5); rows 1 and 3 earn nothing
    np.testing.assert_array_equal(call["terminal"], [1, 1, 0, 1, 0, 0, 1, 0, 0, 0, 1])
    np.testing.assert_array_equal(call["reward"], [1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1])


def test_build_option_unrewarded_traps_keep_algorithm_1s_threshold():
    # "unrewarded": beta' is the 30th percentile of all eleven f values, 0..10: 3.0; rows 1
    # and 3 (next f 0 and 1) enter the set in a trap and earn nothing
    data, trapped = _stub_data_with_rows_1_and_3_trapped()
    learner = RecordingLearner()
    option, _ = build_option(data, StubEigenfunction(), 30, learner, orient="none",
                             reward="goal", trapped=trapped, trap_handling="unrewarded")
    assert option.threshold == pytest.approx(3.0)
    (call,) = learner.calls
    np.testing.assert_array_equal(call["terminal"], [1, 1, 0, 1, 0, 0, 0, 0, 0, 0, 1])
    np.testing.assert_array_equal(call["reward"], [1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1])
    with pytest.raises(ConfigError, match="trap_handling must be one of excluded, unrewarded"):
        build_option(data, StubEigenfunction(), 30, learner, orient="none", reward="goal",
                     trapped=trapped, trap_handling="ignored")


def test_an_option_does_not_start_in_its_avoid_region():
    data = _transitions(STUB_OBS, STUB_NEXT, ONE_SEGMENT)

    def beyond_7(obs):
        return np.asarray(obs)[:, 0] > 7

    option, _ = build_option(data, StubEigenfunction(), 30, RecordingLearner(), orient="none",
                             avoid=beyond_7)
    states = np.array([[1.0], [5.0], [8.0], [2.0]])
    # the set is f < 3.0 (1 and 2); 8 lies in the avoided region
    np.testing.assert_array_equal(option.termination(states), [1, 0, 0, 1])
    np.testing.assert_array_equal(option.initiation(states), [0, 1, 0, 0])
    assert option.avoid is beyond_7
    from covering.options import capped

    assert capped(option, 10).avoid is beyond_7
    plain, _ = build_option(data, StubEigenfunction(), 30, RecordingLearner(), orient="none")
    np.testing.assert_array_equal(plain.initiation(states), [0, 1, 1, 0])


def test_build_option_refuses_a_bad_trap_mask():
    data = _transitions(STUB_OBS, STUB_NEXT, ONE_SEGMENT)
    with pytest.raises(ConfigError, match="trapped must mark each of the 11 transitions"):
        build_option(data, StubEigenfunction(), 30, RecordingLearner(), orient="none",
                     reward="goal", trapped=np.zeros(10, dtype=bool))
    with pytest.raises(ConfigError, match="reward='goal'"):
        build_option(data, StubEigenfunction(), 30, RecordingLearner(), orient="none",
                     trapped=np.zeros(11, dtype=bool))
