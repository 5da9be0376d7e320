"""The Fourier basis against hand-computed values."""

import math

import numpy as np
import pytest

from covering.features import FourierBasis, fourier_coefficients


def test_coefficients_enumerate_the_integer_grid():
    np.testing.assert_array_equal(fourier_coefficients(2, 1), [[0, 0], [0, 1], [1, 0], [1, 1]])
    assert fourier_coefficients(4, 3).shape == (256, 4)


def test_features_hand_computed():
    basis = FourierBasis([0.0, 0.0], [2.0, 4.0], order=1)
    # s = (1, 1) normalises to x = (0.5, 0.25): cos(pi c.x) for c = 00, 01, 10, 11
    expected = [1.0, math.cos(math.pi / 4), math.cos(math.pi / 2), math.cos(3 * math.pi / 4)]
    np.testing.assert_allclose(basis(np.array([1.0, 1.0])), expected, atol=1e-12)
    batch = basis(np.array([[0.0, 0.0], [2.0, 4.0]]))
    np.testing.assert_allclose(batch[0], [1, 1, 1, 1])
    np.testing.assert_allclose(batch[1], [1, -1, -1, 1], atol=1e-12)


def test_states_outside_the_box_are_clipped():
    basis = FourierBasis([0.0, -3.0], [1.0, 3.0], order=3)
    np.testing.assert_array_equal(basis(np.array([1.5, 7.0])), basis(np.array([1.0, 3.0])))
    np.testing.assert_array_equal(basis(np.array([-1.0, -9.0])), basis(np.array([0.0, -3.0])))


def test_step_sizes_are_alpha_over_norm():
    basis = FourierBasis([0.0, 0.0], [1.0, 1.0], order=1)
    np.testing.assert_allclose(basis.step_sizes(0.1), [0.1, 0.1, 0.1, 0.1 / math.sqrt(2)])


@pytest.mark.parametrize("low, high", [([0, 0], [1]), ([0, 1], [1, 1]), ([0, 0], [1, np.inf])])
def test_bad_bounds(low, high):
    with pytest.raises(ValueError, match="low and high|high > low"):
        FourierBasis(low, high)


def test_wrong_state_width():
    with pytest.raises(ValueError, match="3 components, the basis was built for 2"):
        FourierBasis([0, 0], [1, 1])(np.zeros(3))
