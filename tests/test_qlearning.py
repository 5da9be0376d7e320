"""Linear SMDP Q-learning: targets and updates by hand, and off-policy learning on a chain."""

import numpy as np
import pytest

from covering.config import ConfigError, QConfig
from covering.features import FourierBasis
from covering.learners.qlearning import FourierPolicyLearner, LinearQ, smdp_target
from covering.types import Transitions


def constant_q(weights, **config):
    """Order 0: one constant feature, so Q(s, a) is weights[a] everywhere."""
    return LinearQ(FourierBasis([0.0], [1.0], order=0), len(weights), QConfig(**config),
                   np.array(weights, dtype=float)[:, None])


def test_smdp_target_hand_computed():
    assert smdp_target(1.0, 0.99**3, 2.0) == pytest.approx(1.0 + 0.970299 * 2.0)
    assert smdp_target(1.0, 0.0, 5.0) == 1.0


def test_smdp_update_hand_computed():
    q = constant_q([0.5, 2.0])
    phi = np.ones(1)
    # an option of 3 steps, R = 1: target 1 + 0.99^3 * max(0.5, 2.0) = 2.940598
    delta = q.update(phi, 0, 1.0, 0.99**3, phi, np.array([True, True]))
    assert delta == pytest.approx(2.440598)
    assert q.weights[0, 0] == pytest.approx(0.5 + 0.1 * 2.440598)
    # only action 0 available in s': max over the available actions alone
    q = constant_q([0.5, 2.0])
    q.update(phi, 0, 1.0, 0.99**3, phi, np.array([True, False]))
    assert q.weights[0, 0] == pytest.approx(0.5 + 0.1 * (1.0 + 0.970299 * 0.5 - 0.5))
    # a terminal s' does not bootstrap
    q = constant_q([0.5, 2.0])
    q.update(phi, 1, 1.0, 0.0, phi, np.array([True, True]))
    assert q.weights[1, 0] == pytest.approx(2.0 + 0.1 * (1.0 - 2.0))


def test_normalised_step_bounds_the_change_of_q():
    basis = FourierBasis([0.0, 0.0], [1.0, 1.0], order=3)
    phi = basis(np.array([0.3, 0.7]))
    for normalised, bounded in ((True, True), (False, False)):
        q = LinearQ(basis, 1, QConfig(normalised=normalised))
        q.update(phi, 0, 1.0, 0.0, phi, np.array([True]))
        moved = float(q.values(phi)[0])
        assert (moved <= 0.1 + 1e-12) == bounded   # raw steps overshoot alpha * delta


def test_epsilon_greedy_respects_availability():
    q = constant_q([5.0, 1.0, 3.0], epsilon=0.0)
    rng = np.random.default_rng(0)
    assert q.act(np.ones(1), np.array([False, True, True]), rng) == 2
    q = constant_q([5.0, 1.0, 3.0], epsilon=1.0)
    picks = {q.act(np.ones(1), np.array([False, True, True]), rng) for _ in range(100)}
    assert picks == {1, 2}


def test_off_policy_fit_learns_a_chain():
    """States 0..10 on a line (x = s / 10), actions left/right, +1 on reaching 10 (terminal).
    From uniformly random transitions the greedy policy must go right everywhere."""
    rng = np.random.default_rng(0)
    s = rng.integers(0, 10, size=4000)
    a = rng.integers(0, 2, size=4000)
    s2 = np.clip(s + np.where(a == 1, 1, -1), 0, 10)
    data = Transitions(obs=(s / 10)[:, None], action=a, next_obs=(s2 / 10)[:, None],
                       continues=np.ones(4000, dtype=bool))
    reward = (s2 == 10).astype(float)
    learner = FourierPolicyLearner(FourierBasis([0.0], [1.0], order=5), 2, QConfig(gamma=0.9),
                                   passes=30)
    policy = learner.fit(data, reward, s2 == 10, rng)
    np.testing.assert_array_equal(policy((np.arange(10) / 10)[:, None]), np.ones(10))


def test_config_errors():
    with pytest.raises(ConfigError, match="alpha"):
        QConfig(alpha=0)
    with pytest.raises(ConfigError, match="epsilon"):
        QConfig(epsilon=2)
