"""The firmware VCU in the offline closed loop: energy beside the float controller's."""

from __future__ import annotations

import pytest

from firmware_model.config import STRATEGY_NAMES


@pytest.mark.parametrize("strategy", STRATEGY_NAMES)
def test_fixed_point_battery_energy_is_within_a_tenth_of_a_percent_of_the_float_controller(
    strategy, manhattan_runs, manhattan_fixed_runs
):
    fixed, _ = manhattan_fixed_runs
    ref = manhattan_runs[(strategy, "paper")]
    assert fixed[strategy].controller == "fixed" and ref.controller == "float"
    assert abs(fixed[strategy].energy_kj / ref.energy_kj - 1.0) < 1e-3
    assert abs(fixed[strategy].distance_km - ref.distance_km) < 1e-3


def test_fixed_point_vdclink_keeps_the_benefit_over_uniform(manhattan_fixed_runs):
    fixed, _ = manhattan_fixed_runs
    gain = fixed["vdclink"].km_per_kwh / fixed["uniform"].km_per_kwh - 1.0
    assert 0.04 < gain < 0.07


def test_fixed_point_run_energy_balance_closes(manhattan_fixed_runs):
    fixed, _ = manhattan_fixed_runs
    for run in fixed.values():
        assert abs(run.energy.balance_error_j()) < 1e-6 * run.energy.battery_terminal
