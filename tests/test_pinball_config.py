"""Tests for covering.envs.pinball.config: the .cfg parser, its errors and the geometry arrays.

Expected numbers come from the table in specs/pinball.md ("Configuration files") or are worked
by hand in a comment.
"""

from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from covering.envs.pinball import (
    PinballConfig,
    PinballConfigError,
    bundled_configs,
    load_config,
    parse_config,
)
from covering.envs.pinball.config import points_in_polygon

# shared/ lies beside the checkout (in CI too); tests that compare with it skip without it.
SHARED_PINBALL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "pinball"
needs_shared = pytest.mark.skipif(not SHARED_PINBALL.is_dir(),
                                  reason=f"{SHARED_PINBALL} not found (shared/ beside the clone)")

WALLS = """polygon 0.0 0.0 0.0 0.01 1.0 0.01 1.0 0.0
polygon 0.0 0.0 0.01 0.0 0.01 1.0 0.0 1.0
polygon 0.0 1.0 0.0 0.99 1.0 0.99 1.0 1.0
polygon 1.0 1.0 0.99 1.0 0.99 0.0 1.0 0.0
"""
HEADER = "ball 0.02\ntarget 0.9 0.2 0.04\nstart 0.2 0.9\n"
# A box around the walls and one triangle with vertices (0.4, 0.4), (0.6, 0.4), (0.5, 0.6).
TRIANGLE = HEADER + WALLS + "polygon 0.4 0.4 0.6 0.4 0.5 0.6\n"

# name: (ball r, target (x, y, r), first start, obstacles incl. walls), from the spec's table.
SPEC_TABLE = {
    "pinball_medium_gp1": (0.02, (0.2, 0.2, 0.04), (0.2, 0.9), 10),
    "pinball_medium": (0.02, (0.9, 0.2, 0.04), (0.2, 0.9), 10),
    "pinball_simple_single": (0.02, (0.9, 0.2, 0.04), (0.2, 0.9), 10),
    "pinball_hard_single": (0.015, (0.5, 0.06, 0.04), (0.055, 0.95), 18),
    "pinball_box": (0.02, (0.9, 0.2, 0.04), (0.2, 0.9), 5),
    "pinball_empty": (0.02, (0.9, 0.2, 0.04), (0.2, 0.9), 4),
}


# --- bundled files -----------------------------------------------------------------------------


def test_bundled_configs_are_the_six_files():
    assert bundled_configs() == sorted(SPEC_TABLE)


@pytest.mark.parametrize("name", sorted(SPEC_TABLE))
def test_bundled_config_matches_the_spec_table(name):
    radius, target, start, n_obstacles = SPEC_TABLE[name]
    config = load_config(name)
    assert config.name == name
    assert config.ball_radius == radius
    assert config.target == target
    assert config.starts[0] == start
    assert len(config.polygons) == n_obstacles
    np.testing.assert_array_equal(config.start_state, [*start, 0.0, 0.0])
    assert config.start_state.dtype == np.float64
    # Every standard file begins with the four 0.01-thick wall rectangles.
    assert [p.tolist() for p in config.polygons[:4]] == [p.tolist() for p in
                                                         parse_config(HEADER + WALLS).polygons]


@pytest.mark.parametrize("name", ["pinball_medium", "pinball_medium_gp1"])
def test_medium_files_keep_the_duplicated_polygon(name):
    polygons = [p.tolist() for p in load_config(name).polygons]
    duplicated = [p for i, p in enumerate(polygons) if p in polygons[:i]]
    assert len(duplicated) == 1
    assert duplicated[0][0] == [0.33399999999999996, 0.014]  # the large bottom-centre one


@needs_shared
@pytest.mark.parametrize("name", sorted(SPEC_TABLE))
def test_bundled_copies_equal_the_shared_files(name):
    packaged = resources.files("covering.envs.pinball") / "configs" / f"{name}.cfg"
    assert packaged.read_text() == (SHARED_PINBALL / f"{name}.cfg").read_text()


def test_load_by_path_and_by_object(tmp_path):
    path = tmp_path / "triangle.cfg"
    path.write_text(TRIANGLE)
    config = load_config(path)
    assert config.name == "triangle" and config.source == str(path)
    assert load_config(str(path)).polygons[-1].tolist() == [[0.4, 0.4], [0.6, 0.4], [0.5, 0.6]]
    assert load_config(config) is config
    assert load_config("pinball_box.cfg").name == "pinball_box"


def test_load_errors_name_the_choices(tmp_path):
    with pytest.raises(PinballConfigError, match="no Pinball config named 'nope'.*pinball_box"):
        load_config("nope")
    with pytest.raises(PinballConfigError, match="does not exist"):
        load_config(tmp_path / "missing.cfg")


# --- parsing -----------------------------------------------------------------------------------


def test_geometry_arrays_by_hand():
    geometry = parse_config(TRIANGLE).geometry
    assert (geometry.radius, geometry.target_x, geometry.target_y, geometry.target_r) == \
        (0.02, 0.9, 0.2, 0.04)
    assert geometry.boxes.shape == (5, 4)
    np.testing.assert_array_equal(geometry.boxes[4], [0.4, 0.6, 0.4, 0.6])
    # 4 walls x 4 edges + 3 triangle edges, the closing edge (0.5, 0.6) -> (0.4, 0.4) last.
    assert geometry.edges.shape == (19, 4)
    np.testing.assert_array_equal(geometry.offsets, [0, 4, 8, 12, 16, 19])
    np.testing.assert_array_equal(geometry.edges[16:], [[0.4, 0.4, 0.6, 0.4],
                                                        [0.6, 0.4, 0.5, 0.6],
                                                        [0.5, 0.6, 0.4, 0.4]])
    np.testing.assert_array_equal(geometry.edge_boxes[18], [0.4, 0.5, 0.4, 0.6])
    for array in (geometry.boxes, geometry.edges, geometry.edge_boxes):
        assert array.dtype == np.float64 and array.flags.c_contiguous
    assert geometry.offsets.dtype == np.int64


def test_points_in_polygon_even_odd_on_a_concave_polygon():
    # A "U": the square [0, 3] x [0, 2] with the notch [1, 2] x [1, 2] cut out, clockwise.
    u = np.array([(0, 0), (0, 2), (1, 2), (1, 1), (2, 1), (2, 2), (3, 2), (3, 0)], float)
    points = np.array([(0.5, 1.5), (1.5, 1.5), (2.5, 1.5), (1.5, 0.5), (3.5, 0.5), (-1, 1)])
    np.testing.assert_array_equal(points_in_polygon(points, u),
                                  [True, False, True, True, False, False])
    np.testing.assert_array_equal(points_in_polygon(points, u[::-1]),
                                  points_in_polygon(points, u))


def test_inside_obstacle_on_the_triangle_and_walls():
    config = parse_config(TRIANGLE)
    np.testing.assert_array_equal(
        config.inside_obstacle(np.array([(0.5, 0.45), (0.5, 0.65), (0.005, 0.5), (0.3, 0.3)])),
        [True, False, True, False])


def test_unknown_directives_blank_lines_and_several_starts():
    text = ("# a comment\nfoo 1 2 3\n\n" + HEADER.replace("start 0.2 0.9", "start 0.2 0.9 0.5 0.8")
            + "   \n" + WALLS + "note: polygon-free line\n")
    config = parse_config(text, name="extras")
    assert config.starts == ((0.2, 0.9), (0.5, 0.8))
    np.testing.assert_array_equal(config.start_state, [0.2, 0.9, 0.0, 0.0])
    assert len(config.polygons) == 4
    assert isinstance(config, PinballConfig)


# --- errors ------------------------------------------------------------------------------------

BAD = {
    # name: (text, the line the message must name or None, a phrase it must hold)
    "non-numeric": (TRIANGLE + "polygon 0.1 0.1 abc 0.2 0.3 0.3\n", 9, "non-numeric token 'abc'"),
    "paren syntax": (TRIANGLE + "polygon(0.1,0.1) (0.2,0.1) (0.2,0.2)\n", 9,
                     "unknown directive 'polygon(0.1,0.1)'"),
    "capitalised": (HEADER + "Polygon 0.1 0.1 0.2 0.1 0.2 0.2\n" + WALLS, 4,
                    "unknown directive 'Polygon'"),
    "commas": (TRIANGLE + "polygon 0.1,0.1 0.2,0.1 0.2,0.2\n", 9, "non-numeric token '0.1,0.1'"),
    "odd count": (TRIANGLE + "polygon 0.1 0.1 0.2 0.1 0.2\n", 9,
                  "odd number of coordinates (5)"),
    "two vertices": (TRIANGLE + "polygon 0.1 0.1 0.2 0.1\n", 9, "polygon has 2 vertices"),
    "odd start": (HEADER.replace("start 0.2 0.9", "start 0.2 0.9 0.3") + WALLS, 3,
                  "odd number of coordinates (3)"),
    "start in triangle": (TRIANGLE.replace("start 0.2 0.9", "start 0.5 0.45"), 3,
                          "start (0.5, 0.45) is inside an obstacle"),
    "start in wall": (TRIANGLE.replace("start 0.2 0.9", "start 0.2 0.9 0.995 0.5"), 3,
                      "start (0.995, 0.5) is inside an obstacle"),
    "start outside": (TRIANGLE.replace("start 0.2 0.9", "start 1.2 0.9"), 3,
                      "outside the unit square"),
    "no target": (TRIANGLE.replace("target 0.9 0.2 0.04\n", ""), None, "no 'target' line"),
    "no ball": (TRIANGLE.replace("ball 0.02\n", ""), None, "no 'ball' line"),
    "no start": (TRIANGLE.replace("start 0.2 0.9\n", ""), None, "no 'start' line"),
    "no polygon": (HEADER, None, "no 'polygon' line"),
    "two balls": (TRIANGLE + "ball 0.03\n", 9, "second 'ball' line (the first is line 1)"),
    "zero radius": (TRIANGLE.replace("ball 0.02", "ball 0"), 1, "0 < R < 0.5"),
    "target radius": (TRIANGLE.replace("target 0.9 0.2 0.04", "target 0.9 0.2 -1"), 2, "R > 0"),
    "target short": (TRIANGLE.replace("target 0.9 0.2 0.04", "target 0.9 0.2"), 2, "X Y R"),
    "target outside": (TRIANGLE.replace("target 0.9 0.2 0.04", "target 1.5 0.2 0.04"), 2,
                       "outside the unit square"),
    "nan": (TRIANGLE + "polygon 0.1 0.1 nan 0.1 0.2 0.2\n", 9, "non-finite number 'nan'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_config_gives_one_line_error_naming_the_line(case):
    text, line, phrase = BAD[case]
    with pytest.raises(PinballConfigError) as info:
        parse_config(text, name="bad", source="bad.cfg")
    message = str(info.value)
    assert "\n" not in message
    assert phrase in message
    expected_prefix = f"bad.cfg, line {line}: " if line is not None else "bad.cfg: "
    assert message.startswith(expected_prefix), message
    assert isinstance(info.value, ValueError)


def test_bad_config_file_error_names_the_path(tmp_path):
    path = tmp_path / "broken.cfg"
    path.write_text(TRIANGLE + "polygon 0.1 0.1 0.2\n")
    with pytest.raises(PinballConfigError, match=rf"^{path}, line 9: .*odd number"):
        load_config(path)
