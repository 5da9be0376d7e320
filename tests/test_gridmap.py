"""Tests for covering.envs.gridmap: parsing, the move table, adjacency and map errors.

Small maps are written out here and every expected number is worked by hand in a comment.
"""

import re
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from covering.envs import GridMap, MapError, bundled_maps, load_map, parse_map
from covering.envs.gridmap import ACTION_NAMES, MOVES

# shared/ lies beside the checkout (in CI too); tests that compare with it skip without it.
SHARED_GRIDS = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "grids"
needs_shared = pytest.mark.skipif(not SHARED_GRIDS.is_dir(), reason=f"{SHARED_GRIDS} not found")
UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3

# 3 x 4, free cells on the border and no surrounding wall. Uses 'a', '-', ' ', '#', 'g', 'w', 'G'.
#   col 0123
#   0  "a- -"     free 0:(0,0) 1:(0,1) 2:(0,2) 3:(0,3)
#   1  " #g "     free 4:(1,0) 5:(1,2) 6:(1,3); wall (1,1)
#   2  "w- G"     free 7:(2,1) 8:(2,2) 9:(2,3); wall (2,0)
MAP_A = "a- -\n #g \nw- G\n"
MAP_A_CELLS = [(0, 0), (0, 1), (0, 2), (0, 3), (1, 0), (1, 2), (1, 3), (2, 1), (2, 2), (2, 3)]
# (up, right, down, left) from each cell; a move into a wall or off the map stays.
MAP_A_NEXT = [
    [0, 1, 4, 0],  # (0,0): up/left off the map
    [1, 2, 1, 0],  # (0,1): down is the '#'
    [2, 3, 5, 1],  # (0,2)
    [3, 3, 6, 2],  # (0,3): right off the map
    [0, 4, 4, 4],  # (1,0): right '#', down 'w', left off the map
    [2, 6, 8, 5],  # (1,2): left is the '#'
    [3, 6, 9, 5],  # (1,3): right off the map
    [7, 8, 7, 7],  # (2,1): up '#', down off the map, left 'w'
    [5, 9, 8, 7],  # (2,2): down off the map
    [6, 9, 9, 8],  # (2,3): right and down off the map
]
MAP_A_INDEX_GRID = [[0, 1, 2, 3], [4, -1, 5, 6], [-1, 7, 8, 9]]


def _free_count(text: str) -> int:
    """Free cells by counting characters: everything on a line that is not a wall."""
    return sum(ch not in "Xw#" for line in text.splitlines() for ch in line)


def _same_map(a: GridMap, b: GridMap) -> None:
    np.testing.assert_array_equal(a.walls, b.walls)
    np.testing.assert_array_equal(a.cells, b.cells)
    np.testing.assert_array_equal(a.next_cell, b.next_cell)
    assert a.starts == b.starts
    assert a.goals == b.goals


def _rooms_map(room: int, corridor: int) -> tuple[str, int]:
    """Two square rooms of side `room` joined by a one-cell-high corridor, walled all round.

    Returns the text and its number of free cells (2 room^2 + corridor).
    """
    width = 2 * room + corridor + 2
    rows = ["X" * width]
    for r in range(room):
        link = " " if r == room // 2 else "X"
        rows.append("X" + " " * room + link * corridor + " " * room + "X")
    rows.append("X" * width)
    rows[1] = rows[1][:1] + "S" + rows[1][2:]
    rows[room] = rows[room][: width - 2] + "G" + rows[room][width - 1:]
    return "\n".join(rows) + "\n", 2 * room * room + corridor


# --- parsing -----------------------------------------------------------------------------------


def test_parse_walls_cells_and_shape_by_hand():
    grid = parse_map(MAP_A, name="a")
    assert grid.name == "a"
    assert (grid.height, grid.width, grid.n_states) == (3, 4, 10)
    np.testing.assert_array_equal(
        grid.walls,
        [[False, False, False, False], [False, True, False, False], [True, False, False, False]],
    )
    assert grid.walls.dtype == np.bool_
    assert grid.cells.dtype == np.int64 and grid.next_cell.dtype == np.int64
    assert [tuple(c) for c in grid.cells.tolist()] == MAP_A_CELLS


def test_next_cell_for_every_move_with_walls_and_map_edges():
    grid = parse_map(MAP_A)
    np.testing.assert_array_equal(grid.next_cell, MAP_A_NEXT)
    # Every unblocked move lands exactly one MOVES step away.
    for s, (r, c) in enumerate(MAP_A_CELLS):
        for a in range(4):
            t = grid.next_cell[s, a]
            if t != s:
                assert tuple(grid.cells[t]) == (r + MOVES[a][0], c + MOVES[a][1])


def test_action_order_is_up_right_down_left():
    assert ACTION_NAMES == ("up", "right", "down", "left")
    np.testing.assert_array_equal(MOVES, [(-1, 0), (0, 1), (1, 0), (0, -1)])


def test_starts_and_goals_from_all_marker_characters():
    grid = parse_map(MAP_A)
    assert grid.starts == (0,)            # 'a' at (0,0)
    assert grid.goals == (5, 9)           # 'g' at (1,2), 'G' at (2,3)
    # 'S' twice and 'X' walls; two starts in reading order, no goal.
    #   "XXXX" / "XS X" / "X SX" / "XXXX": free 0:(1,1)S 1:(1,2) 2:(2,1) 3:(2,2)S
    grid = parse_map("XXXX\nXS X\nX SX\nXXXX\n")
    assert grid.n_states == 4
    assert grid.starts == (0, 3)
    assert grid.goals == ()
    assert grid.walls.sum() == 12


def test_default_start_is_first_free_cell_in_reading_order():
    # "XX-" / "---": the first free cell is (0,2), index 0.
    grid = parse_map("XX-\n---\n")
    assert grid.starts == (0,)
    assert tuple(grid.cells[0]) == (0, 2)
    assert [tuple(c) for c in grid.cells.tolist()] == [(0, 2), (1, 0), (1, 1), (1, 2)]


@pytest.mark.parametrize("free", [" ", "-"])
@pytest.mark.parametrize("wall", ["X", "w", "#"])
def test_each_wall_and_free_character(free, wall):
    grid = parse_map(f"{free}{wall}{free}\n{free}{free}{free}\n")
    np.testing.assert_array_equal(grid.walls, [[False, True, False], [False, False, False]])
    assert grid.n_states == 5


def test_dash_and_space_parse_identically():
    _same_map(parse_map("- -\n -X\n"), parse_map("   \n  X\n"))
    _same_map(parse_map("---\n--#\n"), parse_map("   \n  w\n"))


def test_crlf_line_endings_parse_like_lf():
    _same_map(parse_map(MAP_A.replace("\n", "\r\n")), parse_map(MAP_A))


def test_trailing_blank_lines_are_ignored():
    _same_map(parse_map(MAP_A + "\n\n"), parse_map(MAP_A))
    _same_map(parse_map(MAP_A.rstrip("\n")), parse_map(MAP_A))


# --- adjacency and indexing --------------------------------------------------------------------


def test_adjacency_of_open_two_by_three_by_hand():
    # 0 1 2
    # 3 4 5   edges 0-1 1-2 3-4 4-5 0-3 1-4 2-5
    adj = parse_map("---\n---\n").adjacency()
    expected = np.array([
        [0, 1, 0, 1, 0, 0],
        [1, 0, 1, 0, 1, 0],
        [0, 1, 0, 0, 0, 1],
        [1, 0, 0, 0, 1, 0],
        [0, 1, 0, 1, 0, 1],
        [0, 0, 1, 0, 1, 0],
    ], dtype=float)
    np.testing.assert_array_equal(adj, expected)
    np.testing.assert_array_equal(adj.sum(axis=1), [2, 3, 2, 2, 3, 2])


def test_adjacency_of_walled_two_by_three_by_hand():
    # "---" / "-X-": free 0:(0,0) 1:(0,1) 2:(0,2) 3:(1,0) 4:(1,2); edges 0-1 1-2 0-3 2-4.
    adj = parse_map("---\n-X-\n").adjacency()
    expected = np.zeros((5, 5))
    for i, j in [(0, 1), (1, 2), (0, 3), (2, 4)]:
        expected[i, j] = expected[j, i] = 1.0
    np.testing.assert_array_equal(adj, expected)


def test_adjacency_is_symmetric_without_self_loops_on_bundled_maps():
    for name in ["fourroom", "GridRoom-16", "GridMaze-19", "tworoom"]:
        grid = load_map(name)
        adj = grid.adjacency()
        np.testing.assert_array_equal(adj, adj.T)
        assert np.all(np.diag(adj) == 0)
        assert set(np.unique(adj)) <= {0.0, 1.0}
        # Degree = number of moves that do not stay.
        moved = (grid.next_cell != np.arange(grid.n_states)[:, None]).sum(axis=1)
        np.testing.assert_array_equal(adj.sum(axis=1), moved)


def test_index_grid_and_index_of_by_hand():
    grid = parse_map(MAP_A)
    np.testing.assert_array_equal(grid.index_grid, MAP_A_INDEX_GRID)
    assert grid.index_grid.dtype == np.int64
    for i, (r, c) in enumerate(MAP_A_CELLS):
        assert grid.index_of(r, c) == i
    assert grid.index_of(1, 2) == 5


@pytest.mark.parametrize("cell", [(1, 1), (2, 0), (-1, 0), (0, -1), (3, 0), (0, 4)])
def test_index_of_wall_or_off_map_raises(cell):
    grid = parse_map(MAP_A, name="a")
    with pytest.raises(MapError, match=re.escape(f"cell {cell} is not a free cell of map 'a'")):
        grid.index_of(*cell)


# --- to_text -----------------------------------------------------------------------------------


def test_to_text_by_hand_and_round_trip():
    grid = parse_map(MAP_A)
    # 'X' walls, ' ' free, 'S' starts, 'G' goals.
    assert grid.to_text() == "S   \n XG \nX  G\n"
    _same_map(parse_map(grid.to_text()), grid)


def test_to_text_marks_the_default_start():
    grid = parse_map("XX-\n---\n")
    assert grid.to_text() == "XXS\n   \n"
    _same_map(parse_map(grid.to_text()), grid)


def test_to_text_round_trip_on_connected_bundled_maps():
    for name in ["fourroom", "tworoom", "9x9grid", "GridRoom-16", "GridMaze-19"]:
        grid = load_map(name)
        _same_map(parse_map(grid.to_text()), grid)


# --- bundled maps ------------------------------------------------------------------------------


def _bundled_text(name: str) -> str:
    return (resources.files("covering.envs") / "maps" / f"{name}.txt").read_text()


# GridMaze-32 in shared/ holds 19 free cells (lines 20-27, columns 4-9) that no path from the
# rest reaches; the bundled copy walls them off (src/covering/envs/maps/README.md).
_UNREACHABLE = {"GridMaze-32": 19}


@needs_shared
def test_bundled_maps_are_copies_of_the_shared_grids():
    assert bundled_maps() == sorted(p.stem for p in SHARED_GRIDS.glob("*.txt"))
    for name in bundled_maps():
        if name not in _UNREACHABLE:
            assert _bundled_text(name) == (SHARED_GRIDS / f"{name}.txt").read_text(), name


@needs_shared
def test_shared_gridmaze32_is_disconnected_and_loads_with_warn():
    path = SHARED_GRIDS / "GridMaze-32.txt"
    with pytest.raises(MapError, match="2 disconnected free regions"):
        load_map(path)
    with pytest.warns(UserWarning, match="keeping the 456 cells"):
        grid = load_map(path, on_disconnected="warn")
    assert grid.n_states == _free_count(path.read_text()) - _UNREACHABLE["GridMaze-32"]
    assert load_map("GridMaze-32").n_states == grid.n_states


@pytest.mark.parametrize("name", bundled_maps())
def test_every_bundled_map_loads_with_all_its_free_cells(name):
    text = _bundled_text(name)
    grid = load_map(name)
    assert grid.name == name
    assert grid.n_states == _free_count(text)
    lines = text.splitlines()
    assert (grid.height, grid.width) == (len(lines), len(lines[0]))
    assert grid.next_cell.shape == (grid.n_states, 4)
    assert grid.next_cell.min() >= 0 and grid.next_cell.max() < grid.n_states


@pytest.mark.parametrize("name, n_free", [("fourroom", 104), ("GridRoom-16", 271),
                                          ("GridMaze-19", 161)])
@needs_shared
def test_paper_maps_free_cell_counts(name, n_free):
    # The counts from the shared files equal the numbers quoted for these maps.
    assert _free_count((SHARED_GRIDS / f"{name}.txt").read_text()) == n_free
    assert load_map(name).n_states == n_free


def test_fourroom_start_and_goal():
    grid = load_map("fourroom")
    assert tuple(grid.cells[grid.starts[0]]) == (0, 0)       # 'a'
    assert [tuple(grid.cells[g]) for g in grid.goals] == [(10, 10)]   # 'g'


# --- user map files ----------------------------------------------------------------------------


@pytest.mark.parametrize("room, corridor", [(7, 3), (9, 5), (12, 4)])
def test_load_map_from_a_user_file(tmp_path, room, corridor):
    text, n_free = _rooms_map(room, corridor)
    assert 100 <= n_free <= 300
    path = tmp_path / "rooms.txt"
    path.write_text(text)
    for arg in (path, str(path)):
        grid = load_map(arg)
        assert grid.name == "rooms"
        assert grid.n_states == n_free == _free_count(text)
        assert tuple(grid.cells[grid.starts[0]]) == (1, 1)
        assert [tuple(grid.cells[g]) for g in grid.goals] == [(room, 2 * room + corridor)]
        # Along the corridor row, right then left comes back.
        mid = grid.index_of(room // 2 + 1, room + 1)
        right = grid.next_cell[mid, RIGHT]
        assert tuple(grid.cells[right]) == (room // 2 + 1, room + 2)
        assert grid.next_cell[right, LEFT] == mid
        # Corridor cells cannot move up or down.
        assert grid.next_cell[mid, UP] == mid and grid.next_cell[mid, DOWN] == mid


def test_load_map_from_a_file_without_txt_suffix(tmp_path):
    path = tmp_path / "tiny"
    path.write_text(MAP_A)
    _same_map(load_map(path), parse_map(MAP_A))


# --- errors ------------------------------------------------------------------------------------


def test_map_error_is_a_value_error():
    assert issubclass(MapError, ValueError)


def test_unknown_character_names_char_line_and_column():
    with pytest.raises(MapError, match=r"unknown character 'z' at line 2, column 3"):
        parse_map("---\n--z\n")
    with pytest.raises(MapError, match=r"unknown character '\\t' at line 1, column 2"):
        parse_map("-\t-\n---\n")


def test_ragged_map_names_the_line():
    with pytest.raises(MapError, match=r"ragged: line 3 has 2 characters, line 1 has 3"):
        parse_map("---\n---\n--\n")


def test_no_free_cell():
    with pytest.raises(MapError, match="no free cell"):
        parse_map("XwX\n#XX\n", name="walls")


@pytest.mark.parametrize("text", ["", "\n", "\n\n\n"])
def test_empty_map(text):
    with pytest.raises(MapError, match="empty"):
        parse_map(text)


def test_disconnected_regions_error_by_default():
    with pytest.raises(MapError, match=r"'two' has 2 disconnected free regions.*on_disconnected"):
        parse_map("--X--\n", name="two")
    with pytest.raises(MapError, match="3 disconnected free regions"):
        parse_map("-X-X-\n")


def test_disconnected_warn_keeps_only_the_start_region():
    # "---X-S": region {(0,0),(0,1),(0,2)} and region {(0,4),(0,5)} holding the start.
    with pytest.warns(UserWarning, match="2 disconnected free regions.*keeping the 2 cells"):
        grid = parse_map("---X-S\n", on_disconnected="warn")
    assert [tuple(c) for c in grid.cells.tolist()] == [(0, 4), (0, 5)]
    assert grid.starts == (1,)
    np.testing.assert_array_equal(grid.walls, [[True, True, True, True, False, False]])
    np.testing.assert_array_equal(grid.next_cell, [[0, 1, 0, 0], [1, 1, 1, 0]])


def test_disconnected_warn_without_start_keeps_the_first_region():
    with pytest.warns(UserWarning, match="keeping the 3 cells"):
        grid = parse_map("---X-G\n", on_disconnected="warn")
    assert grid.n_states == 3
    assert grid.goals == ()        # the goal was in the dropped region


def test_bad_on_disconnected_value():
    with pytest.raises(MapError, match="on_disconnected must be 'error' or 'warn'"):
        parse_map("---\n", on_disconnected="ignore")


def test_unknown_bundled_name_lists_available_maps():
    with pytest.raises(MapError, match="no map named 'nosuchmap'") as info:
        load_map("nosuchmap")
    for name in bundled_maps():
        assert name in str(info.value)


def test_missing_path_raises(tmp_path):
    missing = tmp_path / "nope.txt"
    with pytest.raises(MapError, match=re.escape(f"map file {str(missing)!r} does not exist")):
        load_map(missing)
    with pytest.raises(MapError, match="does not exist"):
        load_map(tmp_path / "sub" / "map")


def test_bundled_name_with_suffix_and_no_shadowing(tmp_path, monkeypatch):
    assert load_map("fourroom.txt").n_states == load_map("fourroom").n_states
    monkeypatch.chdir(tmp_path)
    (tmp_path / "fourroom").write_text("a-\n")
    assert load_map("fourroom").n_states == 104            # the bundled map, not ./fourroom
    (tmp_path / "mine.txt").write_text("a--\n")
    assert load_map("mine.txt").n_states == 3              # a local file by its name
    with pytest.raises(MapError, match="does not exist"):
        load_map("missing.txt")
