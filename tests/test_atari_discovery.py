"""Atari discovery: the density share and separation numbers by hand, the option policy over
f's trunk on a chain of frames whose answer is known, and one tiny run end to end."""

import numpy as np
import pytest

from covering.atari_discovery import (
    Trunk,
    TrunkDQNLearner,
    below_median_share,
    separation,
    visitation,
)
from covering.config import DQNConfig, EigenConfig
from covering.types import Transitions


def test_visitation_counts_shares_of_cells_per_room():
    xy = np.array([[1.0, 1.0], [2.0, 3.0], [9.0, 1.0], [1.0, 1.0]])
    density = visitation(xy, np.array([0, 0, 0, 1]))
    # (1, 1) and (2, 3) share room 0's cell (0, 0); (9, 1) is in cell (1, 0); room 1 has one
    np.testing.assert_allclose(density(np.array([[0.5, 7.9], [8.0, 0.0], [1.0, 1.0],
                                                 [50.0, 50.0]]), np.array([0, 0, 1, 0])),
                               [0.5, 0.25, 0.25, 0.0])


def test_below_median_share_by_hand():
    # random play: 3 positions in cell A, 1 in cell B: densities 0.75 x 3 and 0.25, median 0.75
    play = np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0], [20.0, 20.0]])
    rooms = np.zeros(4, dtype=int)
    points = np.array([[1.0, 2.0], [21.0, 21.0], [100.0, 100.0], [4.0, 4.0]])
    # A (0.75, not below), B (0.25, below), never visited (0, below), A
    assert below_median_share(points, np.zeros(4, dtype=int), play, rooms) == 0.5
    # another room than random play's is never visited
    assert below_median_share(points[:1], np.array([3]), play, rooms) == 1.0
    assert below_median_share(points[:0], rooms[:0], play, rooms) is None


def test_pooled_share_weights_each_option_by_its_terminations():
    from covering.experiments.atari import pooled_share

    # 50 terminations all below, 3 with a third below, one option that never terminated
    assert pooled_share([1.0, 1 / 3, None], [50, 3, 0]) == pytest.approx(51 / 53)
    assert pooled_share([None, None], [0, 0]) is None


def test_separation_by_hand():
    left = np.array([[0.0, 0.0], [2.0, 0.0]])       # centroid (1, 0), distances 1, 1
    right = np.array([[10.0, 0.0], [10.0, 2.0]])    # centroid (10, 1), distances 1, 1
    result = separation([left, right])
    assert result["centroid_distance"] == pytest.approx(np.hypot(9, 1))
    assert result["spread"] == pytest.approx(1.0)
    assert result["ratio"] == pytest.approx(np.hypot(9, 1))
    assert separation([left, right[:0]])["ratio"] is None


def chain_frames(x: np.ndarray) -> np.ndarray:
    """12 x 12 frames of a chain of 10 states: state x lights column x + 1."""
    frames = np.zeros((len(x), 12, 12, 1), dtype=np.uint8)
    frames[np.arange(len(x)), :, np.asarray(x) + 1, 0] = 255
    return frames


def test_option_policy_over_the_trunk_learns_the_way_to_the_goal():
    from covering.eigenfunction import train_eigenfunction

    rng = np.random.default_rng(0)
    x = [0]
    actions = rng.integers(2, size=4000)             # 0: left, 1: right, clipped at the ends
    for a in actions:
        x.append(int(np.clip(x[-1] + (1 if a else -1), 0, 9)))
    x = np.array(x)
    continues = np.ones(len(actions), dtype=bool)
    continues[-1] = False
    data = Transitions(chain_frames(x[:-1]), actions, chain_frames(x[1:]), continues)
    f, _ = train_eigenfunction(data, EigenConfig(hidden=(32,), train_steps=200, batch_size=64),
                               seed=0)
    terminal = x[1:] == 9
    learner = TrunkDQNLearner(Trunk(f), 2, DQNConfig(hidden=(32,), batch_norm=False, lr=1e-3,
                                                     tau=0.01, gamma=0.9, train_steps=1500),
                              bounds=(0.0, 1.0))
    policy = learner.fit(data, terminal.astype(float), terminal, np.random.default_rng(1))
    chosen = policy(chain_frames(np.arange(9)))
    assert np.sum(chosen == 1) >= 8, chosen          # right, toward the goal, nearly everywhere


def tiny_config(game: str = "amidar"):
    from covering.config.atari import AtariDiscoveryConfig, AtariRunConfig

    return AtariRunConfig(game=game, options=2,
                          discovery=AtariDiscoveryConfig(frames=60, steps=60, trajectories=3,
                                                         max_option_steps=15),
                          eigen=EigenConfig(hidden=(16,), train_steps=10, batch_size=16),
                          dqn=DQNConfig(hidden=(16,), batch_norm=False, train_steps=10))


def test_atari_run_end_to_end_is_deterministic(tmp_path):
    pytest.importorskip("ale_py")
    from covering.experiments.atari import SUMMARY_PER_OPTION, atari_figure, atari_task
    from covering.experiments.registry import RunContext
    from covering.io import load_arrays

    columns = ("option", *SUMMARY_PER_OPTION)
    runs = []
    for name in ("first", "second"):
        ctx = RunContext(columns, directory=tmp_path / name)
        summary = atari_task(tiny_config(), 3, ctx)
        runs.append((summary, ctx.rows, load_arrays(tmp_path / name / "figure")))
    (first, rows, arrays), (second, _, again) = runs
    assert len(rows) == 2 and first["frames_per_option"] == [60, 60]
    for key in ("thresholds", "terminated_share", "below_median_share", "median_steps"):
        assert first[key] == second[key]
    for name, array in arrays.items():
        np.testing.assert_array_equal(array, again[name])
    assert arrays["frame"].shape == (210, 160, 3)
    assert (tmp_path / "first" / "options" / "options.json").is_file()
    assert atari_figure({"amidar": tmp_path / "first"}, tmp_path / "fig.png").stat().st_size > 0


def test_saved_options_load_back_acting_alike(tmp_path):
    """Saved and loaded back, the options hold their thresholds and pick the same actions and
    terminations as the run's own on its frames; another game's id is refused."""
    pytest.importorskip("ale_py")
    from covering.atari_discovery import discover_atari_options
    from covering.experiments.atari import save_atari_options
    from covering.io import CheckpointError
    from covering.saved_options import load_discovered

    config = tiny_config()
    found, plays, _ = discover_atari_options(config, 3)
    save_atari_options(tmp_path, found, config)
    loaded, meta = load_discovered(tmp_path, env="covering/Amidar-v0")
    assert meta["game"] == "amidar" and meta["policy"]["learner"] == "trunk-dqn"
    frames = np.concatenate([p.transitions.obs for p in plays])
    for ran, back in zip(found, loaded, strict=True):
        assert back.option.threshold == ran.option.threshold
        np.testing.assert_array_equal(back.option.policy(frames), ran.option.policy(frames))
        np.testing.assert_array_equal(back.option.termination(frames),
                                      ran.option.termination(frames))
    with pytest.raises(CheckpointError, match="not 'covering/MsPacman-v0'"):
        load_discovered(tmp_path, env="covering/MsPacman-v0")


def test_bad_game_and_settings_get_one_line_errors():
    from covering.config import ConfigError
    from covering.config.atari import AtariDiscoveryConfig, AtariRunConfig

    with pytest.raises(ConfigError, match="game must be one of montezuma, mspacman, amidar"):
        AtariRunConfig(game="pong")
    with pytest.raises(ConfigError, match="percentile k must be in"):
        AtariDiscoveryConfig(k=101)
    with pytest.raises(ConfigError, match="options must be at least 1"):
        AtariRunConfig(options=0)


def test_field_rows_cut_the_score_and_lives_off():
    pytest.importorskip("ale_py")
    from covering.atari_discovery import life_lost, view_rows
    from covering.envs.atari import GAMES

    # Montezuma's field starts below its lives and score (rows 45-210 of 210: 18-84 of 84)
    assert GAMES["montezuma"].field_rows() == slice(18, 84)
    assert GAMES["mspacman"].field_rows() == slice(0, 69)
    assert view_rows("amidar", False) == slice(None)
    assert life_lost({"lives": 2}, 3) and not life_lost({"lives": 3}, 3)


def test_life_loss_ends_an_episode_of_random_play():
    pytest.importorskip("ale_py")
    from covering.atari_discovery import sample_atari

    play = sample_atari("mspacman", 600, 600, np.random.default_rng(0), life_loss_ends=True,
                        field_only=True)
    ends = np.nonzero(~play.transitions.continues)[0]
    assert play.transitions.obs.shape[1:] == (69, 84, 1)
    # each episode ends at its first life lost, so the lives left never change within one
    starts = np.r_[0, ends[:-1] + 1]
    lost = [play.lives[s] > play.lives[e] for s, e in zip(starts, ends, strict=True)]
    assert any(lost)   # random play in MsPacman loses a life within 600 steps
    for s, e in zip(starts, ends, strict=True):
        assert np.ptp(play.lives[s:e]) == 0
