"""Tests for covering.envs.pinball.physics: golden trajectories and hand-computed steps.

The golden files (shared/data/pinball/golden, format in its README) were produced by rlpy's
Pinball; every state must match within 1e-9 and the termination step exactly, through the
one-ball function, the batched kernel and the benchmark's pure-Python baseline. The small cases
below are worked by hand: r = 0.02 moves a ball v * 0.001 per substep.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from benchmark_scripts import load_benchmark

from covering.envs.pinball import load_config, parse_config, step, step_ball, step_batch

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT.parent / "shared" / "data" / "pinball" / "golden"
GOLDEN_FILES = sorted(GOLDEN.glob("*.json")) if GOLDEN.is_dir() else []
needs_golden = pytest.mark.skipif(not GOLDEN_FILES,
                                  reason=f"{GOLDEN} not found (shared/ beside the clone)")
TOL = 1e-9
PLUS_X, PLUS_Y, MINUS_X, MINUS_Y, NONE = 0, 1, 2, 3, 4

# A floor whose top edge is y = 0.01, and a target far away; no other walls.
FLOOR = "polygon 0.0 0.0 1.0 0.0 1.0 0.01 0.0 0.01\n"
OPEN = "ball 0.02\ntarget 0.9 0.9 0.04\nstart 0.2 0.2\n"


def load_golden(path: Path) -> dict:
    return json.loads(path.read_text())


def replay(golden: dict, step_fn) -> tuple[np.ndarray, int | None]:
    """States after each action (stopping at the goal) and the index of the goal step."""
    state = np.array(golden["start_state"], dtype=np.float64)
    states = []
    for t, action in enumerate(golden["actions"]):
        state, done = step_fn(state, action)
        states.append(np.asarray(state, dtype=np.float64))
        if done:
            return np.array(states), t
    return np.array(states), None


def assert_matches(golden: dict, states: np.ndarray, terminated_at) -> None:
    assert terminated_at == golden["terminated_at"]
    expected = np.array(golden["states"])
    assert states.shape == expected.shape
    worst = np.abs(states - expected).max(axis=1)
    bad = np.flatnonzero(worst > TOL)
    assert bad.size == 0, f"step {bad[0] if bad.size else -1} off by {worst.max():.3g}"


# --- golden trajectories -----------------------------------------------------------------------


@needs_golden
@pytest.mark.parametrize("path", GOLDEN_FILES, ids=[p.stem for p in GOLDEN_FILES])
def test_single_ball_step_replays_golden(path):
    golden = load_golden(path)
    config = load_config(golden["config"].removesuffix(".cfg"))
    states, terminated_at = replay(golden, lambda s, a: step(s, a, config))
    assert_matches(golden, states, terminated_at)


@needs_golden
@pytest.mark.parametrize("config_name", sorted({load_golden(p)["config"] for p in GOLDEN_FILES}))
def test_batched_kernel_replays_goldens_of_a_config_together(config_name):
    goldens = [g for g in map(load_golden, GOLDEN_FILES) if g["config"] == config_name]
    config = load_config(config_name.removesuffix(".cfg"))
    n, horizon = len(goldens), max(len(g["actions"]) for g in goldens)
    # Finished trajectories keep stepping (with NONE) and are no longer compared.
    actions = np.full((horizon, n), NONE, dtype=np.int64)
    for i, g in enumerate(goldens):
        actions[:len(g["actions"]), i] = g["actions"]
    states = np.array([g["start_state"] for g in goldens], dtype=np.float64)
    history = np.zeros((horizon, n, 4))
    first_goal = [None] * n
    for t in range(horizon):
        states, terminated = step_batch(states, actions[t], config)
        history[t] = states
        for i in np.flatnonzero(terminated):
            if first_goal[i] is None and t < len(goldens[i]["actions"]):
                first_goal[i] = int(t)
    for i, g in enumerate(goldens):
        length = len(g["states"])
        assert_matches(g, history[:length, i], first_goal[i])


@needs_golden
@pytest.mark.parametrize("stem", ["pinball_medium_gp1_seed1", "pinball_hard_single_seed2",
                                  "edge_duplicate_headon", "edge_convex_vertex",
                                  "edge_arena_corner", "edge_grazing_inside_threshold",
                                  "edge_parallel_overlap", "edge_bounds_x_high"])
def test_benchmark_baselines_replay_golden(stem):
    # The speed ratios compare equal work only if the baseline is the same physics.
    golden = load_golden(GOLDEN / f"{stem}.json")
    bench = load_benchmark("pinball_speed")
    model = bench.PyPinball(load_config(golden["config"].removesuffix(".cfg")))
    states, terminated_at = replay(golden, lambda s, a: model.step(tuple(map(float, s)), a))
    assert_matches(golden, states, terminated_at)
    states, terminated_at = replay(golden, lambda s, a: bench.flat_step(
        tuple(map(float, s)), a, model.radius, model.target, model.obstacles))
    assert_matches(golden, states, terminated_at)


# --- hand-computed steps -----------------------------------------------------------------------


def test_free_flight_impulse_and_drag():
    config = parse_config(OPEN + FLOOR)
    # v = (0.2, 0); 20 substeps of 0.2 * 0.001 = 0.0002; drag 0.995.
    state, done = step([0.5, 0.5, 0.0, 0.0], PLUS_X, config)
    np.testing.assert_allclose(state, [0.504, 0.5, 0.199, 0.0], rtol=0, atol=1e-15)
    assert not done
    state, _ = step([0.5, 0.5, 0.0, 0.0], MINUS_Y, config)
    np.testing.assert_allclose(state, [0.5, 0.496, 0.0, -0.199], rtol=0, atol=1e-15)
    state, _ = step([0.5, 0.5, 0.3, -0.1], NONE, config)
    np.testing.assert_allclose(state, [0.506, 0.498, 0.2985, -0.0995], rtol=0, atol=1e-15)


def test_clip_applies_to_both_components_even_without_thrust():
    config = parse_config(OPEN + FLOOR)
    # 1.95 + 0.2 -> 2, -2.5 -> -2: 20 substeps of +-0.002, then drag to +-1.99.
    state, _ = step([0.5, 0.5, 1.95, -2.5], PLUS_X, config)
    np.testing.assert_allclose(state, [0.54, 0.46, 1.99, -1.99], rtol=0, atol=1e-15)


def test_bounds_fallback_keeps_velocity():
    config = parse_config(OPEN + FLOOR)
    # x: 0.999 + 20 * 0.002 = 1.039 > 1 -> 0.95; y: 0.5 - 0.04 stays.
    state, _ = step([0.999, 0.5, 2.0, -2.0], NONE, config)
    np.testing.assert_allclose(state, [0.95, 0.46, 1.99, -1.99], rtol=0, atol=1e-15)
    state, _ = step([0.5, 0.999, -2.0, 2.0], NONE, config)
    np.testing.assert_allclose(state, [0.46, 0.95, -1.99, 1.99], rtol=0, atol=1e-15)
    state, _ = step([0.001, 0.5, -2.0, 0.0], NONE, config)
    np.testing.assert_allclose(state, [0.05, 0.5, -1.99, 0.0], rtol=0, atol=1e-15)


def test_mirror_reflection_off_the_floor():
    config = parse_config(OPEN + FLOOR)
    # y: 0.0305 - 0.001 = 0.0295 <= 0.01 + r on substep 1, so vy flips; then 19 substeps up.
    state, _ = step([0.5, 0.0305, 0.5, -1.0], NONE, config)
    np.testing.assert_allclose(state, [0.51, 0.0295 + 0.019, 0.4975, 0.995], rtol=0, atol=1e-12)


def test_two_obstacles_hit_at_once_reverse_the_ball():
    # The floor listed twice (as pinball_medium*.cfg list a polygon twice): -v, not a mirror.
    config = parse_config(OPEN + FLOOR + FLOOR)
    state, _ = step([0.5, 0.0305, 0.5, -1.0], NONE, config)
    np.testing.assert_allclose(state, [0.5005 - 0.0095, 0.0485, -0.4975, 0.995], rtol=0,
                               atol=1e-12)


def test_convex_vertex_reverses_the_ball():
    config = parse_config(OPEN + "polygon 0.4 0.4 0.6 0.4 0.6 0.6 0.4 0.6\n")
    # Diagonal at the corner (0.4, 0.4): reached when (0.4 - x) sqrt(2) <= 0.02, i.e. on
    # substep 12 (x = 0.386); both edges share that closest point, so v -> -v; 8 substeps back.
    state, _ = step([0.38, 0.38, 0.5, 0.5], NONE, config)
    np.testing.assert_allclose(state, [0.382, 0.382, -0.4975, -0.4975], rtol=0, atol=1e-12)


def test_hit_on_the_last_substep_moves_one_extra_substep():
    config = parse_config(OPEN + FLOOR)
    # 0.0495 - 20 * 0.001 = 0.0295: hit on substep 20, then one extra substep up to 0.0305.
    state, _ = step([0.5, 0.0495, 0.0, -1.0], NONE, config)
    np.testing.assert_allclose(state, [0.5, 0.0305, 0.0, 0.995], rtol=0, atol=1e-12)
    # From 0.0001 higher the last substep ends at 0.0305 > 0.03: no hit, no extra substep.
    state, _ = step([0.5, 0.0505, 0.0, -1.0], NONE, config)
    np.testing.assert_allclose(state, [0.5, 0.0305, 0.0, -0.995], rtol=0, atol=1e-12)


def test_moving_away_is_no_collision_but_parallel_is():
    config = parse_config(OPEN + FLOOR)
    # Centre 0.025 above the floor top edge's line, 0.015 from it (< r): moving up and away
    # is no collision; moving exactly parallel is one (90 degrees <= pi / 1.99) every substep.
    state, _ = step([0.5, 0.025, 0.0, 1.0], NONE, config)
    np.testing.assert_allclose(state, [0.5, 0.045, 0.0, 0.995], rtol=0, atol=1e-12)
    x, y, vx, vy, _ = step_ball(0.5, 0.025, 1.0, 0.0, NONE, *config.geometry)
    # Parallel: reflected (vy stays 0) on every substep, so the extra substep happens.
    np.testing.assert_allclose([x, y, vx, vy], [0.521, 0.025, 0.995, 0.0], rtol=0, atol=1e-12)


def test_goal_is_strict_on_the_centre_and_skips_drag():
    config = parse_config("ball 0.02\ntarget 0.5 0.5 0.04\nstart 0.1 0.1\n" + FLOOR)
    # 0.4505 + 0.001 k enters |c - t| < 0.04 at k = 10 (y = 0.4605): returned as is, no drag.
    state, done = step([0.5, 0.4505, 0.0, 1.0], NONE, config)
    assert done
    np.testing.assert_allclose(state, [0.5, 0.4605, 0.0, 1.0], rtol=0, atol=1e-12)
    state, done = step([0.5, 0.30, 0.0, 1.0], NONE, config)
    assert not done


# --- API ---------------------------------------------------------------------------------------


def test_step_is_pure_and_batch_equals_single():
    config = load_config("pinball_hard_single")
    rng = np.random.default_rng(0)
    states = np.column_stack([rng.uniform(0.05, 0.95, (256, 2)), rng.uniform(-2, 2, (256, 2))])
    states = states[~config.inside_obstacle(states)]
    actions = rng.integers(0, 5, len(states))
    before = states.copy()
    next_states, terminated = step_batch(states, actions, config)
    np.testing.assert_array_equal(states, before)
    for i in range(len(states)):
        single, done = step(states[i], int(actions[i]), config)
        np.testing.assert_array_equal(single, next_states[i])
        assert done == terminated[i]
    # In place, through `out`, gives the same numbers.
    out = (states, np.zeros(len(states), dtype=bool))
    step_batch(states, actions, config, out=out)
    np.testing.assert_array_equal(states, next_states)


def test_invalid_actions_and_shapes_raise():
    config = load_config("pinball_box")
    with pytest.raises(ValueError, match="integer in 0..4"):
        step(config.start_state, 5, config)
    with pytest.raises(ValueError, match="integer in 0..4"):
        step(config.start_state, 1.0, config)
    with pytest.raises(ValueError, match="integer in 0..4"):
        step_ball(0.2, 0.9, 0.0, 0.0, -1, *config.geometry)
    with pytest.raises(ValueError, match=r"shape \(N, 4\)"):
        step_batch(np.zeros((3, 3)), np.zeros(3, dtype=int), config)
    with pytest.raises(ValueError, match="3 integers"):
        step_batch(np.zeros((3, 4)), np.zeros(2, dtype=int), config)
    with pytest.raises(ValueError, match="in 0..4"):
        step_batch(np.zeros((3, 4)), np.array([0, 1, 7]), config)
