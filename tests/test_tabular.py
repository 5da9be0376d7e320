"""Tests for covering.learners.tabular: off-policy tabular Q-learning on MDPs whose answer is
known by hand, the observation index and the greedy policy."""

import numpy as np
import pytest

from covering.envs import parse_map
from covering.envs.grid import cell_observations
from covering.learners.tabular import ObservationIndex, TabularPolicy, TabularQLearner
from covering.sampling import sample_grid_transitions
from covering.types import Transitions

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
GAMMA = 0.9
N = 10  # corridor "a--------g": cells 0..9, the goal (terminal) at 9


@pytest.fixture(scope="module")
def corridor():
    return parse_map("a--------g\n", name="corridor")


def _values(n=N, gamma=GAMMA):
    """V(s) with reward -1 per step until entering the right end: -(1 - gamma^d) / (1 - gamma),
    d = n - 1 - s steps to go."""
    d = n - 1 - np.arange(n)
    return -(1 - gamma ** d) / (1 - gamma)


def _expected_q(n=N, gamma=GAMMA):
    """Q(s, a) = -1 + gamma V(s') with no bootstrap when s' is the right end."""
    v = _values(n, gamma)
    q = np.empty((n, 4))
    for s in range(n):
        for a, s2 in ((UP, s), (RIGHT, min(s + 1, n - 1)), (DOWN, s), (LEFT, max(s - 1, 0))):
            q[s, a] = -1.0 if s2 == n - 1 else -1.0 + gamma * v[s2]
    return q


def test_hand_computed_values():
    # A check of the helper itself against numbers worked out by hand.
    v = _values()
    assert v[8] == pytest.approx(-1.0)
    assert v[7] == pytest.approx(-1.9)
    assert v[6] == pytest.approx(-2.71)
    assert v[0] == pytest.approx(-6.12579511)  # -(1 - 0.9^9) / 0.1
    q = _expected_q()
    assert q[7, LEFT] == pytest.approx(-1 + 0.9 * -2.71)
    assert q[9, UP] == -1.0 and q[9, LEFT] == pytest.approx(-1.9)


def _fit_corridor(corridor, obs_kind, seed=0, sweeps=30):
    rng = np.random.default_rng(seed)
    data = sample_grid_transitions(corridor, 5000, 25, rng, obs_kind=obs_kind, start="uniform")
    index = ObservationIndex(cell_observations(corridor, obs_kind))
    learner = TabularQLearner(index, gamma=GAMMA, sweeps=sweeps)
    reward = np.full(data.size, -1.0)
    terminal = data.next_state == N - 1
    return learner.fit(data, reward, terminal, rng), data


@pytest.mark.parametrize("obs_kind", ["onehot", "xy"])
def test_q_learning_on_a_corridor_goes_right(corridor, obs_kind):
    policy, _ = _fit_corridor(corridor, obs_kind)
    assert isinstance(policy, TabularPolicy)
    np.testing.assert_array_equal(policy.greedy[:N - 1], RIGHT)
    obs = cell_observations(corridor, obs_kind)
    np.testing.assert_array_equal(policy(obs[:N - 1]), RIGHT)
    np.testing.assert_array_equal(policy(obs), policy.greedy)


def test_q_values_match_discounted_returns(corridor):
    policy, data = _fit_corridor(corridor, "onehot")
    # every (state, action) pair is in the data, so the whole table is learned
    assert len(set(zip(data.state.tolist(), data.action.tolist(), strict=True))) == 4 * N
    np.testing.assert_allclose(policy.q, _expected_q(), atol=1e-3)
    np.testing.assert_allclose(policy.q[:N - 1, RIGHT], _values()[:N - 1], atol=1e-3)


def _chain(terminal_b):
    """s0 -right-> s1 (r 1), s1 -right-> s2 (r 2, terminal or not), s2 -up-> s2 (r 5, terminal)."""
    index = ObservationIndex(np.eye(3, dtype=np.float32))
    state = np.array([0, 1, 2])
    next_state = np.array([1, 2, 2])
    data = Transitions(obs=index.table[state], action=np.array([RIGHT, RIGHT, UP]),
                       next_obs=index.table[next_state], continues=np.array([True, True, False]),
                       state=state, next_state=next_state)
    return index, data, np.array([1.0, 2.0, 5.0]), np.array([False, terminal_b, True])


def test_one_step_updates_by_hand():
    # alpha 1, gamma 0.5, three sweeps: the table is exact whatever the order.
    index, data, reward, terminal = _chain(terminal_b=True)
    learner = TabularQLearner(index, alpha=1.0, gamma=0.5, sweeps=3)
    q = learner.fit(data, reward, terminal, np.random.default_rng(0)).q
    expected = np.zeros((3, 4))
    expected[2, UP] = 5.0                 # terminal: r only
    expected[1, RIGHT] = 2.0              # terminal: no bootstrap from Q(s2) = 5
    expected[0, RIGHT] = 1.0 + 0.5 * 2.0
    np.testing.assert_allclose(q, expected)

    # Without the terminal flag the transition into s2 bootstraps.
    _, _, _, terminal = _chain(terminal_b=False)
    q = learner.fit(data, reward, terminal, np.random.default_rng(0)).q
    expected[1, RIGHT] = 2.0 + 0.5 * 5.0
    expected[0, RIGHT] = 1.0 + 0.5 * 4.5
    np.testing.assert_allclose(q, expected)


def test_step_size_by_hand():
    # One sweep with alpha 0.5 over s0 -> s1 (terminal, r 4): Q(s0, right) = 0.5 * 4.
    index = ObservationIndex(np.eye(2, dtype=np.float32))
    data = Transitions(obs=index.table[[0]], action=np.array([RIGHT]), next_obs=index.table[[1]],
                       continues=np.array([False]), state=np.array([0]),
                       next_state=np.array([1]))
    learner = TabularQLearner(index, alpha=0.5, gamma=0.9, sweeps=1)
    q = learner.fit(data, np.array([4.0]), np.array([True]), np.random.default_rng(0)).q
    assert q[0, RIGHT] == pytest.approx(2.0)
    learner = TabularQLearner(index, alpha=0.5, gamma=0.9, sweeps=2)
    q = learner.fit(data, np.array([4.0]), np.array([True]), np.random.default_rng(0)).q
    assert q[0, RIGHT] == pytest.approx(3.0)  # 2 + 0.5 (4 - 2)
    assert np.count_nonzero(q) == 1


def test_fit_is_deterministic_given_the_rng(corridor):
    a, _ = _fit_corridor(corridor, "onehot", seed=3, sweeps=1)
    b, _ = _fit_corridor(corridor, "onehot", seed=3, sweeps=1)
    np.testing.assert_array_equal(a.q, b.q)
    # the rng drives the data and the sweep order: another seed gives another table
    c, _ = _fit_corridor(corridor, "onehot", seed=4, sweeps=1)
    assert not np.array_equal(a.q, c.q)


def test_sweeps_visit_the_dataset_in_random_order(corridor):
    # One sweep over the same data: the update order, hence the table, follows the rng.
    data = sample_grid_transitions(corridor, 500, 25, np.random.default_rng(0), obs_kind="xy")
    learner = TabularQLearner(ObservationIndex(cell_observations(corridor, "xy")), gamma=GAMMA,
                              sweeps=1)
    args = (data, np.full(data.size, -1.0), data.next_state == N - 1)
    q1 = learner.fit(*args, np.random.default_rng(1)).q
    q2 = learner.fit(*args, np.random.default_rng(2)).q
    np.testing.assert_array_equal(q1, learner.fit(*args, np.random.default_rng(1)).q)
    assert not np.array_equal(q1, q2)


def test_fit_needs_state_indices(corridor):
    data = sample_grid_transitions(corridor, 20, 5, np.random.default_rng(0), obs_kind="onehot")
    learner = TabularQLearner(ObservationIndex(cell_observations(corridor, "onehot")))
    without = data._replace(state=None, next_state=None)
    with pytest.raises(ValueError, match="state indices"):
        learner.fit(without, np.zeros(data.size), np.zeros(data.size, dtype=bool),
                    np.random.default_rng(0))
    with pytest.raises(ValueError, match="state indices"):
        learner.fit(data._replace(next_state=None), np.zeros(data.size),
                    np.zeros(data.size, dtype=bool), np.random.default_rng(0))


# --- ObservationIndex and TabularPolicy --------------------------------------------------------

@pytest.mark.parametrize("obs_kind", ["xy", "onehot", "image"])
def test_observation_index_maps_observations_back(corridor, obs_kind):
    table = cell_observations(corridor, obs_kind)
    index = ObservationIndex(table)
    np.testing.assert_array_equal(index(table), np.arange(N))
    order = np.array([9, 0, 4, 4, 2])
    got = index(table[order])
    np.testing.assert_array_equal(got, order)
    assert got.dtype == np.int64


def test_observation_index_converts_dtype():
    table = np.array([[0.0, 0.5], [0.25, 1.0]], dtype=np.float32)
    index = ObservationIndex(table)
    np.testing.assert_array_equal(index(table.astype(np.float64)[::-1]), [1, 0])


def test_observation_index_refuses_unknown_observations(corridor):
    index = ObservationIndex(cell_observations(corridor, "xy"))
    with pytest.raises(ValueError, match="matches no state"):
        index(np.array([[0.5, 0.5]], dtype=np.float32))
    onehot = ObservationIndex(cell_observations(corridor, "onehot"))
    with pytest.raises(ValueError, match="matches no state"):
        onehot(np.zeros((1, N), dtype=np.float32))


def test_greedy_policy_breaks_ties_to_the_lowest_action():
    index = ObservationIndex(np.eye(3, dtype=np.float32))
    q = np.array([[0.0, 1.0, 1.0, 0.0], [2.0, 2.0, 2.0, 2.0], [-3.0, -1.0, -2.0, -1.0]])
    policy = TabularPolicy(q, index)
    np.testing.assert_array_equal(policy.greedy, [RIGHT, UP, RIGHT])
    np.testing.assert_array_equal(policy(index.table[[2, 0, 1]]), [RIGHT, RIGHT, UP])
