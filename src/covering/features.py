"""The Fourier basis (Konidaris, Osentoski & Thomas, AAAI 2011) over a box-bounded state.

    x = clip((s - low) / (high - low), 0, 1)        (normalised to the unit box)
    phi_i(s) = cos(pi * c_i . x)                     c_i in {0, ..., order}^dim

for every integer coefficient vector c_i (order + 1)^dim features, c = 0 the constant one.
Per-feature step sizes are alpha_i = alpha / ||c_i||, and alpha for c = 0 (Section 3 of the
paper), so high frequencies learn more slowly. States are clipped because Pinball velocities
can leave their nominal bounds after reflections.
"""

from __future__ import annotations

import itertools

import numpy as np


def fourier_coefficients(dim: int, order: int) -> np.ndarray:
    """All integer vectors in {0..order}^dim, (order + 1)^dim rows, c = 0 first."""
    if dim < 1 or order < 0:
        raise ValueError(f"the Fourier basis needs dim >= 1 and order >= 0, got {dim}, {order}")
    return np.array(list(itertools.product(range(order + 1), repeat=dim)), dtype=np.float64)


def fourier_features(unit_states: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
    """cos(pi c . x) for states already in [0, 1]^dim: (..., dim) -> (..., n_features)."""
    return np.cos(np.pi * (unit_states @ coefficients.T))


def step_sizes(coefficients: np.ndarray, alpha: float) -> np.ndarray:
    """alpha / ||c_i||, and alpha for c = 0."""
    norms = np.linalg.norm(coefficients, axis=1)
    return alpha / np.where(norms > 0, norms, 1.0)


class FourierBasis:
    """Fourier features of order `order` over the box [low, high]."""

    def __init__(self, low, high, order: int = 3):
        self.low = np.asarray(low, dtype=np.float64)
        self.high = np.asarray(high, dtype=np.float64)
        if self.low.ndim != 1 or self.low.shape != self.high.shape:
            raise ValueError(f"low and high must be vectors of one length, got shapes "
                             f"{self.low.shape} and {self.high.shape}")
        if not np.all(np.isfinite(self.low)) or not np.all(np.isfinite(self.high)) \
                or np.any(self.high <= self.low):
            raise ValueError("the Fourier basis needs finite bounds with high > low in every "
                             f"dimension, got low {self.low.tolist()}, high {self.high.tolist()}")
        self.order = int(order)
        self.coefficients = fourier_coefficients(self.low.size, self.order)

    @property
    def dim(self) -> int:
        return self.low.size

    @property
    def n_features(self) -> int:
        return self.coefficients.shape[0]

    def normalise(self, states: np.ndarray) -> np.ndarray:
        states = np.asarray(states, dtype=np.float64)
        if states.shape[-1] != self.dim:
            raise ValueError(f"states have {states.shape[-1]} components, the basis was built "
                             f"for {self.dim}")
        return np.clip((states - self.low) / (self.high - self.low), 0.0, 1.0)

    def __call__(self, states: np.ndarray) -> np.ndarray:
        return fourier_features(self.normalise(states), self.coefficients)

    def step_sizes(self, alpha: float) -> np.ndarray:
        return step_sizes(self.coefficients, alpha)

    def to_dict(self) -> dict:
        return {"low": self.low.tolist(), "high": self.high.tolist(), "order": self.order}

    @classmethod
    def from_dict(cls, data: dict) -> FourierBasis:
        return cls(data["low"], data["high"], data["order"])
