"""Tests for covering.traps (regions the behaviour never leaves) and for build_option's
`trapped=`: hand-computed graphs, two blobs of points whose trap is known, and the threshold
and goal reward with traps left out of them."""

import numpy as np
import pytest

from covering.config import ConfigError
from covering.config.point import PointDiscoveryConfig
from covering.traps import closed_classes, find_traps, steps_to_segment_end, trap_mask
from covering.types import Transitions

# Two segments over tabular states 0 (the start), 1, 2 (absorbing) and 3 (where the second
# segment ends, like a goal): 0 -> 1 -> 0 -> 1 -> 2 -> 2 -> 2 | 0 -> 1 -> 3.
NODE = np.array([0, 1, 0, 1, 2, 2, 0, 1])
NEXT_NODE = np.array([1, 0, 1, 2, 2, 2, 1, 3])
CONTINUES = np.array([1, 1, 1, 1, 1, 0, 1, 0], dtype=bool)


def test_steps_to_segment_end_counts_the_rows_that_follow():
    np.testing.assert_array_equal(steps_to_segment_end(CONTINUES), [5, 4, 3, 2, 1, 0, 1, 0])


def test_closed_classes_of_a_hand_graph():
    component, closed = closed_classes(NODE, NEXT_NODE, 4)
    assert component[0] == component[1]
    assert len({component[0], component[2], component[3]}) == 3
    assert not closed[component[0]]           # {0, 1} has edges to 2 and 3
    assert closed[component[2]] and closed[component[3]]


def test_trap_mask_needs_the_behaviour_to_stay():
    # {2} is entered at row 3 with 2 steps left in the segment; {3} at row 7 with none, so it
    # is the segment's end and not a trap whatever the dwell.
    np.testing.assert_array_equal(trap_mask(NODE, NEXT_NODE, CONTINUES, 4, dwell=2),
                                  [0, 0, 0, 1, 1, 1, 0, 0])
    assert not trap_mask(NODE, NEXT_NODE, CONTINUES, 4, dwell=3).any()


def test_a_closed_class_holding_a_start_is_no_trap():
    # The second segment starts in 2: the behaviour was put there, it did not fall in.
    node, next_node = np.array([0, 1, 2]), np.array([1, 2, 2])
    continues = np.array([1, 0, 0], dtype=bool)
    assert not trap_mask(node, next_node, continues, 3, dwell=1).any()


def test_find_traps_on_tabular_states():
    data = Transitions(obs=np.zeros((8, 1)), action=np.zeros(8, dtype=np.int64),
                       next_obs=np.zeros((8, 1)), continues=CONTINUES, state=NODE,
                       next_state=NEXT_NODE)
    np.testing.assert_array_equal(find_traps(data, dwell=2), [0, 0, 0, 1, 1, 1, 0, 0])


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
    # the walks that jump enter the blob at row 33 of 100, with 66 steps left: a dwell of 67
    # finds no trap
    assert find_traps(data, clusters=12, dwell=66, rng=np.random.default_rng(3)).any()
    assert not find_traps(data, clusters=12, dwell=67, rng=np.random.default_rng(3)).any()


def test_find_traps_refuses_bad_settings():
    data = _two_blobs(segments=2)
    with pytest.raises(ConfigError, match="clusters must be at least 2"):
        find_traps(data, clusters=1)
    with pytest.raises(ConfigError, match="dwell must be at least 1"):
        find_traps(data, dwell=0)
    empty = Transitions(np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros((0, 2)),
                        np.zeros(0, dtype=bool))
    with pytest.raises(ConfigError, match="no transitions"):
        find_traps(empty)
    with pytest.raises(ConfigError, match="traps must be one of kept, excluded"):
        PointDiscoveryConfig(traps="sometimes")
    with pytest.raises(ConfigError, match="option_reward goal"):
        PointDiscoveryConfig(traps="excluded", option_reward="pseudo")
