"""Same inputs, same results on any machine (issue 19): the decisions between the building file and the
flight are taken with margins that rounding cannot flip (:mod:`uamlit.margins`).

Two kinds of evidence:

* **another BLAS kernel** (tier 2): the decomposition and the candidates of real rows, computed in a
  process with OpenBLAS forced to its oldest x86-64 kernel (no AVX, no FMA), equal those computed with the
  machine's own kernel: counts exactly, times to a microsecond. Before the margins, 2-25 % of a row's
  regions differed between the two kernels;
* **a 1e-9 perturbation of the inputs** (tier 1 on two rows): every obstacle vertex and seed moved by a
  relative 1e-9 (0.3 mm of an EPSG:32118 coordinate; a smooth field of the position, so that vertices
  shared by two buildings stay shared and rings stay closed), and the wind by 1e-9, give the same regions
  (counts, seeds' fates, coverage to 0.01 %), the same best candidate and candidate times within a
  millisecond. The regions' shapes move continuously (by a few millimetres typically, up to a metre at the
  far corners of long thin regions, whose edges pivot about a seed close to an obstacle): what is compared
  is what the book reports.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import shapely

from uamlit.data.scenarios import table3_scenarios
from uamlit.decomposition.decompose import decompose
from uamlit.decomposition.growth import IrisOptions
from uamlit.margins import TIME_TIE_S
from uamlit.params import Wind
from uamlit.pipeline import prepare
from uamlit.planning.gcs import GcsOptions, find_candidates

EPS = 1e-9
HERE = Path(__file__).resolve().parent


def perturbation(seed: int):
    """``xy -> xy (1 + 1e-9 u(xy))``, ``u`` a smooth field of the position with components in [-1, 1]."""
    ph = np.random.default_rng(seed).uniform(0.0, 2 * np.pi, 2)

    def move(xy):
        xy = np.asarray(xy, float)
        u = np.stack([np.sin(0.37 * xy[..., 0] + 0.23 * xy[..., 1] + ph[0]),
                      np.cos(0.29 * xy[..., 0] - 0.41 * xy[..., 1] + ph[1])], axis=-1)
        return xy * (1.0 + EPS * u)
    return move


def _row(buildings, row: str):
    s = next(s for s in table3_scenarios() if f"{s.origin_id}/{s.altitude_m:g}" == row)
    return prepare(s, buildings)


def _stages(prepared, move=None, wind_eps: float = 0.0):
    c = prepared.corridor
    polys = list(prepared.obstacles.polygons)
    grid, ends = c.seed_grid(IrisOptions().spacing_m), np.array([c.start, c.goal])
    if move is not None:
        polys, grid, ends = [shapely.transform(g, move) for g in polys], move(grid), move(ends)
    dec = decompose(polys, c, IrisOptions(), seeds=grid, priority_seeds=ends)
    w = prepared.wind_grid
    w = Wind(w.east_ms * (1 + wind_eps), w.north_ms * (1 - wind_eps))
    return dec, find_candidates(dec.regions, ends[0], ends[-1], w, prepared.params.limits, GcsOptions())


@pytest.mark.realdata
@pytest.mark.parametrize("row,seed", [("5/136", 1), ("2/165", 2)])   # the book's flight; a dense Brooklyn row
def test_regions_and_candidates_survive_a_1e9_perturbation(buildings, row, seed) -> None:
    prepared = _row(buildings, row)
    d0, g0 = _stages(prepared)
    d1, g1 = _stages(prepared, perturbation(seed), EPS)
    for what in ("seeds_used", "seeds_covered", "seeds_in_obstacle", "regions_discarded", "gap_seeds"):
        assert getattr(d1, what) == getattr(d0, what), what
    assert len(d1.regions) == len(d0.regions)
    assert abs(d1.coverage - d0.coverage) < 1e-4
    assert g1.best.region_ids == g0.best.region_ids
    assert len(g1.candidates) == len(g0.candidates)
    np.testing.assert_allclose([c.time_s for c in g1.candidates], [c.time_s for c in g0.candidates],
                               rtol=0, atol=TIME_TIE_S)
    assert abs(g1.relaxation_value_s - g0.relaxation_value_s) < TIME_TIE_S


@pytest.mark.slow
@pytest.mark.realdata
def test_the_book_flight_survives_a_1e9_perturbation_of_the_wind_and_regions(buildings) -> None:
    """The OCP stage: the book's flight with its regions' offsets and the wind moved by 1e-9 flies the same
    solves to the same status and the same flight time within 0.05 s. (These inputs differ for IPOPT,
    beyond its snapped grid, so its path and stop differ: a solve at the paper's tolerance 1e-4 is defined to
    about 1e-4 of the flight time; across machines, where the inputs are the same, it is bit for bit the
    same. IPOPT's iteration count is a property of its path, not of the flight.)"""
    from uamlit.decomposition.regions import Region
    from uamlit.pipeline import decompose_regions, plan_candidates, PlanConfig, trajectory_stage

    prepared = _row(buildings, "5/136")
    dec = decompose_regions(prepared)
    cands = plan_candidates(prepared, dec, PlanConfig())
    base = trajectory_stage(prepared, dec, cands)
    moved = [Region(r.id, r.A, r.b * (1 + EPS * np.cos(np.arange(len(r.b)))), r.seed, r.C, r.d, r.iterations,
                    r.vertices) for r in dec.regions]
    w = prepared.params.wind
    other = replace(prepared, params=replace(prepared.params, wind=Wind(w.east_ms * (1 + EPS), w.north_ms)))
    pert = trajectory_stage(other, replace(dec, regions=tuple(moved)), cands)
    assert (pert.status, pert.stop_reason, pert.ocp.best_label) == (base.status, base.stop_reason, base.ocp.best_label)
    print(f"flight {base.flight_time_s:.4f} s -> {pert.flight_time_s:.4f} s, "
          f"iterations {[r.iterations for r in base.ocp.records]} -> {[r.iterations for r in pert.ocp.records]}")
    assert abs(pert.flight_time_s - base.flight_time_s) < 0.05


def _other_kernel() -> str | None:
    """An OpenBLAS kernel every machine of this architecture runs, other than the one it picks."""
    return {"x86_64": "Prescott", "AMD64": "Prescott", "aarch64": "ARMV8"}.get(platform.machine())


@pytest.mark.slow
@pytest.mark.realdata
def test_the_stages_are_the_same_with_another_blas_kernel(buildings) -> None:
    from fingerprint import stages_fingerprint

    kernel = _other_kernel()
    if kernel is None:
        pytest.skip(f"no reference OpenBLAS kernel known for {platform.machine()}")
    rows = ["1/136", "2/136", "3/168"]
    env = {**os.environ, "OPENBLAS_CORETYPE": kernel}
    out = subprocess.run([sys.executable, str(HERE / "fingerprint.py"), *rows], env=env, check=True,
                         capture_output=True, text=True).stdout
    theirs = json.loads(out)
    for row in rows:
        ours, other = stages_fingerprint(row, buildings), theirs[row]
        for key in ("regions", "seeds_used", "seeds_covered", "discarded", "candidates"):
            assert ours[key] == other[key], (row, key)
        assert ours["coverage"] == pytest.approx(other["coverage"], abs=1e-9)
        np.testing.assert_allclose(ours["times_s"], other["times_s"], rtol=0, atol=1e-6)
        assert ours["relaxation_s"] == pytest.approx(other["relaxation_s"], abs=1e-6)
