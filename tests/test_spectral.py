"""Tests for covering.spectral (and covering.cover_time) against hand-computed numbers."""

import numpy as np
import pytest

from covering.envs import load_map, parse_map
from covering.spectral import (
    TabularOption,
    augmented_lambda2,
    cover_time,
    cover_time_bound,
    covering_edges,
    covering_options,
    eigenpairs,
    eigenspace_cosine,
    execute_option,
    fiedler,
    fiedler_of_map,
    graph_cover_time,
    graph_laplacian,
    laplacian_from_transitions,
    normalized_laplacian,
    point_option,
    random_walk_matrix,
)

PATH3 = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]], dtype=float)


@pytest.fixture(scope="module")
def fourroom():
    return load_map("fourroom")


# --- Laplacians and eigenpairs -----------------------------------------------------------------


def test_path_graph_laplacian_and_spectrum_by_hand():
    L = graph_laplacian(PATH3)
    np.testing.assert_array_equal(L, [[1, -1, 0], [-1, 2, -1], [0, -1, 1]])
    values, vectors = eigenpairs(L, 3)
    np.testing.assert_allclose(values, [0.0, 1.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(vectors[:, 0], np.ones(3) / np.sqrt(3), atol=1e-12)
    fd = fiedler(L)
    assert fd.lambda2 == pytest.approx(1.0)
    assert fd.multiplicity == 1
    np.testing.assert_allclose(fd.vector, [1 / np.sqrt(2), 0.0, -1 / np.sqrt(2)], atol=1e-12)
    np.testing.assert_allclose(fd.eigenspace[:, 0], fd.vector, atol=1e-12)


def test_normalized_laplacian_of_path_by_hand():
    # Degrees (1, 2, 1): off-diagonal -1/sqrt(2); spectrum of a path's normalised Laplacian 0, 1, 2.
    L = normalized_laplacian(PATH3)
    s = 1 / np.sqrt(2)
    np.testing.assert_allclose(L, [[1, -s, 0], [-s, 1, -s], [0, -s, 1]], atol=1e-12)
    np.testing.assert_allclose(eigenpairs(L, 3)[0], [0.0, 1.0, 2.0], atol=1e-12)


def test_two_by_two_grid_has_repeated_lambda2():
    grid = parse_map("  \n  \n")
    fd = fiedler_of_map(grid)
    # 4-cycle: D - A has spectrum 0, 2, 2, 4, so I - P = (D - A) / 4 has 0, 1/2, 1/2, 1.
    assert fd.lambda2 == pytest.approx(0.5)
    assert fd.multiplicity == 2
    np.testing.assert_allclose(fd.eigenspace.T @ fd.eigenspace, np.eye(2), atol=1e-12)
    rng = np.random.default_rng(0)
    for _ in range(5):
        f = fd.eigenspace @ rng.standard_normal(2) + rng.standard_normal()  # offset is removed
        assert eigenspace_cosine(f, fd.eigenspace) == pytest.approx(1.0)
    # The top eigenvector (+1, -1, -1, +1) over cells in reading order is orthogonal to it.
    assert eigenspace_cosine(np.array([1.0, -1, -1, 1]), fd.eigenspace) == pytest.approx(0.0)


def test_eigenspace_cosine_one_vector_is_abs_cosine():
    v = np.array([1.0, 0.0, -1.0])
    assert eigenspace_cosine(-2 * v + 5, v) == pytest.approx(1.0)
    # f = (1, 1, 0): centred (1/3, 1/3, -2/3), cos with (1, 0, -1)/sqrt2 = 1 / sqrt(2/3 * 2).
    assert eigenspace_cosine(np.array([1.0, 1, 0]), v) == pytest.approx(np.sqrt(3) / 2)
    assert eigenspace_cosine(np.ones(3), v) == 0.0


def test_random_walk_laplacian_is_quarter_combinatorial_on_fourroom(fourroom):
    P = random_walk_matrix(fourroom)
    np.testing.assert_allclose(P.sum(axis=1), 1.0)
    np.testing.assert_array_equal(P, P.T)
    L = laplacian_from_transitions(P)
    np.testing.assert_allclose(L, graph_laplacian(fourroom.adjacency()) / 4, atol=1e-15)
    assert fiedler_of_map(fourroom).lambda2 == pytest.approx(0.0229 / 4, abs=1e-5)


def test_laplacian_from_nonsymmetric_transitions_by_hand():
    # rho = (1/3, 2/3); S_01 = S_10 = 0.5 / sqrt(2); spectrum 1 - eig(P) = (0, 0.75).
    P = np.array([[0.5, 0.5], [0.25, 0.75]])
    L = laplacian_from_transitions(P)
    s = 0.5 / np.sqrt(2)
    np.testing.assert_allclose(L, [[0.5, -s], [-s, 0.25]], atol=1e-12)
    np.testing.assert_allclose(eigenpairs(L, 2)[0], [0.0, 0.75], atol=1e-12)
    np.testing.assert_allclose(laplacian_from_transitions(P, rho=np.array([1, 2]) / 3), L)


def test_sparse_eigenpairs_match_dense(fourroom):
    L = graph_laplacian(fourroom.adjacency())
    dense_values, dense_vectors = eigenpairs(L, 4, sparse=False)
    sparse_values, sparse_vectors = eigenpairs(L, 4, sparse=True)
    np.testing.assert_allclose(sparse_values, dense_values, atol=1e-9)
    np.testing.assert_allclose(np.abs(sparse_vectors.T @ dense_vectors), np.eye(4), atol=1e-6)


def test_cover_time_bound_by_hand():
    assert cover_time_bound(10, 0.5) == pytest.approx(100 * np.log(10) / 0.5)
    assert cover_time_bound(10, 0.5) == pytest.approx(460.5170186)


# --- Covering options ----------------------------------------------------------------------------


def test_fourroom_covering_lambda2(fourroom):
    result = covering_edges(fourroom.adjacency(), 4)
    assert [round(x, 4) for x in result.lambda2] == [0.0229, 0.0271, 0.0508, 0.0546, 0.0646]
    assert len(result.edges) == 4
    found = covering_options(fourroom, 8)
    assert len(found.options) == 8
    assert augmented_lambda2(fourroom, found.options) == pytest.approx(result.lambda2[-1])
    assert augmented_lambda2(fourroom, found.options[:4]) == pytest.approx(result.lambda2[2])


def test_augmented_lambda2_is_none_for_non_point_options(fourroom):
    n = fourroom.n_states
    wide = TabularOption(np.ones(n, bool), np.eye(n, dtype=bool)[0], np.zeros(n, np.int64))
    assert augmented_lambda2(fourroom, [wide]) is None


def test_point_option_follows_a_shortest_path_around_a_wall():
    grid = parse_map("S X \n  X \n    \n")
    source, target = grid.index_of(0, 0), grid.index_of(0, 3)
    option = point_option(grid, source, target)
    path = execute_option(grid, option, source)
    assert len(path) == 7  # down 2, right 3, up 2
    assert path[-1] == target
    assert len(set(path.tolist())) == 7  # never stands still on the way


# --- Cover time ----------------------------------------------------------------------------------


def test_two_cell_cover_time_by_hand():
    # One of the 4 moves crosses, so the cover time is geometric with p = 1/4: mean 4, var 12.
    grid = parse_map("  \n")
    ct = cover_time(grid, n_walks=20_000, seed=1)
    assert ct.n_censored == 0
    assert abs(ct.mean - 4.0) < 4 * np.sqrt(12 / ct.n_walks)
    assert ct.ci95[0] < ct.mean < ct.ci95[1]
    # With a point option 0 -> 1, 2 of 5 choices cross from cell 0: 0.5 * 4 + 0.5 * 5 / 2 = 3.25.
    ct = cover_time(grid, [point_option(grid, 0, 1)], n_walks=20_000, seed=1)
    assert abs(ct.mean - 3.25) < 4 * np.sqrt(12 / ct.n_walks)
    # As a graph each node has one neighbour: exactly one step.
    np.testing.assert_array_equal(graph_cover_time(grid.adjacency(), n_walks=50).samples, 1)


def test_fourroom_cover_time_and_covering_options(fourroom):
    plain = cover_time(fourroom, n_walks=4000, seed=0)
    assert plain.n_censored == 0
    assert abs(plain.mean - 2660) / 2660 < 0.05
    options = covering_options(fourroom, 8).options
    covered = cover_time(fourroom, options, n_walks=4000, seed=0)
    assert covered.mean <= 0.85 * plain.mean


def test_censored_walks_count_max_steps(fourroom):
    ct = cover_time(fourroom, n_walks=10, max_steps=50)
    assert ct.n_censored == 10
    np.testing.assert_array_equal(ct.samples, 50)


def test_cover_time_is_deterministic_per_seed(fourroom):
    first = cover_time(fourroom, n_walks=50, seed=3).samples
    np.testing.assert_array_equal(first, cover_time(fourroom, n_walks=50, seed=3).samples)
    assert not np.array_equal(first, cover_time(fourroom, n_walks=50, seed=4).samples)
    adj = fourroom.adjacency()
    first = graph_cover_time(adj, n_walks=50, seed=3).samples
    np.testing.assert_array_equal(first, graph_cover_time(adj, n_walks=50, seed=3).samples)
    assert not np.array_equal(first, graph_cover_time(adj, n_walks=50, seed=4).samples)


# --- Bad inputs ----------------------------------------------------------------------------------


def test_bad_inputs_raise_clear_errors(fourroom):
    with pytest.raises(ValueError, match="square"):
        graph_laplacian(np.ones((2, 3)))
    with pytest.raises(ValueError, match="NaN"):
        eigenpairs(np.array([[1.0, np.nan], [np.nan, 1.0]]), 1)
    with pytest.raises(ValueError, match="row-stochastic"):
        laplacian_from_transitions(np.array([[0.5, 0.4], [0.5, 0.5]]))
    with pytest.raises(ValueError, match="negative"):
        graph_laplacian(-PATH3)
    with pytest.raises(ValueError, match="not symmetric"):
        graph_laplacian(np.array([[0.0, 1.0], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="even"):
        covering_options(fourroom, 3)
    with pytest.raises(ValueError, match="shape"):
        eigenspace_cosine(np.ones(3), np.ones((4, 1)))
    with pytest.raises(ValueError, match="0..3"):
        TabularOption(np.ones(2, bool), np.ones(2, bool), np.array([0, 4]))
