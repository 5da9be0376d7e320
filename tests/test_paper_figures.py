"""The explanatory figures' numbers on a corridor, where the answer is known: the Fiedler
vector of a path is monotone along it, and the far end is where an option from the start
should terminate."""

import numpy as np

from covering.config import EigenConfig
from covering.envs.gridmap import parse_map
from covering.paper_figures import fiedler_distance, figure1, figure2, on_map, option_sets

CORRIDOR = parse_map("XXXXXXXXXX\nXa       X\nXXXXXXXXXX\n", name="corridor")


def test_fiedler_distance_grows_along_a_corridor():
    by_f, euclidean = fiedler_distance(CORRIDOR, 0)
    np.testing.assert_allclose(euclidean, np.arange(8))
    assert by_f[0] == 0 and np.all(np.diff(by_f) > 0)
    image = on_map(CORRIDOR, by_f)
    assert image.shape == (3, 10) and np.isnan(image[0]).all() and image[1, 1] == 0


def test_the_sets_of_a_deep_covering_option_and_a_point_option(tmp_path):
    eigen = EigenConfig(hidden=(16,), train_steps=150, batch_size=64)
    sets = option_sets(CORRIDOR, 25.0, 0, eigen)
    ends = {sets["point_source"], sets["point_target"]}
    assert ends == {0, 7}                                    # the two ends of the path
    termination = np.flatnonzero(sets["dco_termination"])
    assert termination.min() >= 5 and 1 <= termination.size <= 3   # the far end, 25%
    assert np.array_equal(sets["dco_initiation"], ~sets["dco_termination"])
    assert figure1(CORRIDOR, tmp_path / "1.png").stat().st_size > 0
    assert figure2(CORRIDOR, tmp_path / "2.png", k=25.0, eigen=eigen).stat().st_size > 0
