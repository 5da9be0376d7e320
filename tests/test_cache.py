"""The discovery cache: a cached discovery is reused and equals a fresh one bit for bit, a
second sweep sharing the cache computes nothing new, and entries are whole or absent."""

import numpy as np
import pytest
from test_pinball_task import TINY

from covering.cache import DiscoveryCache, entry_key
from covering.config import EigenConfig, PinballDiscoveryConfig, QConfig, from_dict
from covering.discovery import discover_pinball_options
from covering.experiments import Sweep, load_results, run_sweep

DISCOVERY = from_dict(PinballDiscoveryConfig, TINY["discovery"])
EIGEN = from_dict(EigenConfig, TINY["eigen"] | {"eta": 1.0})
Q = from_dict(QConfig, TINY["q"])
STATES = np.random.default_rng(3).uniform([0, 0, -1, -1], [1, 1, 1, 1], size=(300, 4))


def discover(cache=None, log=None):
    return discover_pinball_options(2, discovery=DISCOVERY, eigen=EIGEN, q=Q, seed=4,
                                    cache=cache, log=log)


def assert_identical(found, other):
    for a, b in zip(found, other, strict=True):
        assert a.option.threshold == b.option.threshold and a.data_size == b.data_size
        assert a.option.max_steps == b.option.max_steps
        np.testing.assert_array_equal(a.option.policy.q.weights, b.option.policy.q.weights)
        np.testing.assert_array_equal(a.eigenfunction(STATES), b.eigenfunction(STATES))
        for key, value in a.eigenfunction.net.state_dict().items():
            assert (value == b.eigenfunction.net.state_dict()[key]).all(), key


def test_a_cached_discovery_is_reused_and_equals_a_fresh_one(tmp_path):
    fresh = discover()
    cache = DiscoveryCache(tmp_path / "cache")
    first = discover(cache)
    assert cache.misses == 4 and cache.hits == 0        # 2 eigenfunctions + 2 options
    assert_identical(fresh, first)
    again, lines = DiscoveryCache(tmp_path / "cache"), []
    reused = discover(again, log=lines.append)
    assert again.misses == 0 and again.hits == 2
    assert lines == ["option 1: read from the cache", "option 2: read from the cache"]
    assert_identical(fresh, reused)


def test_another_k_reuses_the_first_eigenfunction(tmp_path):
    cache = DiscoveryCache(tmp_path / "cache")
    discover(cache)
    other = DiscoveryCache(tmp_path / "cache")
    discover_pinball_options(1, discovery=from_dict(PinballDiscoveryConfig,
                                                    TINY["discovery"] | {"k": 10.0}),
                             eigen=EIGEN, q=Q, seed=4, cache=other)
    # the option is new (another k), its f is the one already learned
    assert other.misses == 1 and other.hits == 1


def test_f_over_position_is_its_own_entry_and_ignores_velocity(tmp_path):
    position = from_dict(PinballDiscoveryConfig, TINY["discovery"] | {"f_inputs": "position"})
    cache = DiscoveryCache(tmp_path / "cache")
    discover(cache)
    found = discover_pinball_options(1, discovery=position, eigen=EIGEN, q=Q, seed=4,
                                     cache=cache)
    assert cache.misses == 6 and cache.hits == 0       # a new f, not the state one
    f = found[0].eigenfunction
    assert f.columns == (0, 1)
    still = STATES * np.array([1, 1, 0, 0])            # the same positions at rest
    np.testing.assert_array_equal(f(STATES), f(still))
    assert found[0].option.termination(STATES).any()
    reused = discover_pinball_options(1, discovery=position, eigen=EIGEN, q=Q, seed=4,
                                      cache=DiscoveryCache(tmp_path / "cache"))
    assert reused[0].eigenfunction.columns == (0, 1)
    assert_identical(found, reused)


def test_a_damaged_entry_is_computed_again(tmp_path):
    cache = DiscoveryCache(tmp_path / "cache")
    first = discover(cache)
    entry = next((tmp_path / "cache" / "options").glob("[0-9a-f]*"))
    (entry / "options.json").write_text("{broken")
    lines = []
    again = DiscoveryCache(tmp_path / "cache", log=lines.append)
    assert_identical(first, discover(again))
    assert any("is damaged" in line for line in lines) and again.misses >= 1


def test_publishing_an_entry_that_exists_keeps_the_first(tmp_path):
    cache = DiscoveryCache(tmp_path)
    target = tmp_path / "options" / "abc"
    cache._publish(target, {"n": 1}, lambda path: (path / "value").write_text("first"))
    cache._publish(target, {"n": 1}, lambda path: (path / "value").write_text("second"))
    assert (target / "value").read_text() == "first"
    assert [p.name for p in target.parent.iterdir()] == ["abc"]   # no staging left behind


def test_a_failing_computation_leaves_no_entry(tmp_path):
    cache = DiscoveryCache(tmp_path)

    def fail():
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        cache.eigenfunction({"n": 1}, fail)
    assert not (tmp_path / "eigenfunctions" / entry_key({"kind": "eigenfunction", "n": 1})
                ).exists()


def test_a_second_sweep_sharing_the_cache_computes_nothing_new(tmp_path):
    cache = tmp_path / "cache"
    first = Sweep(name="first", task="pinball", seeds=(0,), base=TINY | {"method": "dco",
                                                                         "options": 2},
                  axes={"discovery.orient": ["away"]})
    run_sweep(first, tmp_path / "first", backend="serial", progress=False, cache=cache)
    entries = sorted(p.name for p in cache.glob("*/[0-9a-f]*"))
    second = Sweep(name="second", task="pinball", seeds=(0,), base=TINY | {"method": "dco"},
                   axes={"options": [1, 2]})
    outcome = run_sweep(second, tmp_path / "second", backend="serial", progress=False,
                        cache=cache)
    assert outcome.failed == {}
    assert sorted(p.name for p in cache.glob("*/[0-9a-f]*")) == entries
    for run in load_results(tmp_path / "second").runs:
        log = (run["dir"] / "log.txt").read_text()
        assert "f learned" not in log and log.count("read from the cache") == run["labels"][
            "options"]
    (one,) = [r for r in load_results(tmp_path / "first").runs]
    (two,) = [r for r in load_results(tmp_path / "second").runs if r["labels"]["options"] == 2]
    assert one["metrics"] == two["metrics"]
