"""Exact graph Laplacians, Fiedler vectors, the cover-time bound and tabular covering options.

The ground truth that learned eigenfunctions are measured against (specs/algorithm.md, "Ground
truth for a grid world"). Deep covering options (Jinnai, Park, Machado & Konidaris, ICLR 2020)
approximate the second eigenfunction of the Laplacian L = I - P of the uniform random policy; its
eigenvalue lambda_2 (the algebraic connectivity) controls the cover time through Eq. 1,
E[C(G)] <= n^2 ln n / lambda_2 (1 + o(1)), and the learned f is the minimiser of the graph
drawing objective of Eq. 2, whose exact minimiser is computed here. Tabular covering options
(Jinnai, Park, Abel & Konidaris, "Discovering options for exploration by minimizing cover time",
ICML 2019) greedily connect the argmax and argmin of the Fiedler vector of D - A with a pair of
point options and recompute.

Everything here is a pure function of numpy / scipy arrays. Options and the Monte Carlo cover
time live in `covering.cover_time` and are re-exported here.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from covering.cover_time import (
    CoverTime,
    TabularOption,
    cover_time,
    execute_option,
    graph_cover_time,
    point_option,
)

if TYPE_CHECKING:
    from collections.abc import Sequence

    from covering.envs.gridmap import GridMap

__all__ = [
    "CoverTime", "CoveringOptions", "CoveringResult", "Fiedler", "TabularOption",
    "augmented_lambda2", "cover_time", "cover_time_bound", "covering_edges", "covering_options",
    "eigenpairs", "eigenspace_cosine", "execute_option", "fiedler", "fiedler_of_map",
    "graph_cover_time", "graph_laplacian", "laplacian_from_transitions", "normalized_laplacian",
    "point_option", "random_walk_matrix",
]

DENSE_MAX_N = 2000
"""Above this many states `eigenpairs` switches from dense eigh to sparse eigsh."""


# ----------------------------------------------------------------------------------------------
# Laplacians
# ----------------------------------------------------------------------------------------------


def random_walk_matrix(grid: GridMap) -> np.ndarray:
    """(n, n) transitions of the uniform random policy over 4 moves; a blocked move stays.

    Blocked moves put mass on the diagonal. Grid moves are reversible, so P is symmetric.
    """
    n = grid.n_states
    P = np.zeros((n, n))
    np.add.at(P, (np.repeat(np.arange(n), 4), np.asarray(grid.next_cell).ravel()), 0.25)
    return P


def graph_laplacian(adj):
    """Combinatorial Laplacian D - A of a symmetric non-negative (weighted) adjacency.

    Dense in, dense out; a scipy sparse matrix in gives a CSR matrix out.
    """
    A = _check_square("adj", adj, non_negative=True)
    _check_symmetric("adj", A)
    degree = np.asarray(A.sum(axis=1)).ravel()
    if sp.issparse(A):
        return (sp.diags(degree) - A).tocsr()
    return np.diag(degree) - A


def normalized_laplacian(adj):
    """Normalised Laplacian I - D^-1/2 A D^-1/2 (Chung's convention: 0 on isolated nodes)."""
    A = _check_square("adj", adj, non_negative=True)
    _check_symmetric("adj", A)
    degree = np.asarray(A.sum(axis=1)).ravel()
    d_inv_sqrt = np.where(degree > 0, 1.0 / np.sqrt(np.where(degree > 0, degree, 1.0)), 0.0)
    if sp.issparse(A):
        D = sp.diags(d_inv_sqrt)
        return (sp.diags((degree > 0).astype(float)) - D @ A @ D).tocsr()
    return np.diag((degree > 0).astype(float)) - d_inv_sqrt[:, None] * A * d_inv_sqrt[None, :]


def laplacian_from_transitions(P: np.ndarray, rho: np.ndarray | None = None) -> np.ndarray:
    """Symmetric Laplacian of a finite row-stochastic transition matrix P.

    If P is symmetric, L = I - P (rho is then uniform and ignored); on a grid map with the
    uniform random policy this is (D - A) / 4. Otherwise L = I - (S + S^T) / 2 with
    S = R^1/2 P R^-1/2, R = diag(rho), the Laplacian of a directed chain (Chung 2005): its
    eigenvectors phi give f = R^-1/2 phi, the eigenfunctions of the additive reversibilisation
    I - (P + P*) / 2, which is self-adjoint under the rho-weighted inner product that Eq. 2
    uses. `rho` must be the (positive) stationary distribution; it is computed when None.
    """
    P = _check_square("P", P, non_negative=True)
    if sp.issparse(P):
        P = P.toarray()
    row_sums = P.sum(axis=1)
    if not np.allclose(row_sums, 1.0, atol=1e-8):
        i = int(np.argmax(np.abs(row_sums - 1.0)))
        raise ValueError(f"P is not row-stochastic: row {i} sums to {row_sums[i]:.6g}; "
                         "normalise each row to sum to 1")
    n = P.shape[0]
    if np.allclose(P, P.T, rtol=0.0, atol=1e-12):
        return np.eye(n) - (P + P.T) / 2
    rho = _stationary(P) if rho is None else _check_rho(P, rho)
    sqrt_rho = np.sqrt(rho)
    S = sqrt_rho[:, None] * P / sqrt_rho[None, :]
    return np.eye(n) - (S + S.T) / 2


def _stationary(P: np.ndarray) -> np.ndarray:
    values, vectors = np.linalg.eig(P.T)
    ones = np.flatnonzero(np.abs(values - 1.0) < 1e-8)
    if ones.size != 1:
        raise ValueError(f"P has {ones.size} stationary distributions (it is reducible or "
                         "periodic-degenerate): pass rho explicitly")
    rho = np.real(vectors[:, ones[0]])
    return _check_rho(P, rho / rho.sum())


def _check_rho(P: np.ndarray, rho: np.ndarray) -> np.ndarray:
    rho = np.asarray(rho, dtype=np.float64)
    if rho.shape != (P.shape[0],) or not np.all(np.isfinite(rho)):
        raise ValueError(f"rho must be a finite vector of shape ({P.shape[0]},), got {rho.shape}")
    if (rho <= 1e-12).any() or not np.isclose(rho.sum(), 1.0):
        raise ValueError("rho must be positive and sum to 1: drop transient states from P first")
    if not np.allclose(rho @ P, rho, atol=1e-8):
        raise ValueError("rho is not stationary for P (rho P != rho): pass rho=None to compute it")
    return rho


# ----------------------------------------------------------------------------------------------
# Eigenpairs and the Fiedler vector
# ----------------------------------------------------------------------------------------------


def eigenpairs(L, k: int, *, sparse: bool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The k smallest eigenvalues (ascending) and unit eigenvectors (columns) of symmetric L.

    Dense `numpy.linalg.eigh` up to DENSE_MAX_N states, else (or when sparse=True) scipy's
    `eigsh` in shift-invert mode just below 0 (L is PSD for every Laplacian here) with a fixed
    start vector, so results are reproducible. Each eigenvector's sign is fixed so that its
    first clearly non-zero entry is positive.
    """
    L = _check_square("L", L)
    _check_symmetric("L", L)
    n = L.shape[0]
    if not 1 <= int(k) <= n:
        raise ValueError(f"k must be in 1..{n} for a {n}x{n} matrix, got {k}")
    use_sparse = n > DENSE_MAX_N if sparse is None else bool(sparse)
    if use_sparse and k < n - 1:
        Ls = sp.csc_matrix(L)
        sigma = -1e-3 * max(1.0, float(np.abs(Ls.diagonal()).max()))
        v0 = np.random.default_rng(0).standard_normal(n)
        try:
            values, vectors = spla.eigsh(Ls, k=k, sigma=sigma, which="LM", v0=v0)
        except (RuntimeError, spla.ArpackNoConvergence):
            values, vectors = spla.eigsh(Ls, k=k, which="SA", v0=v0, maxiter=100 * n)
        order = np.argsort(values)
        values, vectors = values[order], vectors[:, order]
    else:
        dense = L.toarray() if sp.issparse(L) else L
        values, vectors = np.linalg.eigh(dense)
        values, vectors = values[:k], vectors[:, :k]
    return values, _fix_signs(vectors)


def _fix_signs(vectors: np.ndarray) -> np.ndarray:
    vectors = np.array(vectors, dtype=np.float64)
    for c in range(vectors.shape[1]):
        v = vectors[:, c]
        first = v[np.argmax(np.abs(v) > 1e-6 * np.abs(v).max())]
        if first < 0:
            vectors[:, c] = -v
    return vectors


@dataclass(frozen=True, eq=False)
class Fiedler:
    """The second-smallest eigenvalue of a Laplacian and its eigenspace."""

    lambda2: float
    """Second-smallest eigenvalue (algebraic connectivity; Eq. 1's lambda_2)."""
    vector: np.ndarray
    """(n,) unit-norm eigenvector of lambda2 (one of many when `multiplicity` > 1)."""
    multiplicity: int
    """Dimension of the lambda2 eigenspace (eigenvalues within the relative tolerance)."""
    eigenspace: np.ndarray
    """(n, multiplicity) orthonormal basis of the lambda2 eigenspace; column 0 is `vector`."""


def fiedler(L, *, rtol: float = 1e-6) -> Fiedler:
    """Fiedler value, vector and eigenspace of a symmetric Laplacian L.

    Eigenvalue i >= 1 counts towards lambda_2's multiplicity when |lambda_i - lambda_2| <=
    rtol |lambda_2| + 100 n eps max|diag L| (the absolute part keeps a zero lambda_2 of a
    disconnected graph meaningful).
    """
    L = _check_square("L", L)
    n = L.shape[0]
    if n < 2:
        raise ValueError("L has one state: a Fiedler vector needs at least 2")
    diag = L.diagonal() if sp.issparse(L) else np.diag(L)
    atol = 100 * n * np.finfo(np.float64).eps * max(1.0, float(np.abs(diag).max()))
    k = n if n <= DENSE_MAX_N else min(n, 8)
    while True:
        values, vectors = eigenpairs(L, k)
        lambda2 = float(values[1])
        same = np.abs(values[1:] - lambda2) <= rtol * abs(lambda2) + atol
        m = int(np.argmin(same)) if not same.all() else same.size
        if m < same.size or k == n:
            break
        k = min(n, 2 * k)
    basis, r = np.linalg.qr(vectors[:, 1:1 + m])
    basis = basis * np.sign(np.diag(r))[None, :]
    return Fiedler(lambda2=lambda2, vector=vectors[:, 1].copy(), multiplicity=m,
                   eigenspace=basis)


def fiedler_of_map(grid: GridMap, *, rtol: float = 1e-6) -> Fiedler:
    """Fiedler data of I - P for the uniform random policy on a grid map (= (D - A) / 4)."""
    return fiedler(laplacian_from_transitions(random_walk_matrix(grid)), rtol=rtol)


def eigenspace_cosine(f: np.ndarray, basis: np.ndarray) -> float:
    """Quality of a learned eigenfunction: |cosine| between centred f and span(basis).

    Returns ||proj(f - mean f)|| / ||f - mean f|| in [0, 1], the projection being onto the span
    of the columns of `basis` (an (n,) vector or (n, m) matrix, orthonormalised here). For one
    vector this is |cos(f - mean f, v)|; for a repeated lambda_2 pass `Fiedler.eigenspace`, so
    any rotation within the eigenspace scores 1. A constant f scores 0.
    """
    f = np.asarray(f, dtype=np.float64)
    basis = np.asarray(basis, dtype=np.float64)
    if f.ndim != 1:
        raise ValueError(f"f must be 1-D (one value per state), got shape {f.shape}")
    if basis.ndim == 1:
        basis = basis[:, None]
    if basis.ndim != 2 or basis.shape[0] != f.shape[0] or basis.shape[1] == 0:
        raise ValueError(f"basis must be ({f.shape[0]},) or ({f.shape[0]}, m) to match f, got "
                         f"shape {basis.shape}")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(basis))):
        raise ValueError("f or basis has NaN or infinite entries")
    centred = f - f.mean()
    norm = float(np.linalg.norm(centred))
    if norm == 0.0:
        return 0.0
    u, s, _ = np.linalg.svd(basis, full_matrices=False)
    u = u[:, s > 1e-10 * s.max()] if s.max() > 0 else u[:, :0]
    return float(min(1.0, np.linalg.norm(u.T @ centred) / norm))


def cover_time_bound(n: int, lambda2: float) -> float:
    """The paper's Eq. 1 upper bound on expected cover time, n^2 ln n / lambda_2 (no 1 + o(1))."""
    if int(n) < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    if not lambda2 > 0:
        raise ValueError(f"lambda2 must be > 0 (a connected graph), got {lambda2}")
    return float(n) ** 2 * float(np.log(n)) / float(lambda2)


# ----------------------------------------------------------------------------------------------
# Tabular covering options (Jinnai et al. 2019)
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CoveringResult:
    """Edges added greedily by covering options, and lambda_2 of D - A along the way."""

    edges: list[tuple[int, int]]
    """The added edges (argmax, argmin of the Fiedler vector), in order."""
    lambda2: list[float]
    """len(edges) + 1 values: lambda_2 of D - A before and after each added edge."""


@dataclass(frozen=True)
class CoveringOptions:
    """Point options from covering edges: for edge k, options 2k (i -> j) and 2k + 1 (j -> i)."""

    options: tuple[TabularOption, ...]
    """The point options, two per edge."""
    edges: list[tuple[int, int]]
    """The added edges, in order."""
    lambda2: list[float]
    """lambda_2 of D - A before and after each added edge."""


def covering_edges(adj, n_edges: int) -> CoveringResult:
    """Greedily add `n_edges` edges between the argmax and argmin of the Fiedler vector of D - A.

    Each added edge adds weight 1 to the (possibly already weighted) adjacency, and the Fiedler
    vector is recomputed on the augmented graph. When lambda_2 is repeated the vector is the
    first one `eigenpairs` returns, so the choice is deterministic but arbitrary.
    """
    if int(n_edges) < 0:
        raise ValueError(f"n_edges must be >= 0, got {n_edges}")
    A = _check_square("adj", adj, non_negative=True)
    _check_symmetric("adj", A)
    A = A.tolil() if sp.issparse(A) else A.copy()
    edges: list[tuple[int, int]] = []
    lambda2: list[float] = []
    while True:
        fd = fiedler(graph_laplacian(A.tocsr() if sp.issparse(A) else A))
        lambda2.append(fd.lambda2)
        if len(edges) == n_edges:
            return CoveringResult(edges=edges, lambda2=lambda2)
        i, j = int(np.argmax(fd.vector)), int(np.argmin(fd.vector))
        A[i, j] += 1.0
        A[j, i] += 1.0
        edges.append((i, j))


def covering_options(grid: GridMap, n_options: int) -> CoveringOptions:
    """`n_options` point options from n_options / 2 covering edges of the map's graph, each way."""
    if int(n_options) < 0 or int(n_options) % 2:
        raise ValueError(f"n_options must be even and >= 0 (each covering edge gives one point "
                         f"option each way), got {n_options}: ask for "
                         f"{max(0, 2 * ((int(n_options) + 1) // 2))}")
    result = covering_edges(grid.adjacency(), int(n_options) // 2)
    options = tuple(point_option(grid, a, b) for i, j in result.edges for a, b in ((i, j), (j, i)))
    return CoveringOptions(options=options, edges=result.edges, lambda2=result.lambda2)


def augmented_lambda2(grid: GridMap, options: Sequence[TabularOption]) -> float | None:
    """lambda_2 of D - A with each point option's (source, target) added as an edge.

    An option s -> t and one t -> s make one edge (covering options come in such pairs): edge
    {s, t} gets weight max(#(s -> t), #(t -> s)). None when some option is not a point option
    (initiation or termination is not a single state).
    """
    counts: Counter[tuple[int, int]] = Counter()
    for option in options:
        if option.initiation.sum() != 1 or option.termination.sum() != 1:
            return None
        if option.n_states != grid.n_states:
            raise ValueError(f"an option has {option.n_states} states but the map has "
                             f"{grid.n_states}: build it from this map")
        counts[int(np.argmax(option.initiation)), int(np.argmax(option.termination))] += 1
    A = grid.adjacency()
    for s, t in {(min(e), max(e)) for e in counts if e[0] != e[1]}:
        weight = max(counts[s, t], counts[t, s])
        A[s, t] += weight
        A[t, s] += weight
    return fiedler(graph_laplacian(A)).lambda2


# ----------------------------------------------------------------------------------------------
# Input checks
# ----------------------------------------------------------------------------------------------


def _check_square(name: str, matrix, *, non_negative: bool = False):
    if sp.issparse(matrix):
        M = sp.csr_matrix(matrix, dtype=np.float64)
        data = M.data
    else:
        try:
            M = np.asarray(matrix, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a numeric (n, n) matrix") from None
        data = M
    if M.ndim != 2 or M.shape[0] != M.shape[1] or M.shape[0] == 0:
        raise ValueError(f"{name} must be a square (n, n) matrix with n >= 1, got shape "
                         f"{M.shape}")
    if not np.all(np.isfinite(data)):
        raise ValueError(f"{name} has {int((~np.isfinite(data)).sum())} NaN or infinite "
                         "entries: fix them before taking a spectrum")
    if non_negative and data.size and data.min() < 0:
        raise ValueError(f"{name} has negative entries (min {data.min():.3g}): weights and "
                         "probabilities must be >= 0")
    return M


def _check_symmetric(name: str, M, atol: float = 1e-10) -> None:
    gap = abs(M - M.T).max() if sp.issparse(M) else np.abs(M - M.T).max()
    if gap > atol:
        raise ValueError(f"{name} is not symmetric (max |M - M^T| = {gap:.3g}): symmetrise it "
                         "or use laplacian_from_transitions for a directed chain")
