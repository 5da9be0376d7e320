"""Tests for covering.traps (regions the behaviour never leaves) and for build_option's
`trapped=`: hand-computed trajectories, two blobs of points whose trap is known, and the
threshold and goal reward with traps left out of them."""

import numpy as np
import pytest

from covering.config import ConfigError
from covering.config.point import PointDiscoveryConfig
from covering.traps import (
    TrapRegion,
    find_trap_region,
    find_traps,
    follows_matrix,
    segment_ids,
    steps_to_segment_end,
    trap_mask,
)
from covering.types import Transitions


def _segments(*walks):
    """(node, next_node, continues) for walks over tabular states, each a list of states."""
    node = np.concatenate([walk[:-1] for walk in walks])
    next_node = np.concatenate([walk[1:] for walk in walks])
    continues = np.concatenate([np.r_[np.ones(len(walk) - 2, bool), False] for walk in walks])
    return node, next_node, continues


# States 0 (the start), 1 (a platform), 2 and 3 (a pit): the first walk falls in at its
# fourth transition and wanders in the pit to its end; the second never leaves the platform.
FALL = _segments([0, 1, 0, 1, 2, 3, 2, 3], [0, 1, 0, 1, 0])


def test_segment_ids_and_steps_to_segment_end():
    node, next_node, continues = FALL
    np.testing.assert_array_equal(segment_ids(continues), [0] * 7 + [1] * 4)
    np.testing.assert_array_equal(steps_to_segment_end(continues),
                                  [6, 5, 4, 3, 2, 1, 0, 3, 2, 1, 0])


def test_follows_matrix_of_hand_walks():
    node, next_node, continues = FALL
    follows = follows_matrix(next_node, segment_ids(continues), 4)
    # next states in the first walk: 1 0 1 2 3 2 3; 2 is first visited after 1's last visit
    np.testing.assert_array_equal(follows, [[0, 1, 1, 1],
                                            [1, 0, 1, 1],
                                            [0, 0, 0, 1],
                                            [0, 0, 1, 0]])


def test_trap_mask_marks_the_pit_and_needs_the_behaviour_to_stay():
    # 2 is entered at rows 3 and 5, with 3 and 1 steps left (median 2); 3 at rows 4 and 6,
    # with 2 and 0 (median 1)
    np.testing.assert_array_equal(trap_mask(*FALL, 4, dwell=1), [0, 0, 0, 1, 1, 1, 1] + [0] * 4)
    np.testing.assert_array_equal(trap_mask(*FALL, 4, dwell=2), [0, 0, 0, 1, 0, 1, 0] + [0] * 4)
    assert not trap_mask(*FALL, 4, dwell=3).any()


def test_an_edge_state_shared_by_pit_and_platform_does_not_hide_the_pit():
    # 2 is the chasm's edge, seen both from the platform and from the pit 3 (the observation
    # cannot tell them apart): in the transition graph every state reaches the start, yet no
    # walk returns from 3 to the platform
    walks = _segments([0, 1, 2, 1, 2, 3, 2, 3, 2, 3], [0, 1, 2, 1, 0, 1, 2, 1, 0])
    np.testing.assert_array_equal(np.flatnonzero(trap_mask(*walks, 4, dwell=1)), [4, 6, 8])


def test_a_region_left_for_good_is_no_trap_while_a_way_on_is_seen():
    # the block drops at 0 -> 4: the platform with the block dropped (4, 5) is never left for
    # the platform before, but walks from it go on into the pit 6; the pit is the trap
    walks = _segments([0, 1, 4, 5, 4, 5, 6, 6, 6], [0, 4, 5, 4, 5, 4], [0, 1, 0, 1])
    trapped = trap_mask(*walks, 7, dwell=1)
    np.testing.assert_array_equal(np.flatnonzero(trapped), [5, 6, 7])
    # with tolerance 0.5, 4 and 5 (each with followers 6 and the other, half of which come
    # back) count as closed too: the whole platform after the drop, both walks
    np.testing.assert_array_equal(np.flatnonzero(trap_mask(*walks, 7, dwell=1, tolerance=0.5)),
                                  list(range(1, 8)) + list(range(8, 13)))


def test_a_region_holding_a_start_is_no_trap():
    # the second walk starts in the pit: the behaviour was put there, it did not fall in
    walks = _segments([0, 1, 2, 3, 2, 3], [2, 3, 2])
    assert not trap_mask(*walks, 4, dwell=1).any()


def test_a_reversible_walk_has_no_trap():
    walks = _segments([0, 1, 2, 3, 2, 1, 0, 1, 2, 3, 3, 3])
    assert not trap_mask(*walks, 4, dwell=1).any()


def test_find_traps_on_tabular_states():
    node, next_node, continues = FALL
    data = Transitions(obs=np.zeros((11, 1)), action=np.zeros(11, dtype=np.int64),
                       next_obs=np.zeros((11, 1)), continues=continues, state=node,
                       next_state=next_node)
    np.testing.assert_array_equal(find_traps(data, dwell=2), [0, 0, 0, 1, 0, 1, 0] + [0] * 4)


def _two_blobs(seed=0, segments=40, length=100):
    """Walks that jitter about (0, 0), the start, and some of which jump to (5, 5) and jitter
    there to their end: the blob at (5, 5) is a trap."""
    rng = np.random.default_rng(seed)
    obs, next_obs, continues = [], [], []
    for segment in range(segments):
        jump = length // 3 if segment % 2 else length
        centre = np.where(np.arange(length + 1)[:, None] > jump, 5.0, 0.0)
        states = centre + rng.normal(0, 0.3, (length + 1, 2))
        states[0] = 0.0
        obs.append(states[:-1])
        next_obs.append(states[1:])
        continues.append(np.r_[np.ones(length - 1, bool), False])
    return Transitions(np.concatenate(obs), np.zeros(segments * length, dtype=np.int64),
                       np.concatenate(next_obs), np.concatenate(continues))


def test_find_traps_finds_the_blob_the_walks_never_leave():
    data = _two_blobs()
    trapped = find_traps(data, clusters=12, dwell=20, rng=np.random.default_rng(3))
    np.testing.assert_array_equal(trapped, data.next_obs[:, 0] > 2.5)
    np.testing.assert_array_equal(
        trapped, find_traps(data, clusters=12, dwell=20, rng=np.random.default_rng(3)))
    # the walks that jump stay 66 steps in the blob, so a visit there has 0-66 steps left,
    # about 33 on each cluster's median: a dwell of 40 finds no trap
    assert find_traps(data, clusters=12, dwell=30, rng=np.random.default_rng(3)).any()
    assert not find_traps(data, clusters=12, dwell=40, rng=np.random.default_rng(3)).any()


def test_a_trap_region_tells_new_points_in_the_blob_from_the_start():
    data = _two_blobs()
    marks, region = find_trap_region(data, clusters=12, dwell=20, rng=np.random.default_rng(3))
    np.testing.assert_array_equal(
        marks, find_traps(data, clusters=12, dwell=20, rng=np.random.default_rng(3)))
    fresh = _two_blobs(seed=1).next_obs   # new points about both blobs
    np.testing.assert_array_equal(region(fresh), fresh[:, 0] > 2.5)
    assert region(np.array([[5.2, 4.9], [0.1, -0.2]])).tolist() == [True, False]
    # columns: a region over column 1 alone of 3-column observations
    marks, region = find_trap_region(
        Transitions(np.c_[np.zeros(data.size), data.obs], data.action,
                    np.c_[np.zeros(data.size), data.next_obs], data.continues),
        clusters=12, dwell=20, columns=(1,), rng=np.random.default_rng(3))
    assert region.columns == (1,) and region.centres.shape[1] == 1
    assert region(np.array([[9.0, 5.0, 0.0], [9.0, 0.0, 5.0]])).tolist() == [True, False]
    with pytest.raises(ValueError, match="tests 2 observation columns, got observations with 3"):
        TrapRegion(np.zeros(2), np.ones(2), np.zeros((1, 2)), np.array([True]))(np.zeros((1, 3)))


def test_find_traps_refuses_bad_settings():
    data = _two_blobs(segments=2)
    rng = np.random.default_rng(0)
    with pytest.raises(ConfigError, match="clusters must be at least 2"):
        find_traps(data, clusters=1, rng=rng)
    with pytest.raises(ConfigError, match="dwell must be at least 1"):
        find_traps(data, dwell=0, rng=rng)
    with pytest.raises(ConfigError, match="tolerance must lie in"):
        find_traps(data, tolerance=1.0, rng=rng)
    with pytest.raises(ConfigError, match="pass rng="):
        find_traps(data)
    empty = Transitions(np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros((0, 2)),
                        np.zeros(0, dtype=bool))
    with pytest.raises(ConfigError, match="no transitions"):
        find_traps(empty, rng=rng)
    with pytest.raises(ConfigError, match="traps must be one of kept, excluded, unrewarded"):
        PointDiscoveryConfig(traps="sometimes")
    with pytest.raises(ConfigError, match="initiation must be one of complement, outside-traps"):
        PointDiscoveryConfig(initiation="anywhere")
    with pytest.raises(ConfigError, match="pass rng="):
        find_trap_region(data)
    with pytest.raises(ConfigError, match="option_reward goal"):
        PointDiscoveryConfig(traps="excluded", option_reward="pseudo")


def test_kept_rows_end_a_segment_where_the_next_row_is_dropped():
    from covering.types import Transitions, kept_rows

    obs = np.arange(6, dtype=float)[:, None]
    data = Transitions(obs=obs, action=np.zeros(6, np.int64), next_obs=obs + 1,
                       continues=np.array([True, True, True, False, True, True]))
    kept = kept_rows(data, np.array([True, True, False, True, True, True]))
    np.testing.assert_array_equal(kept.obs[:, 0], [0, 1, 3, 4, 5])
    # row 1 is followed by the dropped row 2, row 3 ended its segment already, row 5 the data
    np.testing.assert_array_equal(kept.continues, [True, False, False, True, False])
    assert kept.state is None and kept.size == 5
