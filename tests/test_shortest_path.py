"""The exact shortest path (scenario/shortest_path.py, docs/metrics.md#the-shortest-path): closed
forms around one disc and one block of cells, the properties any shortest path has (never below
the straight line, never above a free polyline a random sampler finds, never shorter for a
bigger robot), the pruned search against the unpruned one, and the exact distance to cells."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from seater_bench.scenario import shortest_path as sp
from seater_bench.scenario.cells import boundary_runs, point_cell_distances, segment_cell_distances
from seater_bench.scenario.geometry import point_segment_distances
from seater_bench.scenario.occupancy import from_run_lengths, run_lengths
from seater_bench.scenario.world_config import MapCells
from tests.helpers import fuzz_settings


def around_one_disc(start, goal, radius):
    """Two tangents and the arc between them, round a circle of `radius` at the origin."""
    s, g = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    ds, dg = np.hypot(*s), np.hypot(*g)
    between = math.acos(np.dot(s, g) / (ds * dg))
    arc = between - math.acos(radius / ds) - math.acos(radius / dg)
    return math.sqrt(ds * ds - radius * radius) + math.sqrt(dg * dg - radius * radius) + radius * arc


@pytest.mark.parametrize(
    ("start", "goal"), [((-3.0, 0.0), (3.0, 0.0)), ((-2.0, 0.3), (4.0, -0.2)), ((0.0, -5.0), (1.5, 2.5))]
)
def test_round_one_disc_it_is_two_tangents_and_an_arc(start, goal):
    obstacles = sp.disc_obstacles(np.array([[0.0, 0.0, 0.8]]), 0.2)  # grown to radius 1
    found = sp.shortest_path(obstacles, np.array(start), np.array(goal))
    assert found.reason == ""
    assert found.length_m == pytest.approx(around_one_disc(start, goal, 1.0), abs=1e-9)
    # The drawn path is that curve: on the circle or outside it, its ends the start and the goal.
    assert np.allclose(found.points[[0, -1]], [start, goal])
    assert np.hypot(*found.points.T).min() >= 1.0 - 1e-12


def test_round_a_block_of_cells_it_hugs_the_rounded_corners():
    # A 1 x 1 m block of 0.05 m cells (2..3 m on both axes); a robot grown by 0.2 m goes over it:
    # a tangent to the circle at corner (2, 3), 1 m along the top, the mirror image to the goal.
    occupied = np.zeros((100, 100), dtype=bool)
    occupied[40:60, 40:60] = True
    obstacles = sp.map_obstacles(occupied, 0.05, (0.0, 0.0), 0.2)
    found = sp.shortest_path(obstacles, np.array([0.5, 2.5]), np.array([4.5, 2.5]))
    reach = math.sqrt(1.5**2 + 0.5**2)
    turn = math.atan2(0.5, 1.5) + math.asin(0.2 / reach)
    assert found.length_m == pytest.approx(2 * math.sqrt(reach**2 - 0.04) + 1.0 + 2 * 0.2 * turn, abs=1e-9)
    assert (
        point_cell_distances(_record(occupied, 0.05), found.points).min()
        >= 0.2 * math.cos(sp.ARC_STEP_RAD / 2) - 1e-12
    )


def test_a_wall_of_discs_with_no_gap_has_no_path_and_says_why():
    wall = np.array([[0.0, y, 0.1] for y in np.arange(-3.0, 3.01, 0.15)])
    box = (-4.0, -3.0, 4.0, 3.0)  # the wall spans the world: nothing goes round it
    obstacles = sp.disc_obstacles(wall, 0.15, box)
    found = sp.shortest_path(obstacles, np.array([-2.0, 0.0]), np.array([2.0, 0.0]))
    assert math.isnan(found.length_m) and found.reason == "no path from the start to the goal"
    assert len(found.points) == 0
    inside = sp.shortest_path(obstacles, np.array([0.05, 0.0]), np.array([2.0, 0.0]))
    assert math.isnan(inside.length_m) and inside.reason == "the start is inside an inflated obstacle"
    outside = sp.shortest_path(obstacles, np.array([-2.0, 0.0]), np.array([5.0, 0.0]))
    assert outside.reason == "the goal is outside the world"
    # Without the world's rectangle the path goes round the wall's ends.
    free = sp.shortest_path(sp.disc_obstacles(wall, 0.15), np.array([-2.0, 0.0]), np.array([2.0, 0.0]))
    assert free.reason == "" and free.length_m > 2 * math.hypot(2.0, 3.25)


def test_a_gap_just_wide_enough_is_open_and_just_too_narrow_is_closed():
    # Two discs of radius 0.5 with centres 2 m apart leave a 1 m gap: a robot grown by 0.5 fits
    # (the gap is exactly its width: the tolerance keeps it open), one grown by 0.5 + 1e-6 does not.
    discs = np.array([[0.0, 1.0, 0.5], [0.0, -1.0, 0.5]])
    box = (-3.0, -1.0, 3.0, 1.0)  # nothing goes round the pair
    start, goal = np.array([-2.0, 0.0]), np.array([2.0, 0.0])
    assert sp.shortest_path(sp.disc_obstacles(discs, 0.5, box), start, goal).length_m == pytest.approx(4.0)
    assert math.isnan(sp.shortest_path(sp.disc_obstacles(discs, 0.5 + 1e-6, box), start, goal).length_m)


def test_along_a_straight_wall_of_touching_discs_the_path_is_the_straight_line_over_their_tops():
    # 60 discs of radius 0.1, 0.2 m apart, grown to 0.3: the line y = 0.3 touches every one. The
    # search joins only neighbouring discs along it (a segment touching a disc between its ends
    # is the two tangents through that disc), and the path is the line all the same.
    wall = np.array([[0.2 * k, 0.0, 0.1] for k in range(60)])
    obstacles = sp.disc_obstacles(wall, 0.2, (-2.0, -2.0, 14.0, 2.0))
    found = sp.shortest_path(obstacles, np.array([-1.0, 0.3]), np.array([12.8, 0.3]))
    assert found.length_m == pytest.approx(13.8, abs=1e-9)
    assert np.abs(found.points[:, 1] - 0.3).max() < 1e-9


# --- properties ----------------------------------------------------------------------------------

disc_rows = st.lists(
    st.tuples(st.floats(0.0, 6.0), st.floats(0.0, 6.0), st.floats(0.05, 0.6)), min_size=1, max_size=12
)
points = st.tuples(st.floats(0.0, 6.0), st.floats(0.0, 6.0))


def _length(discs, inflation, start, goal, box=None):
    obstacles = sp.disc_obstacles(np.array(discs), inflation, box)
    return sp.shortest_path(obstacles, np.array(start), np.array(goal))


@fuzz_settings(60)
@given(disc_rows, points, points, st.floats(0.0, 0.3), st.floats(0.0, 0.3))
def test_a_bigger_robot_never_has_a_shorter_path(discs, start, goal, smaller, more):
    small = _length(discs, smaller, start, goal)
    big = _length(discs, smaller + more, start, goal)
    if math.isnan(small.length_m):
        assert math.isnan(big.length_m)  # what blocks the small robot blocks the big one
    elif not math.isnan(big.length_m):
        assert big.length_m >= small.length_m - 1e-9


@fuzz_settings(60)
@given(disc_rows, points, points, st.floats(0.0, 0.3))
def test_never_below_the_straight_line(discs, start, goal, inflation):
    found = _length(discs, inflation, start, goal)
    if not found.reason:
        assert found.length_m >= math.dist(start, goal) - 1e-12
        drawn = np.hypot(*np.diff(found.points, axis=0).T).sum()
        assert drawn <= found.length_m + 1e-9  # arcs are drawn as chords: never longer


def _free(discs, a, b):
    """Whether the segment a -> b keeps out of every (grown) disc: exact."""
    a, b = np.broadcast_to(a, (len(discs), 2)), np.broadcast_to(b, (len(discs), 2))
    return bool((point_segment_distances(discs[:, :2], a, b) >= discs[:, 2]).all())


def sampled_path(discs, start, goal, rng, samples=120):
    """A random sampler's collision-free polyline start -> goal (a probabilistic roadmap: random
    free points, joined where the segment between them is free; its shortest route), or None."""
    grown = np.asarray(discs, dtype=float)
    free = rng.uniform(-1.0, 7.0, (samples * 3, 2))
    gaps = np.hypot(free[:, None, 0] - grown[None, :, 0], free[:, None, 1] - grown[None, :, 1])
    nodes = np.vstack((start, goal, free[(gaps >= grown[None, :, 2]).all(axis=1)][:samples]))
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    rows, cols, weights = [], [], []
    for i in range(len(nodes)):
        for j in range(i + 1, len(nodes)):
            if _free(grown, nodes[i], nodes[j]):
                rows.append(i)
                cols.append(j)
                weights.append(math.dist(nodes[i], nodes[j]))
    graph = coo_matrix((weights, (rows, cols)), shape=(len(nodes), len(nodes))).tocsr()
    distance = dijkstra(graph, directed=False, indices=0)[1]
    return distance if np.isfinite(distance) else None


@fuzz_settings(25)
@given(disc_rows, points, points, st.floats(0.0, 0.3), st.integers(0, 2**32 - 1))
def test_never_above_a_free_polyline_a_sampler_finds(discs, start, goal, inflation, seed):
    found = _length(discs, inflation, start, goal)
    grown = np.array([(x, y, r + inflation) for x, y, r in discs])
    if found.reason.startswith("the "):  # start or goal inside a grown disc
        return
    sampled = sampled_path(grown, np.array(start), np.array(goal), np.random.default_rng(seed))
    if sampled is not None:
        assert found.reason == "", "the sampler found a path the search says does not exist"
        assert found.length_m <= sampled + 1e-9


@pytest.mark.parametrize("seed", range(40))
def test_the_ellipse_bound_loses_nothing(seed):
    """The pruned search (growing ellipse) equals the search over every tangent at once."""
    rng = np.random.default_rng(seed)
    count = int(rng.integers(1, 40))
    discs = np.column_stack((rng.uniform(0, 10, (count, 2)), rng.uniform(0.1, 0.8, count)))
    box = (0.0, 0.0, 10.0, 10.0) if seed % 2 else None
    obstacles = sp.disc_obstacles(discs, 0.2, box)
    start, goal = rng.uniform(0, 10, 2), rng.uniform(0, 10, 2)
    pruned = sp.shortest_path(obstacles, start, goal)
    whole, complete = sp._search(obstacles, start, goal, math.inf)
    assert complete
    if pruned.reason.startswith("the "):
        return
    if whole is None:
        assert math.isnan(pruned.length_m)
    else:
        assert pruned.length_m == pytest.approx(whole.length_m, abs=1e-9)


@fuzz_settings(40)
@given(st.integers(0, 2**32 - 1), st.floats(0.05, 0.3))
def test_on_a_map_never_above_a_free_polyline_and_never_through_a_cell(seed, inflation):
    rng = np.random.default_rng(seed)
    occupied = rng.random((24, 24)) < 0.08
    record = _record(occupied, 0.25)
    obstacles = sp.map_obstacles(occupied, 0.25, (0.0, 0.0), inflation)
    start, goal = rng.uniform(0, 6, 2), rng.uniform(0, 6, 2)
    found = sp.shortest_path(obstacles, start, goal)
    if found.reason.startswith("the "):
        assert point_cell_distances(record, np.array([start, goal])).min() < inflation + 1e-9
        return
    nodes = np.vstack((start, goal, rng.uniform(0, 6, (90, 2))))
    nodes = nodes[point_cell_distances(record, nodes) >= inflation]
    i, j = np.triu_indices(len(nodes), 1)
    free = segment_cell_distances(record, np.hstack((nodes[i], nodes[j]))) >= inflation
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    graph = coo_matrix(
        (np.hypot(*(nodes[j] - nodes[i]).T)[free], (i[free], j[free])), shape=(len(nodes),) * 2
    )
    sampled = dijkstra(graph.tocsr(), directed=False, indices=0)[1] if len(nodes) > 1 else math.inf
    if np.isfinite(sampled) and nodes[1].tolist() == list(goal):
        assert found.reason == "" and found.length_m <= sampled + 1e-9
    if not found.reason:
        # The drawn path keeps the radius from every cell (its arcs as chords: a hair inside).
        segments = np.hstack((found.points[:-1], found.points[1:]))
        sag = inflation * (1 - math.cos(sp.ARC_STEP_RAD / 2))
        assert segment_cell_distances(record, segments).min() >= inflation - sag - 1e-9


# --- cells -----------------------------------------------------------------------------------------


def _record(occupied, resolution, origin=(0.0, 0.0)):
    rows, cols = occupied.shape
    return MapCells(
        resolution_m=resolution, origin_m=origin, rows=rows, cols=cols, run_lengths=run_lengths(occupied)
    )


@pytest.mark.parametrize("first", [False, True])
def test_run_lengths_give_the_grid_back(first):
    grid = np.random.default_rng(1).random((7, 9)) < 0.4
    grid[0, 0] = first
    lengths = run_lengths(grid)
    assert (lengths[0] == 0) == first and sum(lengths) == grid.size
    assert (from_run_lengths(lengths, 7, 9) == grid).all()


def test_the_boundary_runs_are_merged_straight_edges():
    occupied = np.zeros((4, 5), dtype=bool)
    occupied[1:3, 1:4] = True  # a 2 x 3 block: four sides, one run each
    runs = boundary_runs(occupied)
    assert sorted(map(tuple, runs)) == [(1, 1, 1, 3), (1, 1, 4, 1), (1, 3, 4, 3), (4, 1, 4, 3)]


def test_the_distance_to_cells_is_exact_to_the_cell_boundary():
    # One occupied cell [1, 1.5] x [2, 2.5] (0.5 m cells, origin (0, 0)).
    occupied = np.zeros((8, 8), dtype=bool)
    occupied[4, 2] = True
    record = _record(occupied, 0.5)
    probes = np.array([[1.25, 3.0], [0.7, 2.2], [2.0, 3.0], [1.2, 2.3], [1.5, 2.5]])
    expected = [0.5, 0.3, math.hypot(0.5, 0.5), 0.0, 0.0]  # above, left, off a corner, inside, on it
    assert point_cell_distances(record, probes) == pytest.approx(expected, abs=1e-12)
    # A segment across the corner (1.5, 2.5)'s diagonal, 0.1 m out, and one crossing the cell
    # with both ends outside it.
    out, along = np.array([1.0, 1.0]) / math.sqrt(2), np.array([1.0, -1.0]) / math.sqrt(2)
    passing = np.concatenate(((1.5, 2.5) + 0.1 * out - along, (1.5, 2.5) + 0.1 * out + along))
    crossing = np.array([0.0, 2.25, 3.0, 2.25])
    got = segment_cell_distances(record, np.vstack((passing, crossing)))
    assert got == pytest.approx([0.1, 0.0], abs=1e-12)
    # Far from everything: found by the growing search, still exact.
    far = segment_cell_distances(record, np.array([[30.0, 2.25, 31.0, 2.25]]))
    assert far[0] == pytest.approx(30.0 - 1.5, abs=1e-12)
