import pytest

from uamlit.trajectory.baselines import bl1
from uamlit.pipeline import prepare, run_bl1
from uamlit.data.scenarios import load_paper_table3, table3_scenarios


def test_bl1_hand_computed():
    r = bl1(16_190.0, 30.0, 4.0, 136.0)
    assert r.ascent_s == pytest.approx(106 / 1.5)
    assert r.descent_s == pytest.approx(132 / 1.5)
    assert r.cruise_s == pytest.approx(16_190 / 50.4)
    assert r.flight_time_s == pytest.approx(480.0, abs=0.5)


def test_bl1_rejects_elevation_above_cruise():
    with pytest.raises(ValueError, match="above the cruise altitude"):
        bl1(1000.0, 200.0, 4.0, 150.0)


def test_every_scenario_row_reproduces_the_paper_bl1_within_1_5_percent():
    paper = load_paper_table3()
    scenarios = table3_scenarios()
    assert len(scenarios) == len(paper) == 18
    for s, (_, p) in zip(scenarios, paper.iterrows()):
        assert (int(s.origin_id), s.altitude_m, s.origin_elev_m) == (p.origin, p.altitude_m, p.origin_elev_m)
        t = bl1(s.distance_m, s.origin_elev_m, s.dest_elev_m, s.altitude_m).flight_time_s
        assert t == pytest.approx(p.bl1_flight_s, rel=0.015), s.label


def test_scenario_distances_match_the_implied_ones():
    implied = {"1": 16.19, "2": 21.86, "3": 23.13, "4": 23.54, "5": 23.82}
    for s in table3_scenarios():
        assert s.distance_m / 1000 == pytest.approx(implied[s.origin_id], abs=0.2)
        assert s.dest_elev_m == 4.0


@pytest.mark.realdata
def test_bl1_through_the_pipeline(buildings):
    s = table3_scenarios()[-3]
    r = run_bl1(prepare(s, buildings))
    assert r.flight_time_s == pytest.approx(628, abs=1)
