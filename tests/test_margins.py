"""The margins of uamlit's decisions (uamlit.margins): ties ordered by a stable key, values snapped to a
binary grid; and the two places the pipeline snaps (a region's rows) or fixes (a flat optimum's points)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from uamlit.decomposition.regions import Region
from uamlit.margins import CONTAIN_TOL_M, SNAP_STEP_M, TIME_TIE_S, ranked, snapped
from uamlit.planning.graph import segment_time
from uamlit.planning.sequences import canonical_path, sequence_times

SETTINGS = dict(derandomize=True, deadline=None, max_examples=60)


@settings(**SETTINGS)
@given(st.lists(st.floats(0.0, 10.0), min_size=0, max_size=30), st.floats(0.0, 0.5))
def test_ranked_is_increasing_and_keeps_ties_together(values, tie) -> None:
    order = ranked(values, tie, key=lambda i: -i)
    assert sorted(order) == list(range(len(values)))
    v = [values[i] for i in order]
    # increasing up to the tie; a value ranked before a smaller one is within the tie of it
    for a, b in zip(v, v[1:]):
        assert b >= a - tie
    # values far below the tie of each other are never reordered by the key
    for i, j in zip(order, order[1:]):
        if values[i] > values[j]:
            assert values[i] - values[j] <= tie


def test_ranked_decides_a_tie_by_the_key_whatever_the_last_bits() -> None:
    a = ranked([5.0, 3.0 + 1e-12, 3.0], TIME_TIE_S)
    b = ranked([5.0, 3.0, 3.0 + 1e-12], TIME_TIE_S)
    assert a == b == [1, 2, 0]
    assert ranked([2.0, math.nan, 1.0, math.inf], 0.1) == [2, 0, 1, 3]   # undefined values last


@settings(**SETTINGS)
@given(st.floats(-4e5, 4e5, allow_nan=False), st.integers(-4, 4))
def test_snapped_values_a_few_last_bits_apart_are_the_same_bits(x, k) -> None:
    y = x + k * math.ulp(x) if x else x
    on_grid = snapped(x, SNAP_STEP_M)
    assert on_grid == snapped(on_grid, SNAP_STEP_M) and abs(on_grid - x) <= SNAP_STEP_M / 2
    frac = x / SNAP_STEP_M - math.floor(x / SNAP_STEP_M)
    if 1e-6 < abs(frac - 0.5):   # not within rounding of a grid cell's edge
        assert snapped(y, SNAP_STEP_M) == on_grid
    rel = snapped(x)
    assert abs(rel - x) <= 2.0 ** -30 * abs(x) and snapped(rel) == rel


def _pentagon() -> Region:
    rng = np.random.default_rng(3)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 5))
    v = np.c_[305_000 + 800 * np.cos(ang), 62_000 + 500 * np.sin(ang)]
    e = np.roll(v, -1, axis=0) - v
    A = np.c_[e[:, 1], -e[:, 0]] / np.hypot(*e.T)[:, None]
    return Region(7, A, np.einsum("ij,ij->i", A, v), v.mean(0), np.eye(2), v.mean(0), 1, v)


def test_a_snapped_region_lies_inside_and_snapping_again_changes_nothing() -> None:
    r = _pentagon()
    s = r.snapped()
    assert np.all(np.abs(s.A * 2 ** 26 - np.round(s.A * 2 ** 26)) == 0)   # normals on the grid
    # every vertex of the snapped region is inside the original, and within 0.4 mm of its edges
    poly = shapely.Polygon(r.vertices)
    inner = shapely.Polygon(_vertices(s))
    assert poly.buffer(1e-9).covers(inner)
    assert poly.area - inner.area <= 4e-4 * poly.length
    again = s.snapped()
    np.testing.assert_array_equal(again.A, s.A)
    np.testing.assert_array_equal(again.b, s.b)
    assert r.contains(r.seed) and s.contains(r.seed)


def _vertices(r: Region) -> np.ndarray:
    from uamlit.decomposition.halfspaces import halfspace_polygon

    return halfspace_polygon(r.A, r.b, r.d)[1]


def test_the_free_points_of_a_straight_path_go_to_the_middle_of_their_overlaps() -> None:
    """Three boxes in a row: the time-optimal path is straight, and its two transition points may lie
    anywhere in the overlaps [900, 1000] and [1900, 2000]; whatever the solver returned, they go to the
    middles 950 and 1950, and the time does not change."""
    regs = [Region.box(0, 0, 1000, 0, 200), Region.box(1, 900, 2000, 0, 200), Region.box(2, 1900, 3000, 0, 200)]
    wind = np.array([1.0, 2.0])
    for x1, x2 in ((901.0, 1999.0), (999.5, 1900.2), (950.0, 1950.0)):
        path = np.array([[50.0, 100.0], [x1, 100.0 + 1e-7], [x2, 100.0], [2950.0, 100.0]])
        out = canonical_path(path, regs, wind, 50.4)
        np.testing.assert_allclose(out[1:3], [[950.0, 100.0], [1950.0, 100.0]], atol=1e-6)
        np.testing.assert_array_equal(out[[0, -1]], path[[0, -1]])
    times, paths = sequence_times(regs, [[0, 1, 2]], (50.0, 100.0), (2950.0, 100.0), wind)
    np.testing.assert_allclose(paths[0][1:3], [[950.0, 100.0], [1950.0, 100.0]], atol=1e-3)
    # the straight line's own time: nothing is lost by moving the points along it
    assert times[0] == pytest.approx(float(segment_time(np.array([2900.0, 0.0]), wind, 50.4)), rel=1e-9)


def test_a_bend_stays_where_the_path_turns() -> None:
    """An L of two boxes: the path bends at the inner corner, which is not free, and stays."""
    regs = [Region.box(0, 0, 1000, 0, 200), Region.box(1, 800, 1000, 0, 1000)]
    path = np.array([[50.0, 100.0], [1000.0, 200.0], [900.0, 950.0]])
    out = canonical_path(path, regs, np.zeros(2), 50.4)
    np.testing.assert_array_equal(out, path)
    assert regs[0].contains(out[1], CONTAIN_TOL_M) and regs[1].contains(out[1], CONTAIN_TOL_M)
