import dataclasses
import math

import pytest

from uamlit.params import Limits, Params, SolverOptions, Vehicle, Wind, parameter_table


def test_paper_values_are_the_defaults():
    v, lim, w = Vehicle(), Limits(), Wind()
    assert (v.mass_kg, v.rotor_radius_m, v.n_rotors, v.max_power_kw) == (2940.0, 4.0, 4, 494.25)
    assert v.max_energy_mj == pytest.approx(1131.35)
    assert (lim.max_vertical_speed_ms, lim.max_horizontal_speed_ms) == (1.5, 50.4)
    assert lim.max_accel_ms2 == pytest.approx(9.8 / math.sqrt(2))
    assert (lim.min_altitude_m, lim.max_altitude_m, lim.vertical_buffer_m, lim.lateral_buffer_m) == (136, 1225, 50, 25)
    assert (w.east_ms, w.north_ms) == (1.6, 4.9)
    t = Params().transcription
    assert (t.n_ascent, t.n_descent) == (10, 10)
    s = SolverOptions()
    assert (s.tol, s.max_iterations) == (1e-4, 3000)
    assert min(t.n_cruise) >= 20 and max(t.n_cruise) <= 100


def test_parameters_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        Vehicle().mass_kg = 1.0  # type: ignore[misc]


@pytest.mark.parametrize("alt", [135.9, 1225.1, -1])
def test_altitude_outside_limits_is_rejected(alt):
    with pytest.raises(ValueError, match="outside the permitted 136-1225"):
        Limits().check_altitude(alt)


def test_parameter_table_lists_every_field_with_units():
    rows = parameter_table()
    names = {(g, n) for g, n, _, _ in rows}
    assert ("vehicle", "mass") in names and ("limits", "max_horizontal_speed") in names
    units = {(g, n): u for g, n, _, u in rows}
    values = {(g, n): v for g, n, v, _ in rows}
    assert values[("solver", "tol")] == "0.0001" and values[("vehicle", "solidity")] == "0.055"
    assert units[("vehicle", "mass")] == "kg" and units[("limits", "max_pitch")] == "°"
