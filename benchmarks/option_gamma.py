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


if __name__ == "__main__":
    main()
