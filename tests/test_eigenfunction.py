"""Tests for covering.eigenfunction: dataset and config checks, pair sampling, the Rayleigh-Ritz
rotation, learning f on a small grid whose Fiedler vector is known, determinism and checkpoints.
"""

import json

import numpy as np
import pytest

from covering.config import ConfigError, EigenConfig
from covering.eigenfunction import (
    FORMAT,
    DatasetError,
    Eigenfunction,
    _geometric_to_one_step,
    check_transitions,
    pair_indices,
    rayleigh_ritz,
    train_eigenfunction,
)
from covering.envs import load_map, parse_map
from covering.envs.grid import cell_observations
from covering.io import CheckpointError
from covering.sampling import sample_grid_transitions
from covering.spectral import eigenpairs, eigenspace_cosine, fiedler_of_map, random_walk_matrix
from covering.types import Transitions


@pytest.fixture(scope="module")
def tworoom():
    return load_map("tworoom")


@pytest.fixture(scope="module")
def tworoom_data(tworoom):
    return sample_grid_transitions(tworoom, 20_000, 50, np.random.default_rng(0))


TINY = EigenConfig(hidden=(16,), train_steps=20, batch_size=32)


def _valid_transitions(n: int = 6) -> Transitions:
    obs = np.arange(2 * n, dtype=np.float32).reshape(n, 2)
    return Transitions(obs=obs, action=np.zeros(n, dtype=np.int64), next_obs=obs + 1,
                       continues=np.ones(n, dtype=bool))


# --- datasets and configs ----------------------------------------------------------------------


def _bad_datasets():
    good = _valid_transitions()
    nan_obs = good.obs.copy()
    nan_obs[2, 1] = np.nan
    inf_next = good.next_obs.copy()
    inf_next[0, 0] = np.inf
    empty = np.zeros((0, 2), dtype=np.float32)
    return [
        ("empty", Transitions(empty, np.zeros(0, dtype=np.int64), empty, np.zeros(0, bool)),
         "holds no transitions"),
        ("nan obs", good._replace(obs=nan_obs), "obs holds NaN"),
        ("inf next_obs", good._replace(next_obs=inf_next), "next_obs holds NaN or infinite"),
        ("obs vs next_obs", good._replace(next_obs=good.next_obs[:, :1]),
         "must have the same shape"),
        ("obs rows vs actions", good._replace(obs=good.obs[:-1], next_obs=good.next_obs[:-1]),
         "must have the same shape with 6 rows"),
        ("continues", good._replace(continues=good.continues[:-1]),
         r"continues must have shape \(6,\)"),
    ]


BAD = _bad_datasets()


def test_valid_transitions_pass_the_check():
    check_transitions(_valid_transitions())


@pytest.mark.parametrize("data, match", [(d, m) for _, d, m in BAD], ids=[b[0] for b in BAD])
def test_check_transitions_refuses_bad_datasets(data, match):
    with pytest.raises(DatasetError, match=match):
        check_transitions(data)


@pytest.mark.parametrize("data, match", [(d, m) for _, d, m in BAD], ids=[b[0] for b in BAD])
def test_train_eigenfunction_refuses_bad_datasets(data, match):
    with pytest.raises(DatasetError, match=match):
        train_eigenfunction(data, TINY)


@pytest.mark.parametrize("kwargs, match", [
    ({"eta": 0.0}, "eta must be a positive number"),
    ({"eta": -1.0}, "eta must be a positive number"),
    ({"eta": float("nan")}, "eta must be a positive number"),
    ({"d": 1}, "d must be at least 2"),
    ({"d": 0}, "d must be at least 2"),
    ({"objective": "lap"}, "objective must be one of gdo, ggdo, allo, got 'lap'"),
])
def test_eigen_config_refuses_bad_values(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        EigenConfig(**kwargs)


# --- pairs (s_t, s_t+j) ------------------------------------------------------------------------


def test_pair_indices_with_discount_zero_are_plain_transitions():
    continues = np.array([True, True, False, True, False])
    i, j = pair_indices(continues, 500, 0.0, np.random.default_rng(0))
    np.testing.assert_array_equal(i, j)
    assert set(i.tolist()) == {0, 1, 2, 3, 4}


def test_pair_indices_stay_within_their_segment():
    # Segments 0-4, 5-9, 10 (one row), 11-19; the last row continues (no recorded end):
    # it still ends the data.
    continues = np.ones(20, dtype=bool)
    continues[[4, 9, 10]] = False
    segment = np.repeat([0, 1, 2, 3], [5, 5, 1, 9])
    segment_end = np.repeat([4, 9, 10, 19], [5, 5, 1, 9])
    i, j = pair_indices(continues, 20_000, 0.9, np.random.default_rng(1))
    assert i.shape == j.shape == (20_000,)
    assert np.all(j >= i)
    assert np.all(j < 20)
    np.testing.assert_array_equal(segment[i], segment[j])
    assert np.all(j <= segment_end[i])
    # Pairs really skip ahead, and the cut at the segment end is reached.
    assert np.mean(j > i) > 0.5
    assert np.any((j == segment_end[i]) & (j > i))
    np.testing.assert_array_equal(j[i == 10], 10)


def test_pair_offsets_are_geometric_far_from_segment_ends():
    # j - i + 1 ~ Geometric(1 - g) has mean 1 / (1 - g) = 10 and P(j = i) = 1 - g = 0.1.
    continues = np.ones(100_000, dtype=bool)
    i, j = pair_indices(continues, 50_000, 0.9, np.random.default_rng(2))
    far = i < 99_000
    steps = j[far] - i[far] + 1
    assert steps.mean() == pytest.approx(10.0, rel=0.03)
    assert np.mean(steps == 1) == pytest.approx(0.1, abs=0.01)


def test_geometric_to_one_step_by_hand():
    # g = 1/2, lambda = 1/2: mu = 1 - lambda = 1/2, m = (1 - g) mu / (1 - g mu)
    # = (1/4) / (3/4) = 1/3, so I - M has eigenvalue 2/3, which maps back to 1/2.
    assert _geometric_to_one_step(np.array([2 / 3]), 0.5)[0] == pytest.approx(0.5)


@pytest.mark.parametrize("g", [0.0, 0.3, 0.9])
def test_geometric_to_one_step_inverts_the_geometric_map(g):
    lam = np.linspace(0.0, 2.0, 21)  # the spectrum of I - P lies in [0, 2]
    geometric = 1 - (1 - g) * (1 - lam) / (1 - g * (1 - lam))
    np.testing.assert_allclose(_geometric_to_one_step(geometric, g), lam, atol=1e-12)
    if g > 0:
        assert not np.allclose(geometric[1:-1], lam[1:-1])


# --- Rayleigh-Ritz -----------------------------------------------------------------------------


def test_rayleigh_ritz_recovers_sorted_eigenvectors_from_a_rotation():
    # On a 3x4 open grid, I - P = (D - A) / 4 has eigenvalues 0, (2 - sqrt 2)/4, 1/4,
    # (4 - sqrt 2)/4 ... (distinct up to the 5th). Exact data: every (s, s') pair, each grid
    # move once, so a plain mean is E under rho(s) P(s, s') with rho uniform.
    grid = parse_map("----\n----\n----\n")
    L = np.eye(grid.n_states) - random_walk_matrix(grid)
    values, vectors = eigenpairs(L, 5)
    np.testing.assert_allclose(values[1:3], [(2 - np.sqrt(2)) / 4, 0.25], atol=1e-12)
    phi = vectors[:, 1:5]                                      # four non-constant ones
    rng = np.random.default_rng(0)
    rotation, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    offsets = rng.standard_normal(4)                           # centring must remove these
    learned = phi @ rotation + offsets
    s = np.repeat(np.arange(grid.n_states), 4)
    s_next = grid.next_cell.reshape(-1)
    ritz = rayleigh_ritz(learned[s], learned[s_next])
    assert ritz.shape == (4, 4)
    recovered = learned @ ritz
    for k in range(4):
        assert eigenspace_cosine(recovered[:, k], phi[:, k]) == pytest.approx(1.0, abs=1e-8)
    # Scrambled input is not sorted: the test would fail without the rotation.
    assert eigenspace_cosine(learned[:, 0], phi[:, 0]) < 0.99


# --- learning f on a problem whose answer is known ---------------------------------------------

LEARN = {
    "gdo": EigenConfig(objective="gdo", d=2, hidden=(64, 64), train_steps=600, batch_size=256),
    "ggdo": EigenConfig(objective="ggdo", d=2, hidden=(64, 64), train_steps=600, batch_size=256),
    "allo": EigenConfig(objective="allo", d=2, hidden=(64, 64), train_steps=600, batch_size=256,
                        barrier_init=0.05, barrier_lr=0.05, dual_lr=0.001),
    "gdo-d3": EigenConfig(objective="gdo", d=3, hidden=(64, 64), train_steps=600, batch_size=256),
}


@pytest.mark.parametrize("name", list(LEARN))
def test_learned_f_matches_the_fiedler_vector(name, tworoom, tworoom_data):
    config = LEARN[name]
    eig, stats = train_eigenfunction(tworoom_data, config, seed=0)
    f = eig(cell_observations(tworoom, "xy"))
    assert f.shape == (tworoom.n_states,)
    assert stats["steps"] == config.train_steps and np.isfinite(stats["final_loss"])
    assert eigenspace_cosine(f, fiedler_of_map(tworoom).eigenspace) >= 0.95
    assert (eig.ritz is not None) == (name == "gdo-d3")
    if name == "allo":
        assert len(stats["eigenvalues"]) == 2 and eig.eigenvalues.shape == (2,)
    else:
        assert stats["eigenvalues"] is None


def test_image_observations_train_and_give_finite_f():
    grid = parse_map("----\n-X--\n----\n")
    data = sample_grid_transitions(grid, 400, 20, np.random.default_rng(0), obs_kind="image")
    assert data.obs.shape == (400, 3, 4, 1) and data.obs.dtype == np.uint8
    eig, stats = train_eigenfunction(data, EigenConfig(hidden=(16,), train_steps=5, batch_size=32))
    f = eig(cell_observations(grid, "image"))
    assert f.shape == (grid.n_states,) and np.all(np.isfinite(f))
    assert stats["steps"] == 5
    assert np.std(f) > 0  # the network sees the agent's position


def test_training_is_deterministic_given_the_seed(tworoom, tworoom_data):
    obs = cell_observations(tworoom, "xy")
    config = EigenConfig(hidden=(32, 32), train_steps=50, batch_size=64)
    first = train_eigenfunction(tworoom_data, config, seed=7)[0](obs)
    second = train_eigenfunction(tworoom_data, config, seed=7)[0](obs)
    other = train_eigenfunction(tworoom_data, config, seed=8)[0](obs)
    np.testing.assert_array_equal(first, second)
    assert not np.array_equal(first, other)


def test_max_seconds_stops_training_early(tworoom_data):
    config = EigenConfig(hidden=(16,), train_steps=100_000, batch_size=32, max_seconds=0.2)
    _, stats = train_eigenfunction(tworoom_data, config)
    assert 0 < stats["steps"] < 100_000


# --- the learned function: orientation, checkpoints, inputs -----------------------------------


@pytest.fixture(scope="module")
def small_eig(tworoom_data):
    return train_eigenfunction(tworoom_data, TINY, seed=0)[0]


def test_flipped_negates_f(small_eig, tworoom):
    obs = cell_observations(tworoom, "xy")
    f = small_eig(obs)
    assert np.any(f != 0)
    np.testing.assert_array_equal(small_eig.flipped()(obs), -f)
    np.testing.assert_array_equal(small_eig.flipped().flipped()(obs), f)
    np.testing.assert_array_equal(small_eig.flipped().learned(obs), small_eig.learned(obs))


@pytest.mark.parametrize("config, flip", [
    (TINY, False),
    (EigenConfig(objective="gdo", d=3, hidden=(16,), train_steps=20, batch_size=32), True),
    (EigenConfig(objective="allo", d=2, hidden=(16,), train_steps=20, batch_size=32), False),
], ids=["gdo", "gdo-d3-flipped", "allo"])
def test_save_load_round_trip(config, flip, tworoom, tworoom_data, tmp_path):
    eig = train_eigenfunction(tworoom_data, config, seed=0)[0]
    eig = eig.flipped() if flip else eig
    eig.save(tmp_path / "f")
    loaded = Eigenfunction.load(tmp_path / "f")
    obs = cell_observations(tworoom, "xy")
    np.testing.assert_array_equal(loaded(obs), eig(obs))
    np.testing.assert_array_equal(loaded.learned(obs), eig.learned(obs))
    assert loaded.config == eig.config and loaded.sign == eig.sign
    assert loaded.fixed_constant == eig.fixed_constant
    if eig.ritz is None:
        assert loaded.ritz is None
    else:
        np.testing.assert_array_equal(loaded.ritz, eig.ritz)
    if eig.eigenvalues is None:
        assert loaded.eigenvalues is None
    else:
        np.testing.assert_allclose(loaded.eigenvalues, eig.eigenvalues)


def test_load_refuses_a_missing_directory(tmp_path):
    with pytest.raises(CheckpointError, match="eigenfunction.json is missing"):
        Eigenfunction.load(tmp_path / "nowhere")


@pytest.mark.parametrize("how", ["truncate", "overwrite header", "empty"])
def test_load_refuses_corrupted_weights(how, small_eig, tmp_path):
    small_eig.save(tmp_path)
    path = tmp_path / "eigenfunction.safetensors"
    raw = path.read_bytes()
    corrupted = {"truncate": raw[: len(raw) // 2], "overwrite header": b"\xff" * 16 + raw[16:],
                 "empty": b""}[how]
    path.write_bytes(corrupted)
    with pytest.raises(CheckpointError, match="not a valid safetensors file"):
        Eigenfunction.load(tmp_path)


def test_load_refuses_missing_weights(small_eig, tmp_path):
    small_eig.save(tmp_path)
    (tmp_path / "eigenfunction.safetensors").unlink()
    with pytest.raises(CheckpointError, match="eigenfunction.safetensors is missing"):
        Eigenfunction.load(tmp_path)


def test_load_refuses_corrupted_json(small_eig, tmp_path):
    small_eig.save(tmp_path)
    path = tmp_path / "eigenfunction.json"
    path.write_text(path.read_text()[:-20])
    with pytest.raises(CheckpointError, match="not valid JSON"):
        Eigenfunction.load(tmp_path)


@pytest.mark.parametrize("meta", [{"format": "covering.option/1"}, None, [FORMAT]])
def test_load_refuses_json_of_another_format(meta, small_eig, tmp_path):
    small_eig.save(tmp_path)
    path = tmp_path / "eigenfunction.json"
    if isinstance(meta, dict):
        meta = {**json.loads(path.read_text()), **meta}
    path.write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="does not hold an eigenfunction saved by covering"):
        Eigenfunction.load(tmp_path)


@pytest.mark.parametrize("change", [{"d": 5}, {"hidden": [8]}, {"eta": -1.0}, {"bogus": 1}])
def test_load_refuses_a_config_that_does_not_match_the_weights(change, small_eig, tmp_path):
    small_eig.save(tmp_path)
    path = tmp_path / "eigenfunction.json"
    meta = json.loads(path.read_text())
    meta["config"].update(change)
    path.write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="inconsistent eigenfunction"):
        Eigenfunction.load(tmp_path)


@pytest.mark.parametrize("change", [
    pytest.param({"sign": None}, id="sign-missing"),
    pytest.param({"sign": "up"}, id="sign-not-a-number"),
    pytest.param({"sign": 3.0}, id="sign-not-plus-or-minus-one"),
    pytest.param({"eigenvalues": "many"}, id="eigenvalues-not-numbers"),
])
def test_load_refuses_bad_sign_or_eigenvalues(change, small_eig, tmp_path):
    small_eig.save(tmp_path)
    path = tmp_path / "eigenfunction.json"
    meta = json.loads(path.read_text())
    for key, value in change.items():
        if value is None:
            del meta[key]
        else:
            meta[key] = value
    path.write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="inconsistent eigenfunction"):
        Eigenfunction.load(tmp_path)


def test_a_few_observations_give_what_a_large_batch_gives(small_eig, tworoom):
    """Up to SMALL_BATCH rows are evaluated in numpy (for agents, one state at a time)."""
    from covering.eigenfunction import SMALL_BATCH

    obs = np.tile(cell_observations(tworoom, "xy"), (3, 1))
    assert len(obs) > SMALL_BATCH                      # the whole set goes through torch
    whole = small_eig(obs)
    one_by_one = np.concatenate([small_eig(obs[i:i + 1]) for i in range(len(obs))])
    np.testing.assert_allclose(one_by_one, whole, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(small_eig.flipped()(obs[:3]), -whole[:3], rtol=1e-5, atol=1e-6)


def test_a_copy_of_f_evaluated_in_numpy_builds_its_own_numpy_net(small_eig, tworoom):
    import copy
    import pickle

    obs = cell_observations(tworoom, "xy")[:5]
    expected = small_eig(obs)                           # fills the cache
    for other in (copy.deepcopy(small_eig), pickle.loads(pickle.dumps(small_eig))):
        assert "_numpy_net" not in other.__dict__
        np.testing.assert_array_equal(other(obs), expected)


def test_evaluating_no_observations_gives_an_empty_f(small_eig):
    assert small_eig(np.zeros((0, 2), dtype=np.float32)).shape == (0,)


@pytest.mark.parametrize("shape", [(5, 3), (5,), (5, 2, 1)])
def test_evaluating_observations_of_the_wrong_shape_is_refused(shape, small_eig):
    with pytest.raises(DatasetError, match=r"but f was trained on \(2,\)"):
        small_eig(np.zeros(shape, dtype=np.float32))


# --- f over some columns of the observation -------------------------------------------------


def _with_noise_columns(obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(N, 2) positions behind two columns of noise: (noise, noise, x, y)."""
    return np.concatenate([rng.normal(size=(len(obs), 2)).astype(obs.dtype), obs], axis=1)


def test_f_over_columns_is_f_learned_on_those_columns_alone(tworoom, tworoom_data, tmp_path):
    rng = np.random.default_rng(3)
    wide = tworoom_data._replace(obs=_with_noise_columns(tworoom_data.obs, rng),
                                 next_obs=_with_noise_columns(tworoom_data.next_obs, rng))
    config = LEARN["gdo-d3"]
    eig = train_eigenfunction(wide, config, seed=0, columns=(2, 3))[0]
    plain = train_eigenfunction(tworoom_data, config, seed=0)[0]
    cells = cell_observations(tworoom, "xy")
    f = eig(_with_noise_columns(cells, rng))
    np.testing.assert_array_equal(f, plain(cells))            # the noise is never read
    np.testing.assert_array_equal(f, eig(_with_noise_columns(cells, rng)))
    assert eigenspace_cosine(f, fiedler_of_map(tworoom).eigenspace) >= 0.95
    eig.flipped().save(tmp_path / "f")
    loaded = Eigenfunction.load(tmp_path / "f")
    assert loaded.columns == (2, 3)
    np.testing.assert_array_equal(loaded(_with_noise_columns(cells, rng)), -f)
    with pytest.raises(DatasetError, match=r"f reads columns \[2, 3\]"):
        eig(cells)


@pytest.mark.parametrize("columns, match", [
    ((0, 0), "distinct non-negative integers"),
    ((-1,), "distinct non-negative integers"),
    ((), "distinct non-negative integers"),
    ((0, 5), r"do not fit observations of shape \(2,\)"),
])
def test_train_eigenfunction_refuses_bad_columns(columns, match):
    with pytest.raises(DatasetError, match=match):
        train_eigenfunction(_valid_transitions(), TINY, columns=columns)


@pytest.mark.parametrize("columns", [[0], [0, 0], ["x", 1], [-1, 0]])
def test_load_refuses_columns_that_do_not_match_the_net(columns, small_eig, tmp_path):
    small_eig.save(tmp_path)
    path = tmp_path / "eigenfunction.json"
    meta = json.loads(path.read_text())
    assert meta["columns"] is None
    meta["columns"] = columns
    path.write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="inconsistent eigenfunction"):
        Eigenfunction.load(tmp_path)
