"""Tests for covering.sampling: uniformly random walks on grids, with and without options."""

import numpy as np
import pytest

from covering.envs import load_map, parse_map
from covering.envs.grid import cell_observations
from covering.sampling import random_walk_cells, sample_grid_transitions, transitions_from_walks
from covering.spectral import TabularOption, execute_option, point_option

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
CORRIDOR_LEN = 12
# One row of 12 free cells, nothing around it: up and down leave the map and stay.
CORRIDOR = "-" * CORRIDOR_LEN + "\n"


@pytest.fixture(scope="module")
def fourroom():
    return load_map("fourroom")


@pytest.fixture(scope="module")
def corridor():
    return parse_map(CORRIDOR, name="corridor")


def _option(initiation, termination, action):
    initiation = np.asarray(initiation, dtype=bool)
    return TabularOption(initiation, np.asarray(termination, dtype=bool),
                         np.full(initiation.shape, action, dtype=np.int64))


def _right_to_the_end(n):
    """Started anywhere but the right end, walk right until the right end."""
    not_end = np.arange(n) < n - 1
    return _option(not_end, ~not_end, RIGHT)


def _assert_legal(grid, data, obs_kind):
    table = cell_observations(grid, obs_kind)
    np.testing.assert_array_equal(data.next_state, grid.next_cell[data.state, data.action])
    np.testing.assert_array_equal(data.obs, table[data.state])
    np.testing.assert_array_equal(data.next_obs, table[data.next_state])
    assert data.action.min() >= 0 and data.action.max() <= 3
    # Rows continue one another inside a walk.
    keep = data.continues[:-1]
    np.testing.assert_array_equal(data.next_state[:-1][keep], data.state[1:][keep])


# --- primitive walks ---------------------------------------------------------------------------


@pytest.mark.parametrize("obs_kind", ["xy", "onehot", "image"])
def test_transitions_are_legal_moves_with_matching_obs(fourroom, obs_kind):
    data = sample_grid_transitions(fourroom, 1000, 50, np.random.default_rng(0),
                                   obs_kind=obs_kind)
    assert data.size == 1000
    assert data.obs.shape == (1000, *cell_observations(fourroom, obs_kind).shape[1:])
    assert data.state.dtype == np.int64 and data.action.dtype == np.int64
    _assert_legal(fourroom, data, obs_kind)


@pytest.mark.parametrize("n, walk_length", [(1000, 50), (1001, 100), (7, 10), (1, 1), (30, 30)])
def test_exactly_n_transitions_and_continues_false_at_walk_ends(fourroom, n, walk_length):
    data = sample_grid_transitions(fourroom, n, walk_length, np.random.default_rng(1))
    assert data.size == n
    for field in (data.obs, data.next_obs, data.continues, data.state, data.next_state):
        assert field.shape[0] == n
    assert data.continues.dtype == np.bool_
    ends = {i for i in range(n) if (i + 1) % walk_length == 0} | {n - 1}
    assert set(np.flatnonzero(~data.continues).tolist()) == ends


def test_walk_ends_restart_elsewhere(fourroom):
    # A new walk draws a fresh uniform start, so it need not continue the previous one.
    data = sample_grid_transitions(fourroom, 20_000, 10, np.random.default_rng(0))
    ends = np.flatnonzero(~data.continues[:-1])
    assert np.mean(data.next_state[ends] != data.state[ends + 1]) > 0.9


def test_same_seed_same_transitions_other_seed_differs(fourroom):
    def draw(seed):
        return sample_grid_transitions(fourroom, 500, 25, np.random.default_rng(seed))

    a, b, c = draw(5), draw(5), draw(6)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a.state, c.state)


def test_same_seed_same_transitions_with_options(fourroom):
    options = (point_option(fourroom, 0, fourroom.n_states - 1),)

    def draw():
        return sample_grid_transitions(fourroom, 500, 25, np.random.default_rng(9),
                                       options=options)

    for x, y in zip(draw(), draw(), strict=True):
        np.testing.assert_array_equal(x, y)


def test_fixed_start_begins_every_walk_at_the_map_start(fourroom):
    data = sample_grid_transitions(fourroom, 400, 20, np.random.default_rng(0), start="fixed")
    assert set(data.state[::20].tolist()) == {fourroom.starts[0]}


def test_uniform_start_and_uniform_actions(fourroom):
    data = sample_grid_transitions(fourroom, 200_000, 2, np.random.default_rng(0))
    starts = np.bincount(data.state[::2], minlength=fourroom.n_states) / 100_000
    np.testing.assert_allclose(starts, 1 / fourroom.n_states, atol=0.004)
    np.testing.assert_allclose(np.bincount(data.action, minlength=4) / 200_000, 0.25, atol=0.005)


def test_bad_start_raises(fourroom):
    with pytest.raises(ValueError, match="start must be 'uniform' or 'fixed'"):
        sample_grid_transitions(fourroom, 10, 5, np.random.default_rng(0), start="corner")


def test_transitions_from_walks_by_hand(corridor):
    # Two walks of two steps on the corridor: 0 -> 1 -> 1 (up stays) and 5 -> 4 -> 5.
    cells = np.array([[0, 1, 1], [5, 4, 5]])
    actions = np.array([[RIGHT, UP], [LEFT, RIGHT]])
    data = transitions_from_walks(corridor, cells, actions, "onehot")
    np.testing.assert_array_equal(data.state, [0, 1, 5, 4])
    np.testing.assert_array_equal(data.next_state, [1, 1, 4, 5])
    np.testing.assert_array_equal(data.action, [RIGHT, UP, LEFT, RIGHT])
    np.testing.assert_array_equal(data.continues, [True, False, True, False])
    np.testing.assert_array_equal(data.obs.argmax(axis=1), [0, 1, 5, 4])
    cut = transitions_from_walks(corridor, cells, actions, "onehot", limit=3)
    np.testing.assert_array_equal(cut.state, [0, 1, 5])
    np.testing.assert_array_equal(cut.continues, [True, False, False])


def test_zero_transitions_is_a_clear_error(fourroom):
    with pytest.raises(ValueError, match="at least one transition"):
        sample_grid_transitions(fourroom, 0, 10, np.random.default_rng(0))


# --- options -----------------------------------------------------------------------------------


def test_transitions_with_point_options_are_legal_moves(fourroom):
    n = fourroom.n_states
    options = (point_option(fourroom, 0, n - 1), point_option(fourroom, n - 1, 0),
               point_option(fourroom, 10, 60), point_option(fourroom, 60, 10))
    for obs_kind in ("xy", "onehot"):
        data = sample_grid_transitions(fourroom, 20_000, 100, np.random.default_rng(2),
                                       obs_kind=obs_kind, options=options)
        assert data.size == 20_000
        _assert_legal(fourroom, data, obs_kind)


def test_point_option_runs_its_whole_path(fourroom):
    # From the start cell (the option's source) a walk picks the option with probability 1/5
    # and then follows its shortest path to the goal corner; a walk that moves primitively
    # first leaves the source and can only retrace the path with probability (1/4)^19.
    n = fourroom.n_states
    option = point_option(fourroom, 0, n - 1)
    path = execute_option(fourroom, option, 0)
    assert path[-1] == n - 1 and len(path) == 20      # 10 right + 10 down
    walks = 5000
    data = sample_grid_transitions(fourroom, walks * len(path), len(path),
                                   np.random.default_rng(3), start="fixed", options=(option,))
    followed = (data.next_state.reshape(walks, len(path)) == path).all(axis=1)
    assert followed.mean() == pytest.approx(1 / 5, abs=0.025)


def test_corridor_option_runs_until_termination(corridor):
    # Option: start anywhere but the right end, go right, stop at the right end. Each walk's
    # first step is a decision. From distance d to the end, "the next d actions are all right"
    # happens when the option is picked (1/5), or a primitive right (1/5) is followed by the
    # same event from d - 1: p_d = 1/5 + p_{d-1} / 5, p_0 = 1, so p_d = 1/4 + (3/4) 5^-d.
    # An option that gave up after one step would give (2/5)^d instead.
    n = CORRIDOR_LEN
    T = n - 1
    walks = 30_000
    data = sample_grid_transitions(corridor, walks * T, T, np.random.default_rng(4),
                                   options=(_right_to_the_end(n),))
    start = data.state[::T]
    actions = data.action.reshape(walks, T)
    d = (n - 1) - start
    far = d >= 4
    success = np.array([np.all(actions[w, :d[w]] == RIGHT) for w in np.flatnonzero(far)])
    expected = 0.25 + 0.75 * 5.0 ** -d[far]
    assert success.mean() == pytest.approx(expected.mean(), abs=0.015)
    _assert_legal(corridor, data, "xy")


def test_corridor_option_stops_at_its_termination(corridor):
    # At the right end the option is over and not available: the four moves are uniform.
    # An option that ignored its termination set would keep choosing right there.
    n = CORRIDOR_LEN
    data = sample_grid_transitions(corridor, 200_000, 200, np.random.default_rng(5),
                                   options=(_right_to_the_end(n),))
    at_end = data.state == n - 1
    assert at_end.sum() > 5000
    freq = np.bincount(data.action[at_end], minlength=4) / at_end.sum()
    np.testing.assert_allclose(freq, 0.25, atol=0.02)


def test_one_available_option_is_picked_one_time_in_five():
    # Option available and terminating everywhere, policy up: it lasts one step, so every step
    # is a decision among 4 moves + 1 option, each 1/5; up is taken by two of them.
    grid = load_map("GridRoomSmall-1")
    everywhere = np.ones(grid.n_states, dtype=bool)
    data = sample_grid_transitions(grid, 100_000, 100, np.random.default_rng(6),
                                   options=(_option(everywhere, everywhere, UP),))
    freq = np.bincount(data.action, minlength=4) / data.size
    np.testing.assert_allclose(freq, [2 / 5, 1 / 5, 1 / 5, 1 / 5], atol=0.01)
    _assert_legal(grid, data, "xy")


def test_two_available_options_are_each_picked_one_time_in_six():
    grid = load_map("GridRoomSmall-1")
    everywhere = np.ones(grid.n_states, dtype=bool)
    options = (_option(everywhere, everywhere, UP), _option(everywhere, everywhere, LEFT))
    data = sample_grid_transitions(grid, 120_000, 100, np.random.default_rng(7),
                                   options=options)
    freq = np.bincount(data.action, minlength=4) / data.size
    np.testing.assert_allclose(freq, [2 / 6, 1 / 6, 1 / 6, 2 / 6], atol=0.01)


def test_options_only_count_where_their_initiation_holds():
    # Up-option available on the left half of the room only: 1/5 + 1/5 up there, 1/4 elsewhere.
    grid = load_map("GridRoomSmall-1")
    left = grid.cells[:, 1] <= 3
    everywhere = np.ones(grid.n_states, dtype=bool)
    data = sample_grid_transitions(grid, 200_000, 100, np.random.default_rng(8),
                                   options=(_option(left, everywhere, UP),))
    here_left = left[data.state]
    up_left = np.mean(data.action[here_left] == UP)
    up_right = np.mean(data.action[~here_left] == UP)
    assert up_left == pytest.approx(2 / 5, abs=0.01)
    assert up_right == pytest.approx(1 / 4, abs=0.01)


def test_option_available_nowhere_changes_nothing():
    grid = load_map("GridRoomSmall-1")
    nowhere = np.zeros(grid.n_states, dtype=bool)
    data = sample_grid_transitions(grid, 100_000, 100, np.random.default_rng(9),
                                   options=(_option(nowhere, nowhere, UP),))
    np.testing.assert_allclose(np.bincount(data.action, minlength=4) / data.size, 0.25,
                               atol=0.01)


def test_option_length_cap_ends_a_stuck_option(corridor):
    # Policy up never moves and the termination set is empty: only the cap of 3 ends it.
    n = CORRIDOR_LEN
    everywhere = np.ones(n, dtype=bool)
    stuck = _option(everywhere, ~everywhere, UP)
    cells, actions = random_walk_cells(corridor, np.zeros(2000, dtype=np.int64), 40,
                                       np.random.default_rng(10), (stuck,), max_option_steps=3)
    np.testing.assert_array_equal(cells[:, 1:], corridor.next_cell[cells[:, :-1], actions])
    # Per decision: a primitive (4/5, one step, up 1/4 of those) or the option (1/5, exactly
    # 3 up steps). Up steps per decision 1/5 + 3/5, steps per decision 4/5 + 3/5: up share 4/7.
    # Without the cap the option would never end and the share would tend to 1.
    assert np.mean(actions == UP) == pytest.approx(4 / 7, abs=0.02)
