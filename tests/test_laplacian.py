"""Tests for covering.laplacian: each loss against hand-computed numbers, and the Eq. 5 erratum
shown with exact expectations on small grids (specs/algorithm.md, "Errata")."""

import numpy as np
import pytest
import torch

from covering import laplacian
from covering.envs import load_map, parse_map
from covering.spectral import eigenspace_cosine, fiedler_of_map, random_walk_matrix


def t(values) -> torch.Tensor:
    return torch.tensor(values, dtype=torch.float64)


# A tiny batch, B = 2, d = 2, used by the hand-computed tests below.
F_S = [[1.0, 0.0], [0.0, 1.0]]
F_NEXT = [[0.0, 2.0], [1.0, 1.0]]
F_U = [[1.0, 1.0], [2.0, 0.0]]
F_V = [[1.0, 2.0], [2.0, 0.5]]


# --- smoothness and repulsion ------------------------------------------------------------------


def test_smoothness_by_hand():
    # f_s - f_next = [[1, -2], [-1, 0]], squared [[1, 4], [1, 0]], row sums [5, 1], mean 3,
    # times 1/2: 1.5.
    assert laplacian.smoothness(t(F_S), t(F_NEXT)).item() == pytest.approx(1.5)


def test_weighted_smoothness_by_hand():
    # weights c = [2, 1]: [[2, 4], [2, 0]], row sums [6, 2], mean 4, times 1/2: 2.0.
    value = laplacian.smoothness(t(F_S), t(F_NEXT), t([2.0, 1.0]))
    assert value.item() == pytest.approx(2.0)


def test_repulsion_by_hand():
    # Row 1: u = (1, 1): u u^T - I = [[0, 1], [1, 0]]; v = (1, 2): v v^T - I = [[0, 2], [2, 3]];
    #        elementwise product [[0, 2], [2, 0]], sum 4.
    # Row 2: u = (2, 0): [[3, 0], [0, -1]]; v = (2, 0.5): [[3, 1], [1, -0.75]];
    #        product [[9, 0], [0, 0.75]], sum 9.75.
    # Mean over the batch: (4 + 9.75) / 2 = 6.875.
    assert laplacian.repulsion(t(F_U), t(F_V)).item() == pytest.approx(6.875)


def test_weighted_repulsion_by_hand():
    # Weights [[2, 1], [1, 1]]: row 1 [[0, 2], [2, 0]] -> 4; row 2 [[18, 0], [0, 0.75]] ->
    # 18.75; mean (4 + 18.75) / 2 = 11.375.
    value = laplacian.repulsion(t(F_U), t(F_V), t([[2.0, 1.0], [1.0, 1.0]]))
    assert value.item() == pytest.approx(11.375)


def test_repulsion_uses_kronecker_delta_not_its_complement():
    # Orthonormal-looking rows: u = v = (1, 0). With the Kronecker delta, u u^T - I =
    # [[0, 0], [0, -1]], product [[0, 0], [0, 1]], sum 1. The printed "1 if j != k" would give
    # u u^T - (1 - I) = [[1, -1], [-1, 0]], product sum 3.
    assert laplacian.repulsion(t([[1.0, 0.0]]), t([[1.0, 0.0]])).item() == pytest.approx(1.0)


# --- GDO, its d = 2 form, the printed Eq. 5 ----------------------------------------------------


def test_gdo_loss_by_hand():
    # smoothness 1.5 + eta 0.5 * repulsion 6.875 = 1.5 + 3.4375 = 4.9375.
    value = laplacian.gdo_loss(t(F_S), t(F_NEXT), t(F_U), t(F_V), eta=0.5)
    assert value.item() == pytest.approx(4.9375)


G_S, G_NEXT, G_U, G_V = [1.0, 0.0], [0.0, 2.0], [1.0, 2.0], [0.0, 0.5]


def test_gdo_fiedler_loss_by_hand():
    # smoothness: g_s - g_next = [1, -2], squared [1, 4], mean 2.5, times 1/2: 1.25.
    # repulsion: (1 - 1)(0 - 1) + 2*1*0 = 0; (4 - 1)(0.25 - 1) + 2*2*0.5 = -2.25 + 2 = -0.25;
    #            mean -0.125.
    # eta 0.5: 1.25 + 0.5 * (-0.125) = 1.1875.
    value = laplacian.gdo_fiedler_loss(t(G_S), t(G_NEXT), t(G_U), t(G_V), eta=0.5)
    assert value.item() == pytest.approx(1.1875)


def test_gdo_printed_eq5_loss_by_hand():
    # smoothness 1.25 as above.
    # repulsion: (1 - 1)(0 - 1) + 1*0 = 0; (4 - 1)(0.25 - 1) + 4*0.25 = -2.25 + 1 = -1.25;
    #            mean -0.625.
    # eta 0.5: 1.25 + 0.5 * (-0.625) = 0.9375.
    value = laplacian.gdo_printed_eq5_loss(t(G_S), t(G_NEXT), t(G_U), t(G_V), eta=0.5)
    assert value.item() == pytest.approx(0.9375)


def test_gdo_fiedler_loss_is_gdo_on_constant_and_g():
    gen = torch.Generator().manual_seed(0)
    g_s, g_next, g_u, g_v = (torch.randn(64, generator=gen, dtype=torch.float64)
                             for _ in range(4))
    ones = torch.ones(64, dtype=torch.float64)

    def stack(g):
        return torch.stack([ones, g], dim=1)

    for eta in (0.05, 1.0, 3.0):
        expected = laplacian.gdo_loss(stack(g_s), stack(g_next), stack(g_u), stack(g_v), eta)
        actual = laplacian.gdo_fiedler_loss(g_s, g_next, g_u, g_v, eta)
        torch.testing.assert_close(actual, expected, rtol=1e-12, atol=1e-12)


# --- GGDO --------------------------------------------------------------------------------------


def test_ggdo_weights_by_hand():
    c, w = laplacian.ggdo_weights(3, torch.float64)
    # c_k = d - k + 1 for k = 1..3; w_jk = min(c_j, c_k).
    torch.testing.assert_close(c, t([3.0, 2.0, 1.0]))
    torch.testing.assert_close(w, t([[3.0, 2.0, 1.0], [2.0, 2.0, 1.0], [1.0, 1.0, 1.0]]))
    assert c.dtype == torch.float64 and w.dtype == torch.float64


def test_ggdo_loss_by_hand():
    # d = 2: c = [2, 1], w = [[2, 1], [1, 1]].
    # weighted smoothness 2.0 + eta 0.5 * weighted repulsion 11.375 = 2 + 5.6875 = 7.6875.
    value = laplacian.ggdo_loss(t(F_S), t(F_NEXT), t(F_U), t(F_V), eta=0.5)
    assert value.item() == pytest.approx(7.6875)


# --- ALLO --------------------------------------------------------------------------------------

DUALS = [[1.0, 5.0], [2.0, -1.0]]  # the upper entry 5 must play no part


def test_allo_loss_by_hand():
    # <f_j, f_k>_u = f_u^T f_u / B = [[5, 1], [1, 1]] / 2 = [[2.5, 0.5], [0.5, 0.5]];
    #   errors (lower triangle of inner - I) = [[1.5, 0], [0.5, -0.5]].
    # <f_j, f_k>_v = [[5, 3], [3, 4.25]] / 2 = [[2.5, 1.5], [1.5, 2.125]];
    #   errors = [[1.5, 0], [1.5, 1.125]].
    # quadratic errors = [[2.25, 0], [0.75, -0.5625]], sum 2.4375.
    # duals . errors_u = 1*1.5 + 5*0 + 2*0.5 + (-1)(-0.5) = 3.0.
    # loss = smoothness 1.5 + 3.0 + barrier 2 * 2.4375 = 1.5 + 3 + 4.875 = 9.375.
    terms = laplacian.allo_loss(t(F_S), t(F_NEXT), t(F_U), t(F_V), t(DUALS), t(2.0))
    assert terms.loss.item() == pytest.approx(9.375)
    torch.testing.assert_close(terms.errors, t([[1.5, 0.0], [0.5, -0.5]]))
    torch.testing.assert_close(terms.quadratic_errors, t([[2.25, 0.0], [0.75, -0.5625]]))


def test_allo_loss_gradients_follow_the_stop_gradients():
    # Only the dual term, with beta_10 = 2 and beta_11 = 3 (no smoothness: f_s = f_next; no
    # barrier). err_jk = 1/B sum_b f_j(b) sg(f_k(b)), so
    #   d/d f_1(b) = (beta_10 f_0(b) + beta_11 f_1(b)) / B = (2 f_0(b) + 3 f_1(b)) / 2
    #              = [(2*1 + 3*1) / 2, (2*2 + 3*0) / 2] = [2.5, 2.0],
    #   d/d f_0(b) = beta_00 f_0(b) / B = 0: f_0 is never pushed towards f_1 (no j < k term),
    # and the diagonal counts once (the stop-gradient halves d<f, f>/df = 2 f).
    f_u = t(F_U).requires_grad_(True)
    duals = t([[0.0, 0.0], [2.0, 3.0]])
    f_s = t(F_S)
    terms = laplacian.allo_loss(f_s, f_s, f_u, t(F_V), duals, 0.0)
    terms.loss.backward()
    torch.testing.assert_close(f_u.grad, t([[0.0, 2.5], [0.0, 2.0]]))


def test_allo_loss_does_not_train_duals_or_barrier():
    duals = t(DUALS).requires_grad_(True)
    barrier = t(2.0).requires_grad_(True)
    f_u = t(F_U).requires_grad_(True)
    laplacian.allo_loss(t(F_S), t(F_NEXT), f_u, t(F_V), duals, barrier).loss.backward()
    assert duals.grad is None and barrier.grad is None
    assert f_u.grad is not None


def test_allo_dual_step_by_hand():
    terms = laplacian.allo_loss(t(F_S), t(F_NEXT), t(F_U), t(F_V), t(DUALS), t(2.0))
    # duals + 0.1 * errors = [[1 + 0.15, 5 + 0], [2 + 0.05, -1 - 0.05]], lower triangle kept:
    # [[1.15, 0], [2.05, -1.05]].
    # barrier growth = 2 * mean(max(quad, 0)) = 2 * (2.25 + 0 + 0.75 + 0) / 4 = 1.5: 2 -> 3.5.
    duals, barrier = laplacian.allo_dual_step(t(DUALS), t(2.0), terms, dual_lr=0.1,
                                              barrier_lr=2.0)
    torch.testing.assert_close(duals, t([[1.15, 0.0], [2.05, -1.05]]))
    assert barrier.item() == pytest.approx(3.5)
    # The barrier is clipped at max_barrier.
    _, clipped = laplacian.allo_dual_step(t(DUALS), t(2.0), terms, 0.1, 2.0, max_barrier=3.0)
    assert clipped.item() == pytest.approx(3.0)


def test_allo_eigenvalues_by_hand():
    # lambda_k = -beta_kk / 2: -(-0.5) / 2 = 0.25, -(-0.25) / 2 = 0.125.
    values = laplacian.allo_eigenvalues(t([[-0.5, 0.0], [3.0, -0.25]]))
    torch.testing.assert_close(values, t([0.25, 0.125]))


@pytest.mark.parametrize("loss", ["gdo", "ggdo", "allo"])
@pytest.mark.parametrize("shapes, match", [
    (((2,), (2,), (2, 2), (2, 2)), "f_s and f_next"),            # f_s not (batch, d)
    (((2, 2), (3, 2), (2, 2), (2, 2)), "f_s and f_next"),        # batch sizes differ
    (((2, 2), (2, 3), (2, 2), (2, 2)), "f_s and f_next"),        # d differs
    (((2, 2), (2, 2), (2, 3), (2, 3)), "f_u and f_v"),            # u, v have another d
    (((2, 2), (2, 2), (2, 2), (3, 2)), "f_u and f_v"),            # u, v batches differ
    (((2, 2), (2, 2), (2,), (2,)), "f_u and f_v"),                # u, v not (batch, d)
])
def test_losses_refuse_wrong_shapes(loss, shapes, match):
    f_s, f_next, f_u, f_v = (torch.zeros(s, dtype=torch.float64) for s in shapes)
    with pytest.raises(ValueError, match=match):
        if loss == "allo":
            laplacian.allo_loss(f_s, f_next, f_u, f_v, torch.zeros(2, 2, dtype=torch.float64),
                                2.0)
        elif loss == "gdo":
            laplacian.gdo_loss(f_s, f_next, f_u, f_v, 1.0)
        else:
            laplacian.ggdo_loss(f_s, f_next, f_u, f_v, 1.0)


def test_allo_loss_accepts_different_batch_sizes_for_pairs_and_states():
    terms = laplacian.allo_loss(torch.zeros(3, 2), torch.zeros(3, 2), torch.ones(5, 2),
                                torch.ones(5, 2), torch.zeros(2, 2), 1.0)
    assert torch.isfinite(terms.loss)


def test_allo_loss_refuses_duals_of_the_wrong_shape():
    with pytest.raises(ValueError, match="duals"):
        laplacian.allo_loss(t(F_S), t(F_NEXT), t(F_U), t(F_V), t([1.0, 2.0]), 2.0)
    with pytest.raises(ValueError, match="duals"):
        laplacian.allo_loss(t(F_S), t(F_NEXT), t(F_U), t(F_V), torch.zeros(3, 3), 2.0)


def test_single_function_losses_refuse_mismatched_shapes():
    with pytest.raises(ValueError, match="pairs of"):
        laplacian.gdo_fiedler_loss(torch.zeros(4), torch.zeros(4, 1), torch.zeros(4),
                                   torch.zeros(4), 1.0)
    with pytest.raises(ValueError, match="pairs of"):
        laplacian.gdo_printed_eq5_loss(torch.zeros(4), torch.zeros(4), torch.zeros(4, 1),
                                       torch.zeros(4), 1.0)


# --- the erratum, with exact expectations ------------------------------------------------------

OPEN_3X4 = "----\n----\n----\n"


def _exact_pairs(grid):
    """All (s, s') pairs replicated so that a plain mean is the exact expectation under
    rho(s) P(s, s') with rho uniform (grid probabilities are multiples of 1/4)."""
    P = random_walk_matrix(grid)
    counts = np.rint(4 * P).astype(np.int64)
    np.testing.assert_array_equal(counts / 4, P)
    s, s_next = np.nonzero(counts)
    reps = counts[s, s_next]
    return torch.as_tensor(np.repeat(s, reps)), torch.as_tensor(np.repeat(s_next, reps)), P


def _exact_objective(loss_fn, grid, eta):
    s, s_next, P = _exact_pairs(grid)
    n = grid.n_states
    # u, v over the full product of states: the mean over n^2 pairs is E_{u, v ~ rho x rho}.
    u = torch.arange(n).repeat_interleave(n)
    v = torch.arange(n).repeat(n)

    def objective(f):
        return loss_fn(f[s], f[s_next], f[u], f[v], eta)

    return objective, P


def _minimise(objective, n, seed):
    gen = torch.Generator().manual_seed(seed)
    f = torch.randn(n, generator=gen, dtype=torch.float64).requires_grad_(True)
    assert float(f.detach().std()) > 0.5
    opt = torch.optim.LBFGS([f], lr=1.0, max_iter=5000, tolerance_grad=1e-12,
                            tolerance_change=1e-16, history_size=50,
                            line_search_fn="strong_wolfe")

    def closure():
        opt.zero_grad()
        value = objective(f)
        value.backward()
        return value

    opt.step(closure)
    return f.detach().numpy()


@pytest.fixture(scope="module", params=["open3x4", "tworoom"])
def small_grid(request):
    if request.param == "open3x4":
        return parse_map(OPEN_3X4, name="open3x4")
    return load_map("tworoom")


def test_exact_objectives_match_their_closed_forms(small_grid):
    # printed: f^T (I - P) f / n + eta [(m - 1)^2 + m^2], m = E f^2;
    # corrected: f^T (I - P) f / n + eta [(m - 1)^2 + 2 (E f)^2].
    n, eta = small_grid.n_states, 0.7
    gen = torch.Generator().manual_seed(3)
    f = torch.randn(n, generator=gen, dtype=torch.float64)
    printed, P = _exact_objective(laplacian.gdo_printed_eq5_loss, small_grid, eta)
    corrected, _ = _exact_objective(laplacian.gdo_fiedler_loss, small_grid, eta)
    x = f.numpy()
    smooth = x @ (np.eye(n) - P) @ x / n
    m, mean = np.mean(x**2), np.mean(x)
    assert printed(f).item() == pytest.approx(smooth + eta * ((m - 1) ** 2 + m**2), rel=1e-12)
    assert corrected(f).item() == pytest.approx(smooth + eta * ((m - 1) ** 2 + 2 * mean**2),
                                                rel=1e-12)


@pytest.mark.parametrize("seed", [0, 1])
def test_printed_eq5_minimiser_is_a_constant(small_grid, seed):
    objective, _ = _exact_objective(laplacian.gdo_printed_eq5_loss, small_grid, eta=1.0)
    f = _minimise(objective, small_grid.n_states, seed)
    assert np.std(f) < 1e-3
    assert np.mean(f**2) == pytest.approx(0.5, abs=1e-6)
    # Its global minimum (m - 1)^2 + m^2 = 1/2 at m = 1/2, below its value at the (rescaled)
    # Fiedler vector: the printed objective prefers a constant to any informative f.
    assert objective(torch.as_tensor(f)).item() == pytest.approx(0.5, abs=1e-9)
    phi = fiedler_of_map(small_grid).vector
    phi = torch.as_tensor(phi * np.sqrt(small_grid.n_states / 2))  # E phi^2 = 1/2
    assert objective(phi).item() > 0.5 + 1e-4


@pytest.mark.parametrize("seed", [0, 1])
def test_corrected_eq5_minimiser_is_the_fiedler_vector(small_grid, seed):
    objective, _ = _exact_objective(laplacian.gdo_fiedler_loss, small_grid, eta=1.0)
    f = _minimise(objective, small_grid.n_states, seed)
    fd = fiedler_of_map(small_grid)
    assert eigenspace_cosine(f, fd.eigenspace) > 0.999
    assert np.mean(f) == pytest.approx(0.0, abs=1e-6)
    # On f = a phi_2: lambda_2 m + (m - 1)^2 is minimised at m = E f^2 = 1 - lambda_2 / 2 (eta 1).
    assert np.mean(f**2) == pytest.approx(1 - fd.lambda2 / 2, abs=1e-5)
    assert np.mean(f**2) == pytest.approx(1.0, abs=0.1)
