"""Small MDPs whose answers are known by hand, shared by the value learners' tests."""

import numpy as np

from covering.types import Transitions

GAMMA = 0.9


def chain_dataset(n_states: int = 6):
    """A deterministic chain 0 .. n-1, actions 0 = left (wall at 0) and 1 = right; entering
    the last state pays 1 and ends. Every (state, action) appears once; one-hot features."""
    states, actions, next_states = [], [], []
    for s in range(n_states - 1):
        for a in (0, 1):
            states.append(s)
            actions.append(a)
            next_states.append(max(s - 1, 0) if a == 0 else s + 1)
    states, actions, next_states = map(np.array, (states, actions, next_states))
    eye = np.eye(n_states)
    terminal = next_states == n_states - 1
    return eye[states], actions, terminal.astype(float), eye[next_states], terminal


def chain_q_star(n_states: int = 6) -> np.ndarray:
    """Q*(s, a) by hand: right from s reaches the end in n - 1 - s steps, paying gamma^(steps
    - 1); left first moves to max(s - 1, 0)."""
    v = np.array([GAMMA ** (n_states - 2 - s) for s in range(n_states - 1)])
    q = np.zeros((n_states - 1, 2))
    q[:, 1] = v
    q[:, 0] = [GAMMA * v[max(s - 1, 0)] for s in range(n_states - 1)]
    return q


def corridor_data(rng: np.random.Generator, n: int = 4000) -> Transitions:
    """A 1-d corridor x in [0, 1] with actions 0 = -0.05 and 1 = +0.05, sampled uniformly."""
    obs = rng.uniform(0, 1, size=(n, 1))
    action = rng.integers(0, 2, size=n)
    return Transitions(obs, action, corridor_step(obs, action), np.zeros(n, dtype=bool))


def corridor_step(x: np.ndarray, action: np.ndarray) -> np.ndarray:
    return np.clip(x + np.where(action == 1, 0.05, -0.05)[:, None], 0, 1)


def continuous_corridor_data(rng: np.random.Generator, n: int = 4000) -> Transitions:
    """The corridor with a continuous action a in [-1, 1]: x' = clip(x + 0.05 a, 0, 1)."""
    obs = rng.uniform(0, 1, size=(n, 1))
    action = rng.uniform(-1, 1, size=(n, 1))
    return Transitions(obs, action, continuous_corridor_step(obs, action),
                       np.zeros(n, dtype=bool))


def continuous_corridor_step(x: np.ndarray, action: np.ndarray) -> np.ndarray:
    return np.clip(x + 0.05 * np.clip(action, -1, 1), 0, 1)


def walk_corridor(option, steps: int, step=corridor_step) -> np.ndarray:
    """Run `option` greedily for `steps` steps from 50 states above its threshold (f = x);
    a walk stays where it enters the termination set."""
    x = np.linspace(option.threshold + 0.01, 1.0, 50)[:, None]
    for _ in range(steps):
        x = np.where(option.termination(x)[:, None], x, step(x, option.policy(x)))
    return x
