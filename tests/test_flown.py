"""The flight as flown in 4D (trajectory.flown): the track covers the solved flight and its
re-simulation within its margin at every instant, and simplifying in time adds exactly its error."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uamlit.trajectory.flown import FlownTrack, flown_track, simplify_in_time
from uamlit.trajectory.verify import verify

from test_verify import FOOTPRINTS, PROBLEM, TRUE_WIND


@pytest.fixture(scope="module")
def flown(corner_n20):
    r = corner_n20
    assert r.ok
    v = verify(r.trajectory, FOOTPRINTS, PROBLEM.vehicle, PROBLEM.limits, TRUE_WIND)
    assert v.passed and v.resimulation is not None
    return r.trajectory, v, flown_track(r.trajectory, v.resimulation, PROBLEM.vehicle, v)


def test_track_spans_the_flight_from_pad_to_pad(flown):
    traj, v, tr = flown
    assert tr.t_s[0] == traj.t_s[0] and tr.t_s[-1] == pytest.approx(traj.t_s[-1])
    assert np.all(np.diff(tr.t_s) > 0)
    np.testing.assert_allclose(tr.xyz[0], [traj.east_m[0], traj.north_m[0], traj.alt_m[0]], atol=1e-6)
    np.testing.assert_allclose(tr.xyz[-1], [traj.east_m[-1], traj.north_m[-1], traj.alt_m[-1]], atol=v.max_alt_drift_m + 1e-6)
    # the drifts are in the margin, and the margin is a few metres
    assert v.integration_drift_m + v.max_alt_drift_m <= tr.margin_m < 10.0


def test_track_covers_the_solved_and_the_resimulated_points(flown):
    traj, v, tr = flown
    planned = np.column_stack([traj.east_m, traj.north_m, traj.alt_m])
    assert np.max(np.linalg.norm(tr.at(traj.t_s) - planned, axis=1)) <= tr.margin_m
    sim = v.resimulation
    cr = np.isfinite(sim.latlon_east_m)
    flown_pts = np.column_stack([sim.latlon_east_m[cr], sim.latlon_north_m[cr], traj.alt_m[cr]])
    assert np.max(np.linalg.norm(tr.at(traj.t_s[cr]) - flown_pts, axis=1)) <= tr.margin_m
    vert = np.isfinite(sim.alt_m) & ~cr
    assert np.max(np.abs(tr.at(traj.t_s[vert])[:, 2] - sim.alt_m[vert])) <= tr.margin_m


def test_simplified_track_stays_within_its_margin_of_the_dense_one(flown):
    _, _, tr = flown
    s = tr.simplified(2.0)
    assert len(s.t_s) < len(tr.t_s) / 3
    err = np.max(np.linalg.norm(s.at(tr.t_s) - tr.xyz, axis=1))
    assert err <= 2.0 and s.margin_m == pytest.approx(tr.margin_m + err)
    # between the points too: the difference of two piecewise-linear tracks peaks at a point
    dense = np.linspace(tr.t_s[0], tr.t_s[-1], 20001)
    assert np.max(np.linalg.norm(s.at(dense) - tr.at(dense), axis=1)) <= err + 1e-9


def test_track_checks_its_inputs():
    with pytest.raises(ValueError, match="increase"):
        FlownTrack(np.array([0.0, 0.0]), np.zeros(2), np.zeros(2), np.zeros(2), 0.0)
    with pytest.raises(ValueError, match="margin"):
        FlownTrack(np.array([0.0, 1.0]), np.zeros(2), np.zeros(2), np.zeros(2), -1.0)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(0.1, 50), st.floats(-500, 500), st.floats(-500, 500), st.floats(0, 300)),
                min_size=2, max_size=40), st.floats(0.0, 50.0))
def test_simplify_in_time_error_is_exact(rows, tol):
    a = np.array(rows, float)
    t = np.cumsum(a[:, 0])
    xyz = a[:, 1:]
    keep, err = simplify_in_time(t, xyz, tol)
    assert keep[0] == 0 and keep[-1] == len(t) - 1 and err <= tol
    interp = np.column_stack([np.interp(t, t[keep], xyz[keep, k]) for k in range(3)])
    assert np.max(np.linalg.norm(interp - xyz, axis=1)) == pytest.approx(err, abs=1e-9)
