"""The interpolated loss map against the dq solver it was built from."""

from __future__ import annotations

import numpy as np
import pytest

from plant import motor as dq
from plant.params import DEFAULT


def test_interpolated_dc_power_is_within_1w_plus_a_tenth_of_a_percent_of_the_dq_solution(loss_map):
    rng = np.random.default_rng(7)
    speed = rng.uniform(0.0, 4400.0, 3000)
    v_dc = rng.uniform(68.0, 112.0, 3000)
    t_mot, t_gen = loss_map.torque_limits_nm(speed, v_dc)
    torque = np.where(rng.uniform(size=3000) < 0.6, rng.uniform(0, 1, 3000) * t_mot, -rng.uniform(0, 1, 3000) * t_gen)
    exact = dq.solve(DEFAULT.motor, speed, torque, v_dc)
    assert np.all(exact.feasible)
    eta = DEFAULT.driveline.inverter_efficiency
    exact_dc = np.where(exact.p_elec_w >= 0, exact.p_elec_w / eta, exact.p_elec_w * eta)
    error = np.abs(loss_map.dc_power_w(speed, torque, v_dc) - exact_dc)
    assert np.all(error < 1.0 + 1e-3 * np.abs(exact_dc))


def test_slice_and_grid_interpolation_agree(loss_map):
    sl = loss_map.at(1234.5, 83.3)
    torque = np.linspace(0.0, sl.motoring_limit_nm, 17)
    grid = loss_map.dc_power_w(1234.5, torque, 83.3)
    mech = torque * 1234.5 * np.pi / 30
    np.testing.assert_allclose((mech + sl.traction_loss_w(torque)) / 0.95, grid, rtol=1e-12)
    for t in (-30.0, 0.0, 45.0):
        cu, fe = loss_map.losses_w(1234.5, t, 83.3)
        assert sl.losses_w(t) == pytest.approx((float(cu), float(fe)), rel=1e-12)


def test_limits_fall_with_voltage_above_base_speed(loss_map):
    low, _ = loss_map.torque_limits_nm(3000.0, 72.0)
    high, _ = loss_map.torque_limits_nm(3000.0, 108.0)
    assert low < 0.8 * high


def test_a_motor_at_rest_with_no_torque_has_no_loss(loss_map):
    assert loss_map.at(0.0, 82.0).losses_w(0.0) == pytest.approx((0.0, 0.0), abs=1e-9)


def test_physical_idle_motor_above_base_speed_pays_iron_and_field_weakening_loss(loss_map):
    cu, fe = loss_map.at(2000.0, 82.0).losses_w(0.0)
    assert fe > 50.0 and cu > 100.0
    assert loss_map.at(2000.0, 82.0).dc_power_w_scalar(0.0, idle_paper=True) == 0.0
