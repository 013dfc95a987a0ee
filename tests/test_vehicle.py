"""Vehicle, driveline and sizing against Tables 1, 3 and 4."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from plant import sizing
from plant import vehicle as veh
from plant.params import DEFAULT

V, D = DEFAULT.vehicle, DEFAULT.driveline


def test_rolling_radius_gives_377_wheel_rpm_at_47_kmh():
    assert 47 / 3.6 / V.wheel_radius_m * 30 / math.pi == pytest.approx(377, abs=1.0)


def test_gear_ratio_turns_125nm_into_the_unit_peak_wheel_torque():
    assert D.gear_ratio == pytest.approx(11.26, abs=0.01)
    assert 125 * D.gear_ratio * D.gear_efficiency == pytest.approx(1337)


def test_motor_2000_rpm_is_about_22_kmh():
    kmh = 2000 / D.gear_ratio * math.pi / 30 * V.wheel_radius_m * 3.6
    assert kmh == pytest.approx(22.2, abs=0.3)


@pytest.mark.parametrize(
    "row",
    [r for r in sizing.table3(DEFAULT) if "acceleration" not in r.requirement and "deceleration" not in r.requirement]
    + sizing.table4(DEFAULT),
    ids=lambda r: f"{r.requirement}-{r.quantity}",
)
def test_sizing_reproduces_the_papers_tables_within_one_percent(row):
    assert row.model == pytest.approx(row.paper, rel=0.01)


def test_papers_acceleration_torque_is_curb_mass_on_the_free_radius():
    row = next(r for r in sizing.table3(DEFAULT) if "acceleration" in r.requirement)
    assert row.model == pytest.approx((3500 * 3 + veh.rolling_n(V)) * V.wheel_radius_m)
    assert "2536 Nm" in row.note  # 2533 in the paper


def test_vehicle_at_rest_stays_at_rest_under_a_force_below_rolling_resistance():
    assert veh.acceleration_ms2(V, 0.5 * veh.rolling_n(V), 0.0) == 0.0
    assert veh.acceleration_ms2(V, 2.0 * veh.rolling_n(V), 0.0) > 0.0


def test_ideal_brake_distribution_moves_load_to_the_front_when_braking_harder():
    assert veh.ideal_front_brake_share(V, 0.0) == V.front_static_fraction
    assert veh.ideal_front_brake_share(V, 3.0) > veh.ideal_front_brake_share(V, 1.0) > 0.5


@given(st.floats(-2e4, 2e4), st.floats(0.0, 30.0))
def test_level_road_fast_path_equals_the_general_equations(force_n, speed_ms):
    from plant.vehicle import acceleration_ms2, level_road, road_load_n

    road = level_road(DEFAULT.vehicle)
    assert road.road_load_n(speed_ms) == pytest.approx(road_load_n(DEFAULT.vehicle, speed_ms), rel=1e-12)
    expected = acceleration_ms2(DEFAULT.vehicle, force_n, speed_ms)
    assert road.acceleration_ms2(force_n, speed_ms) == pytest.approx(expected, rel=1e-12, abs=1e-12)
