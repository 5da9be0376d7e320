"""Tests for covering.envs.pinball.render (frames) and covering.plots (the Figure 4 helpers):
the paper's drawing conventions, y up, headless safety and smoke runs that write files."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from matplotlib.figure import Figure

import covering  # noqa: F401  (registers the environments)
from covering import plots
from covering.envs.pinball import load_config
from covering.envs.pinball.env import PinballEnv
from covering.envs.pinball.render import (
    BLACK,
    BLUE,
    PURPLE,
    RED,
    WHITE,
    PinballRenderer,
    draw_background,
    pixel_centres,
)

SIZE = 200


def _pixel(x: float, y: float, size: int = SIZE) -> tuple[int, int]:
    """(row, col) of the pixel holding (x, y), y up."""
    return int((1.0 - y) * size), int(x * size)


# --- frames ------------------------------------------------------------------------------------


def test_pixel_centres_run_y_down_the_rows():
    centres = pixel_centres(4).reshape(4, 4, 2)
    np.testing.assert_allclose(centres[0, 0], [0.125, 0.875])  # top left is y near 1
    np.testing.assert_allclose(centres[3, 3], [0.875, 0.125])


def test_background_colours_and_y_up():
    config = load_config("pinball_medium_gp1")
    image = draw_background(config, SIZE)
    assert image.shape == (SIZE, SIZE, 3) and image.dtype == np.uint8
    assert tuple(image[0, SIZE // 2]) == BLACK  # the top wall
    assert tuple(image[SIZE - 1, SIZE // 2]) == BLACK  # the bottom wall
    assert tuple(image[_pixel(0.9, 0.9)]) == WHITE  # free space, top right
    assert tuple(image[_pixel(0.5, 0.15)]) == BLACK  # the bottom-centre polygon (low y)
    assert tuple(image[_pixel(0.2, 0.9)]) == PURPLE  # start near the top
    assert tuple(image[_pixel(0.2, 0.2)]) == RED  # goal cross near the bottom


def test_env_frame_draws_the_ball_where_it_is():
    env = gym.make("covering/Pinball-v0", render_mode="rgb_array", render_size=SIZE)
    env.reset(seed=0, options={"state": [0.8, 0.8, 0.0, 0.0]})
    frame = env.render()
    assert frame.shape == (SIZE, SIZE, 3) and frame.dtype == np.uint8
    assert tuple(frame[_pixel(0.8, 0.8)]) == BLUE
    assert tuple(frame[_pixel(0.2, 0.9)]) == PURPLE
    # Frames are copies: drawing the next one leaves this one alone.
    env.step(4)
    env.reset(options={"state": [0.8, 0.3, 0.0, 0.0]})
    assert tuple(frame[_pixel(0.8, 0.8)]) == BLUE
    assert tuple(env.render()[_pixel(0.8, 0.8)]) == WHITE


def test_render_without_mode_warns_and_returns_none():
    env = PinballEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode=None"):
        assert env.render() is None


def test_human_mode_without_display_falls_back_with_a_warning(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    with pytest.warns(UserWarning, match="no display.*rgb_array"):
        env = gym.make("covering/Pinball-v0", render_mode="human")
    env.reset(seed=0)
    env.step(0)
    assert env.render() is None
    env.close()


def test_human_mode_with_a_non_interactive_backend_falls_back(monkeypatch):
    # A display is claimed but matplotlib can only draw to files (Agg, as in tests).
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.delenv("MPLBACKEND", raising=False)
    import matplotlib

    matplotlib.use("Agg")
    renderer = PinballRenderer(load_config("pinball_box"), 64, "human")
    assert not renderer.headless
    with pytest.warns(UserWarning, match="(?i)non-interactive matplotlib backend 'agg'"):
        renderer.show([0.5, 0.8, 0.0, 0.0])
    assert renderer.headless
    renderer.show([0.5, 0.8, 0.0, 0.0])  # silent from now on
    renderer.close()


# --- covering.plots ----------------------------------------------------------------------------


def test_map_states_order_and_velocity():
    states = plots.map_states(3, velocity=(0.5, -0.5))
    assert states.shape == (9, 4)
    np.testing.assert_allclose(states[0], [1 / 6, 1 / 6, 0.5, -0.5])
    np.testing.assert_allclose(states[1, :2], [0.5, 1 / 6])  # x runs along a row
    np.testing.assert_allclose(states[3, :2], [1 / 6, 0.5])  # row 1 is y = 0.5


def test_visitation_function_and_termination_plots_write_files(tmp_path):
    envs = gym.make_vec("covering/Pinball-v0", num_envs=16)
    obs, _ = envs.reset(seed=0)
    rng = np.random.default_rng(0)
    trajectory = [obs]
    for _ in range(200):
        trajectory.append(envs.step(rng.integers(0, 5, 16))[0])
    trajectory = np.stack(trajectory)  # (T, N, 4)

    fig, ax = plots.plot_visitation(trajectory, max_points=1000)
    assert isinstance(fig, Figure)
    assert len(ax.collections[0].get_offsets()) == 1000
    assert ax.get_xlim() == (0.0, 1.0) and ax.get_ylim() == (0.0, 1.0)
    assert plots.save_figure(fig, tmp_path / "visits.png").stat().st_size > 1000
    fig, ax = plots.plot_visitation([trajectory[:, 0], trajectory[:, 1]], max_points=None)
    assert len(ax.collections[0].get_offsets()) == 2 * len(trajectory)

    def f(states):
        assert states.shape == (40 * 40, 4) and np.all(states[:, 2:] == 0)
        return states[:, 0] - states[:, 1]

    fig, ax = plots.plot_function(f, "pinball_hard_single", resolution=40)
    grid = ax.images[0].get_array()
    assert grid.shape == (40, 40)
    # Centres inside obstacles are masked out: a third of hard_single's map.
    blocked = load_config("pinball_hard_single").inside_obstacle(plots.map_states(40))
    np.testing.assert_array_equal(grid.mask.ravel(), blocked)
    assert 0.2 < blocked.mean() < 0.5
    assert grid[20, 30] == pytest.approx((30.5 - 20.5) / 40)  # row = y, column = x
    plots.plot_termination_set(lambda s: f(s) > 0.3, resolution=40, ax=ax,
                               config="pinball_hard_single")
    assert len(ax.images) == 2
    assert plots.save_figure(fig, tmp_path / "sub" / "f.pdf").is_file()


def test_plots_accept_precomputed_grids_and_check_their_shape(tmp_path):
    values = np.arange(400, dtype=float).reshape(20, 20)
    fig, _ = plots.plot_function(values, resolution=20, colorbar=False)
    plots.plot_termination_set(values > 200, resolution=20, ax=fig.axes[0])
    plots.save_figure(fig, tmp_path / "grid.png")
    with pytest.raises(ValueError, match=r"\(20, 20\)"):
        plots.plot_function(np.zeros((10, 10)), resolution=20)


def test_plots_import_nothing_from_training_code():
    code = ("import sys, covering.plots; heavy = [m for m in ('torch', 'covering.laplacian', "
            "'covering.learners', 'covering.eigenfunction', 'covering.options', "
            "'covering.sampling') if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]"
