"""The offline closed loop on the Manhattan Bus Cycle (Section 5, Table 6)."""

from __future__ import annotations

import numpy as np
import pytest

from plant.cycle import Cycle
from plant.simulate import simulate


def test_manhattan_cycle_is_3_32_km(manhattan):
    assert manhattan.distance_km == pytest.approx(3.32, abs=0.01)
    assert manhattan.duration_s == 1089


@pytest.mark.parametrize("strategy", ["uniform", "vnorm", "vdclink"])
@pytest.mark.parametrize("idle", ["paper", "physical"])
def test_battery_energy_is_wheel_energy_plus_every_loss_plus_auxiliary(manhattan_runs, strategy, idle):
    e = manhattan_runs[(strategy, idle)].energy
    assert abs(e.balance_error_j()) < 1e-3 * e.battery_terminal


def test_wheel_energy_goes_into_road_load_and_kinetic_energy(manhattan_runs):
    e = manhattan_runs[("vdclink", "paper")].energy
    net_wheel = e.wheel_traction - e.wheel_braking - e.friction_brake
    assert net_wheel == pytest.approx(e.aero + e.rolling + e.kinetic_end, rel=1e-3)


def test_driver_follows_manhattan_within_1kmh(manhattan_runs, manhattan):
    run = manhattan_runs[("uniform", "paper")]
    assert run.max_speed_error_kmh < 1.0
    assert run.distance_km == pytest.approx(manhattan.distance_km, rel=1e-3)
    assert not run.warnings


def test_paper_convention_optimisations_gain_several_percent_and_live_voltage_is_not_worse(manhattan_runs):
    u, n, d = (manhattan_runs[(s, "paper")].km_per_kwh for s in ("uniform", "vnorm", "vdclink"))
    assert n / u - 1 > 0.03
    assert d >= n


def test_physical_convention_gain_is_close_to_zero(manhattan_runs):
    u = manhattan_runs[("uniform", "physical")].km_per_kwh
    for s in ("vnorm", "vdclink"):
        assert abs(manhattan_runs[(s, "physical")].km_per_kwh / u - 1) < 0.005


def test_optimised_split_idles_the_front_motors_at_low_demand(manhattan_runs):
    t = manhattan_runs[("vdclink", "paper")].trace
    traction = t.demand_nm > 0
    assert np.mean(t.gamma[traction] == 0.0) > 0.3
    assert np.all((t.gamma[traction] >= 0.0) & (t.gamma[traction] <= 0.5))


def _cycle(speeds_kmh, dt=1.0):
    speeds = np.asarray(speeds_kmh, float)
    return Cycle("test", np.arange(len(speeds)) * dt, speeds)


def test_a_cycle_faster_than_the_top_speed_runs_to_the_end_with_a_warning(loss_map):
    cyc = _cycle([0] + [60.0] * 60 + [0])
    run = simulate(cyc, "uniform", loss_map=loss_map)
    assert run.trace.time_s[-1] == pytest.approx(cyc.duration_s - 0.01)
    assert run.trace.speed_kmh.max() < 50.0
    assert run.distance_km < cyc.distance_km
    assert run.warnings and "could not follow" in run.warnings[0]


def test_a_cycle_steeper_than_the_torque_allows_is_reported_honestly(loss_map):
    run = simulate(_cycle([0, 40, 40, 40, 0, 0, 0]), "vdclink", loss_map=loss_map)
    assert run.max_speed_error_kmh > 10.0
    assert run.warnings


def test_hard_braking_is_shared_with_the_friction_brakes(loss_map):
    run = simulate(_cycle([0, 10, 20, 30, 40, 40, 40, 40, 0, 0, 0, 0]), "uniform", loss_map=loss_map)
    assert run.energy.friction_brake > 0.0
    assert run.energy.wheel_braking > 0.0


def test_duration_runs_only_the_first_seconds(manhattan, loss_map):
    run = simulate(manhattan.truncated(30.0), "uniform", loss_map=loss_map)
    assert len(run.trace.time_s) == 3000


def test_soc_outside_zero_to_one_is_rejected(manhattan, loss_map):
    for soc in (-0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match="soc0"):
            simulate(manhattan, "uniform", soc0=soc, loss_map=loss_map)


def test_even_lossless_motors_miss_the_papers_4_83_km_per_kwh_with_400w_auxiliary(manhattan_runs):
    from hil.report.sim_table import lossless_motor_km_per_kwh

    run = manhattan_runs[("vnorm", "paper")]
    bound = lossless_motor_km_per_kwh(run)
    assert run.km_per_kwh < bound < 4.83
