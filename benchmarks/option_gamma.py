"""Option policies by Fourier Q-learning on the pseudo-reward f(s) - f(s'), by discount.

f is the column x of a grid, so the termination set (k = 20) is the left edge. For each map,
discount, step normalisation and Fourier order, prints how many initiation cells the greedy
policy leads into the termination set within 200 steps. The pseudo-reward is potential-based
shaping of a zero reward: its returns telescope, and the gap between actions shrinks with
1 - gamma until linear function approximation cannot resolve it.

    python benchmarks/option_gamma.py
"""

from __future__ import annotations

import numpy as np

from covering.config import QConfig
from covering.envs import load_map
from covering.envs.grid import cell_observations
from covering.features import FourierBasis
from covering.learners.qlearning import FourierPolicyLearner
from covering.options import build_option
from covering.sampling import sample_grid_transitions


class Column:
    def __init__(self, sign: float = 1.0):
        self.sign = sign

    def __call__(self, obs):
        return self.sign * np.asarray(obs, dtype=np.float64)[:, 0]

    def flipped(self):
        return Column(-self.sign)


def reached(grid, option, cells) -> tuple[int, int]:
    starts = np.flatnonzero(option.initiation(cells))
    ok = 0
    for cell in starts:
        for _ in range(200):
            if option.termination(cells[cell][None])[0]:
                break
            cell = int(grid.next_cell[cell, int(option.policy(cells[cell][None])[0])])
        ok += bool(option.termination(cells[cell][None])[0])
    return ok, starts.size


def step_stability() -> None:
    """Largest |weight| after 20 passes over 1000 random transitions in Pinball's 4-d box
    (order 3, 256 features, random rewards), with and without the normalised step."""
    from covering.learners.qlearning import LinearQ

    basis = FourierBasis([0, 0, -3, -3], [1, 1, 3, 3], order=3)
    print("\n| step | max abs weight after 20 passes |\n|---|---:|")
    for normalised in (True, False):
        rng = np.random.default_rng(0)
        phi = basis(rng.uniform([0, 0, -3, -3], [1, 1, 3, 3], size=(1000, 4)))
        q = LinearQ(basis, 5, QConfig(normalised=normalised))
        with np.errstate(all="ignore"):
            q.fit_offline(phi[:-1], rng.integers(5, size=999), rng.normal(size=999), phi[1:],
                          np.zeros(999, dtype=bool), 20, rng)
        name = "normalised" if normalised else "plain alpha / norm(c)"
        print(f"| {name} | {np.abs(q.weights).max():.4g} |")


def main() -> None:
    print("| map | gamma | normalised | order | cells that reach the termination set |")
    print("|---|---:|---|---:|---:|")
    for name in ("9x9grid", "fourroom"):
        grid = load_map(name)
        data = sample_grid_transitions(grid, 20_000, 50, np.random.default_rng(0),
                                       obs_kind="xy", start="uniform")
        cells = cell_observations(grid, "xy")
        for gamma in (0.99, 0.9):
            for normalised in (True, False):
                for order in (3, 5):
                    learner = FourierPolicyLearner(
                        FourierBasis([0, 0], [1, 1], order=order), 4,
                        QConfig(order=order, gamma=gamma, normalised=normalised), passes=20)
                    option, _ = build_option(data, Column(), 20, learner, orient="none",
                                             rng=np.random.default_rng(0))
                    ok, total = reached(grid, option, cells)
                    print(f"| {name} | {gamma} | {normalised} | {order} | {ok}/{total} |")
    step_stability()


if __name__ == "__main__":
    main()
