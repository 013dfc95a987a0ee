"""gamma_opt (Eq. 24) behaves as Section 4.2 describes."""

from __future__ import annotations

import numpy as np
import pytest

from plant.split import GAMMAS, optimal_gamma


@pytest.mark.parametrize("speed_rpm", [800.0, 1500.0, 2500.0, 3500.0])
def test_paper_convention_puts_low_demand_on_the_rear_axle_alone(loss_map, speed_rpm):
    sl = loss_map.at(speed_rpm, 90.0)
    gamma, _ = optimal_gamma(sl, 0.10 * 4 * sl.motoring_limit_nm, 2, idle_paper=True)
    assert gamma == 0.0


@pytest.mark.parametrize("speed_rpm", [300.0, 1500.0, 3000.0])
@pytest.mark.parametrize("share", [0.55, 0.8, 1.0, 1.3])
def test_gamma_is_half_above_half_the_available_torque(loss_map, speed_rpm, share):
    sl = loss_map.at(speed_rpm, 90.0)
    gamma, _ = optimal_gamma(sl, share * 4 * sl.motoring_limit_nm, 2, idle_paper=True)
    assert gamma == 0.5


def test_the_chosen_split_is_the_cheapest_feasible_one(loss_map):
    sl = loss_map.at(1800.0, 80.0)
    demand = 1.3 * sl.motoring_limit_nm
    gamma, power = optimal_gamma(sl, demand, 2, idle_paper=True)
    costs = []
    for g in GAMMAS:
        front, rear = g * demand / 2, (1 - g) * demand / 2
        if rear <= sl.motoring_limit_nm:
            costs.append(2 * (sl.dc_power_w_scalar(front, True) + sl.dc_power_w_scalar(rear, True)))
    assert power == pytest.approx(min(costs), rel=1e-12)
    assert (1 - gamma) * demand / 2 <= sl.motoring_limit_nm


def test_physical_convention_never_idles_a_motor_above_base_speed(loss_map):
    sl = loss_map.at(2500.0, 82.0)
    for share in np.linspace(0.02, 0.5, 10):
        gamma, _ = optimal_gamma(sl, share * 4 * sl.motoring_limit_nm, 2, idle_paper=False)
        assert gamma > 0.0


def test_the_firmware_numbers_the_strategies_as_the_plant_names_them_and_the_dbc_codes_them():
    from dbc import database
    from firmware_model.config import STRATEGY_NAMES
    from plant.split import STRATEGIES

    choices = database().get_message_by_name("VCU_STATUS").get_signal_by_name("Vcu_Strategy").choices
    assert STRATEGY_NAMES == STRATEGIES
    assert [str(choices[i]).lower() for i in range(len(STRATEGIES))] == list(STRATEGIES)
