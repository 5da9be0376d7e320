"""Graph-drawing objectives for Laplacian eigenfunctions, as pure losses on minibatches.

Each loss takes the learned functions evaluated on a minibatch: `f_s`, `f_next` (B, d) at the two
ends of sampled transitions (s, s') from H, and `f_u`, `f_v` (B, d) at states u, v drawn
independently from rho, the state distribution of H. Minimising the smoothness term
1/2 E[(f(s) - f(s'))^2] = <f, (I - P) f>_rho subject to orthonormality under rho recovers the
smallest eigenvectors of the Laplacian I - P (specs/algorithm.md).

- GDO, the paper's Eq. 3 (Wu, Tucker & Nachum 2019, Eq. 6), with delta_jk the Kronecker delta
  (the paper prints 1 if j != k: an erratum).
- The paper's Eq. 5 (d = 2, f_1 = 1), corrected: the repulsive term is
  (f(u)^2 - 1)(f(v)^2 - 1) + 2 f(u) f(v). As printed, f(u)^2 f(v)^2 replaces the cross term and
  the minimiser is a constant with E f^2 = 1/2 (`gdo_printed_eq5_loss`, kept to show it).
- GGDO (Wang et al. 2021): smoothness weights c_k = d - k + 1, repulsive weights min(c_j, c_k).
- ALLO (Gomez, Bowling & Machado 2024): augmented Lagrangian with stop-gradients; at its
  equilibrium the dual variables satisfy beta_kk = -2 lambda_k.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor


def _check_pairs(f_s: Tensor, f_next: Tensor, f_u: Tensor, f_v: Tensor) -> None:
    if f_s.ndim != 2 or f_s.shape != f_next.shape:
        raise ValueError(f"f_s and f_next must both be (batch, d), got {tuple(f_s.shape)} and "
                         f"{tuple(f_next.shape)}")
    if f_u.shape != f_v.shape or f_u.ndim != 2 or f_u.shape[1] != f_s.shape[1]:
        raise ValueError(f"f_u and f_v must both be (batch, {f_s.shape[1]}), got "
                         f"{tuple(f_u.shape)} and {tuple(f_v.shape)}")


def smoothness(f_s: Tensor, f_next: Tensor, weights: Tensor | None = None) -> Tensor:
    """1/2 E[sum_k c_k (f_k(s) - f_k(s'))^2]; c_k = 1 without weights. Eq. 3, first term."""
    sq = (f_s - f_next).pow(2)
    if weights is not None:
        sq = sq * weights
    return 0.5 * sq.sum(dim=1).mean()


def repulsion(f_u: Tensor, f_v: Tensor, weights: Tensor | None = None) -> Tensor:
    """E[sum_jk w_jk (f_j(u) f_k(u) - delta_jk)(f_j(v) f_k(v) - delta_jk)]. Eq. 3, second term.

    An unbiased estimate of sum_jk w_jk (<f_j, f_k>_rho - delta_jk)^2, since u and v are drawn
    independently.
    """
    d = f_u.shape[1]
    eye = torch.eye(d, dtype=f_u.dtype, device=f_u.device)
    outer_u = f_u[:, :, None] * f_u[:, None, :] - eye
    outer_v = f_v[:, :, None] * f_v[:, None, :] - eye
    prod = outer_u * outer_v
    if weights is not None:
        prod = prod * weights
    return prod.sum(dim=(1, 2)).mean()


def gdo_loss(f_s: Tensor, f_next: Tensor, f_u: Tensor, f_v: Tensor, eta: float) -> Tensor:
    """The graph-drawing objective, Eq. 3 with the Kronecker delta."""
    _check_pairs(f_s, f_next, f_u, f_v)
    return smoothness(f_s, f_next) + eta * repulsion(f_u, f_v)


def _check_single(g_s: Tensor, g_next: Tensor, g_u: Tensor, g_v: Tensor) -> None:
    if g_s.ndim != 1 or g_s.shape != g_next.shape or g_u.ndim != 1 or g_u.shape != g_v.shape:
        raise ValueError(f"g_s, g_next and g_u, g_v must be pairs of (batch,) vectors, got "
                         f"{tuple(g_s.shape)}, {tuple(g_next.shape)}, {tuple(g_u.shape)}, "
                         f"{tuple(g_v.shape)}")


def gdo_fiedler_loss(g_s: Tensor, g_next: Tensor, g_u: Tensor, g_v: Tensor,
                     eta: float) -> Tensor:
    """The paper's Eq. 5 corrected: Eq. 3 with d = 2 and f_1 = 1, f_2 = g. Inputs are (B,).

    1/2 E[(g(s) - g(s'))^2] + eta E[(g(u)^2 - 1)(g(v)^2 - 1) + 2 g(u) g(v)].
    The cross term 2 g(u) g(v) estimates 2 (E g)^2 and enforces E g = 0.
    """
    _check_single(g_s, g_next, g_u, g_v)
    rep = (g_u.pow(2) - 1) * (g_v.pow(2) - 1) + 2 * g_u * g_v
    return 0.5 * (g_s - g_next).pow(2).mean() + eta * rep.mean()


def gdo_printed_eq5_loss(g_s: Tensor, g_next: Tensor, g_u: Tensor, g_v: Tensor,
                         eta: float) -> Tensor:
    """The paper's Eq. 5 exactly as printed. Degenerate: do not train with it.

    Its repulsive term (g(u)^2 - 1)(g(v)^2 - 1) + g(u)^2 g(v)^2 has expectation
    (m - 1)^2 + m^2 with m = E g^2, minimised by m = 1/2, and the smoothness term is zero for a
    constant: so a constant g = 1/sqrt(2) is a global minimiser.
    """
    _check_single(g_s, g_next, g_u, g_v)
    rep = (g_u.pow(2) - 1) * (g_v.pow(2) - 1) + g_u.pow(2) * g_v.pow(2)
    return 0.5 * (g_s - g_next).pow(2).mean() + eta * rep.mean()


def rayleigh_scale(f_s: Tensor, f_next: Tensor, f_u: Tensor) -> Tensor:
    """sum_k 1/2 E[(f_k(s) - f_k(s'))^2] / sum_k Var_rho(f_k), detached: the Rayleigh quotient
    of the current functions, i.e. the scale of the eigenvalues they are converging to.

    The penalty form of Eq. 3 has the minimiser f = c v with c^2 = 1 - lambda / (2 eta), so it
    collapses to f = 0 when eta < lambda / 2, while a large eta drowns the smoothness signal
    (specs/algorithm.md measured eta = 1 stalling on grids). Multiplying eta by this scale keeps
    the two terms matched whatever the spectrum: the trainer's `eta_scale="rayleigh"`.
    """
    smooth = 0.5 * (f_s - f_next).pow(2).mean(dim=0).sum()
    spread = f_u.var(dim=0).sum().clamp(min=1e-12)
    return (smooth / spread).detach()


def ggdo_weights(d: int, dtype=torch.float32) -> tuple[Tensor, Tensor]:
    """GGDO weights: c_k = d - k + 1 (k = 1..d) and the matrix min(c_j, c_k)."""
    c = torch.arange(d, 0, -1, dtype=dtype)
    return c, torch.minimum(c[:, None], c[None, :])


def ggdo_loss(f_s: Tensor, f_next: Tensor, f_u: Tensor, f_v: Tensor, eta: float) -> Tensor:
    """Generalized graph drawing (Wang et al. 2021): weighted Eq. 3 that orders the functions."""
    _check_pairs(f_s, f_next, f_u, f_v)
    c, w = ggdo_weights(f_s.shape[1], f_s.dtype)
    return smoothness(f_s, f_next, c.to(f_s.device)) + eta * repulsion(f_u, f_v, w.to(f_s.device))


class AlloTerms(NamedTuple):
    loss: Tensor
    """Scalar to minimise over the network parameters."""
    errors: Tensor
    """(d, d) lower-triangular constraint errors <f_j, f_k> - delta_jk (no gradient)."""
    quadratic_errors: Tensor
    """(d, d) lower-triangular products of the errors on the two independent batches."""


def allo_loss(f_s: Tensor, f_next: Tensor, f_u: Tensor, f_v: Tensor, duals: Tensor,
              barrier: Tensor | float) -> AlloTerms:
    """ALLO's augmented Lagrangian for the network (Gomez, Bowling & Machado 2024, Eq. 6).

    Inner products use a stop-gradient on their second argument and only j >= k enters, so
    f_j is pushed orthogonal to f_k for k < j but never the other way round: this asymmetry
    makes the sorted eigenvectors the only stable equilibrium.
    """
    _check_pairs(f_s, f_next, f_u, f_v)
    d = f_s.shape[1]
    if duals.shape != (d, d):
        raise ValueError(f"duals must be a ({d}, {d}) matrix, got {tuple(duals.shape)}")
    eye = torch.eye(d, dtype=f_s.dtype, device=f_s.device)
    inner_u = f_u.T @ f_u.detach() / f_u.shape[0]
    inner_v = f_v.T @ f_v.detach() / f_v.shape[0]
    # inner[j, k] = <f_j, sg(f_k)>: gradient reaches f_j only; keep j >= k.
    err_u = torch.tril(inner_u - eye)
    err_v = torch.tril(inner_v - eye)
    quad = err_u * err_v
    loss = (smoothness(f_s, f_next) + (duals.detach() * err_u).sum()
            + torch.as_tensor(barrier).detach() * quad.sum())
    return AlloTerms(loss=loss, errors=err_u.detach(), quadratic_errors=quad.detach())


def allo_dual_step(duals: Tensor, barrier: Tensor, terms: AlloTerms, dual_lr: float,
                   barrier_lr: float, max_barrier: float = 1e4) -> tuple[Tensor, Tensor]:
    """Gradient ascent on the duals, and a slow increase of the barrier coefficient.

    d(loss)/d(duals) is the error matrix, so ascent adds it; the barrier grows with the mean
    positive quadratic error and is clipped.
    """
    new_duals = torch.tril(duals + dual_lr * terms.errors)
    growth = barrier_lr * terms.quadratic_errors.clamp(min=0).mean()
    return new_duals, torch.clamp(barrier + growth, max=max_barrier)


def allo_eigenvalues(duals: Tensor) -> Tensor:
    """Eigenvalue estimates lambda_k = -beta_kk / 2 at ALLO's equilibrium."""
    return -0.5 * torch.diagonal(duals)
