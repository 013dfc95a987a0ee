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


def _python_loop(cycle, strategy, idle, soc0=0.20, aux_w=None, params=None, loss_map=None, keep_trace=True):
    """The same run stepped by the Python generator (`plant_loop`) with the float controller as an object."""
    from plant.allocation import FloatController
    from plant.params import DEFAULT
    from plant.simulate import checked_aux_w
    from plant.split import make_strategy

    params = params or DEFAULT
    aux = checked_aux_w(params, soc0, aux_w)
    ctrl = FloatController(
        params, loss_map, make_strategy(strategy, idle, params), idle == "paper", aux
    )
    return simulate(cycle, strategy, idle, soc0, aux_w, params, loss_map, ctrl, keep_trace)


@pytest.mark.parametrize(
    ("strategy", "idle", "soc0", "seconds"),
    [("uniform", "paper", 0.20, None), ("vnorm", "paper", 0.20, None), ("vdclink", "physical", 0.20, None),
     ("vdclink", "paper", 0.052, 300.0), ("vnorm", "physical", 0.001, 300.0), ("vdclink", "paper", 1.0, 200.0),
     ("vdclink", "paper", 0.93, 200.0)],
)  # fmt: skip
def test_the_compiled_offline_loop_is_the_python_loop_bit_for_bit(manhattan, loss_map, strategy, idle, soc0, seconds):
    """`simulate` runs the float controller's loop compiled whole; the HIL steps the Python generator over the
    same kernels: every energy account, figure and trace sample equal (also in the BMS's derating bands, at both
    ends, and with a pack that runs empty)."""
    cycle = manhattan if seconds is None else manhattan.truncated(seconds)
    compiled = simulate(cycle, strategy, idle, soc0, loss_map=loss_map)
    stepped = _python_loop(cycle, strategy, idle, soc0, loss_map=loss_map)
    assert compiled.energy == stepped.energy
    assert compiled.figures == stepped.figures and compiled.limited_steps == stepped.limited_steps
    assert compiled.warnings == stepped.warnings
    if soc0 == 0.001:  # the case meant to run the pack empty does
        assert any("pack empty" in w for w in compiled.warnings)
    for name in ("speed_kmh", "demand_nm", "gamma", "front_nm", "rear_nm", "v_dc", "soc", "battery_power_w"):
        np.testing.assert_array_equal(getattr(compiled.trace, name), getattr(stepped.trace, name), err_msg=name)
    streamed = simulate(cycle, strategy, idle, soc0, loss_map=loss_map, keep_trace=False)
    assert streamed.trace is None and streamed.energy == compiled.energy and streamed.figures == compiled.figures


def test_a_pack_that_can_no_longer_feed_the_auxiliary_load_stops_the_run_with_one_line(manhattan, loss_map):
    """Eq. 25 has no current for a power above V_oc^2 / 4R: a 160 kW auxiliary load starts (the pack gives
    168 kW at 20 % SOC) and fails as the OCV falls; both loops say so alike."""
    from plant.battery import BatteryLimitError

    cycle = manhattan.truncated(120.0)
    errors = []
    for run in (simulate, _python_loop):
        for keep_trace in (True, False):
            with pytest.raises(BatteryLimitError) as caught:
                run(cycle, "uniform", "paper", 0.20, aux_w=160e3, loss_map=loss_map, keep_trace=keep_trace)
            errors.append(str(caught.value))
    assert len(set(errors)) == 1 and "160.0 kW exceeds the pack's maximum" in errors[0]


def test_the_kernels_are_compiled_for_the_generic_cpu_so_that_one_cache_serves_every_cpu():
    """numba keys its disk cache by the CPU's name and features: compiled for this CPU, the cache is a miss on
    the vcan guest's emulated CPU (a compile of minutes under TCG) and on a cluster's other machines."""
    import os

    from numba.core.registry import cpu_target

    import plant.jit  # noqa: F401  (sets the target before any compile)

    if os.environ.get("NUMBA_CPU_NAME"):
        pytest.skip("NUMBA_CPU_NAME is set: the user's target wins")
    assert cpu_target.target_context.codegen().magic_tuple()[1:] == ("generic", "")
