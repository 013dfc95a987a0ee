"""The calibration builder: committed tables up to date, limits safe to interpolate, lookup cost."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest

from firmware_model import lookup
from firmware_model.calib import to_json
from firmware_model.calibration import CALIBRATION
from plant import gamma_tables, table_cost

ROOT = Path(__file__).resolve().parents[1]


def test_committed_calibration_is_up_to_date_with_the_plant(loss_map):
    committed = (ROOT / "firmware_model" / "calibration.json").read_text()
    assert committed == to_json(gamma_tables.build(loss_map)), (
        "run: python -m plant.gamma_tables firmware_model/calibration.json"
    )


@pytest.mark.parametrize("seed", [1, 2])
def test_gamma_tables_do_not_move_with_the_last_bits_of_the_losses(loss_map, seed):
    """The last bit of a loss differs between CPUs and libraries (numpy's SIMD paths, AVX-512 against AVX2;
    numba's interpolation against numpy's): a table built from a map with every loss off by up to 4 ulp either
    way must be the committed one, byte for byte."""
    rng = np.random.default_rng(seed)

    def noisy(loss):
        return loss * (1.0 + rng.integers(-4, 5, size=loss.shape) * np.finfo(np.float64).eps)

    built = gamma_tables.build(
        dataclasses.replace(loss_map, p_cu_w=noisy(loss_map.p_cu_w), p_fe_w=noisy(loss_map.p_fe_w))
    )
    assert built.gamma_vdclink == CALIBRATION.gamma_vdclink
    assert built.gamma_vnorm == CALIBRATION.gamma_vnorm


def test_interpolated_torque_limits_never_exceed_the_plants(loss_map):
    speeds = np.arange(0.0, 4400.0, 6.25)
    volts = np.arange(68.0, 112.0, 0.53)
    over = 0.0
    for s in speeds:
        for v in volts:
            speed_raw, vdc_raw = round(s * 4), round(v * 100)  # as the wire carries them
            m, g = lookup.torque_limits(CALIBRATION, speed_raw, vdc_raw)
            pm, pg = loss_map.torque_limits_nm(speed_raw / 4, vdc_raw / 100)
            over = max(over, m / 100 - float(pm), g / 100 - float(pg))
    assert over <= 0.0


def test_cell_lookup_costs_less_energy_than_interpolating_gamma(manhattan_runs, loss_map):
    run = manhattan_runs[("vdclink", "paper")]
    cell = table_cost.measure(run, loss_map, CALIBRATION.fmt, "cell")
    interpolated = table_cost.measure(run, loss_map, CALIBRATION.fmt, "trilinear")
    assert 0.0 <= cell.extra_energy_j < interpolated.extra_energy_j
    assert cell.extra_pct < 0.05


def test_unknown_lookup_is_refused(manhattan_runs, loss_map):
    with pytest.raises(ValueError, match="unknown lookup"):
        table_cost.measure(manhattan_runs[("vdclink", "paper")], loss_map, CALIBRATION.fmt, "cubic")


def _is_optimal(loss_map, speed_raw: int, vdc_v: float, demand_raw: int, gamma_raw: int) -> bool:
    """The table's gamma against the plant's optimiser (Eq. 24) at raw wire inputs: speed 0.25 rpm, wheel demand
    0.25 Nm (the DBC's scales) taken to the four shafts through the gear, gamma in the wire's 1/200. Where the
    optimiser picks another gamma, the table's must cost the same loss (a tie, within 1e-9: the loss is flat
    over gamma at low speed and a last-bit change of the demand moves the argmin)."""
    from plant.params import DEFAULT
    from plant.split import optimal_gamma, split_loss_w

    dl = DEFAULT.driveline
    shaft_nm = demand_raw * 0.25 / (dl.gear_ratio * dl.gear_efficiency)
    sl, paper = loss_map.at(speed_raw * 0.25, vdc_v), CALIBRATION.idle_loss == "paper"
    best, _ = optimal_gamma(sl, shaft_nm, 2, paper)
    if round(best * 200) == gamma_raw:
        return True
    loss_w = split_loss_w(sl, shaft_nm, gamma_raw / 200, 2, paper)
    return loss_w <= split_loss_w(sl, shaft_nm, best, 2, paper) * (1 + 1e-9)


def _cell_centres(vdc_cells: int):
    """Every cell's centre as raw wire values (speed, V_dc, demand)."""
    f = CALIBRATION.fmt
    for i, j, k in itertools.product(range(f.speed_cells), range(vdc_cells), range(f.demand_cells)):
        yield (
            (i << f.speed_shift) + (1 << (f.speed_shift - 1)),
            f.vdc_origin_raw + (j << f.vdc_shift) + (1 << (f.vdc_shift - 1)),
            (k << f.demand_shift) + (1 << (f.demand_shift - 1)),
        )


def test_every_vdclink_cell_holds_the_optimisers_gamma_at_its_centre(loss_map):
    from firmware_model.config import VDCLINK

    for speed_raw, vdc_raw, demand_raw in _cell_centres(CALIBRATION.fmt.vdc_cells):
        got = lookup.gamma_raw(CALIBRATION, VDCLINK, speed_raw, vdc_raw, demand_raw)
        assert _is_optimal(loss_map, speed_raw, vdc_raw / 100, demand_raw, got), (speed_raw, vdc_raw, demand_raw)


def test_every_vnorm_cell_holds_the_optimisers_gamma_at_90_v_whatever_the_link(loss_map):
    from firmware_model.config import VNORM

    for speed_raw, vdc_raw, demand_raw in _cell_centres(2):  # two V_dc cells: the link must not matter
        got = lookup.gamma_raw(CALIBRATION, VNORM, speed_raw, vdc_raw, demand_raw)
        assert _is_optimal(loss_map, speed_raw, 90.0, demand_raw, got), (speed_raw, vdc_raw, demand_raw)  # V_norm


def test_a_lookup_above_the_top_of_the_gamma_table_reads_its_last_cell():
    """Held at the last cell, not the one below it: a calibration whose every cell holds its own index (mod 101),
    asked one cell and far beyond the top of each axis."""
    from firmware_model import lookup
    from firmware_model.calibration import CALIBRATION
    from firmware_model.config import VDCLINK, VNORM

    f = CALIBRATION.fmt
    n_vdclink = f.speed_cells * f.vdc_cells * f.demand_cells
    marked = CALIBRATION._replace(
        gamma_vdclink=bytes(i % 101 for i in range(n_vdclink)),
        gamma_vnorm=bytes(i % 101 for i in range(f.speed_cells * f.demand_cells)),
    )
    top_speed, top_demand = f.speed_cells << f.speed_shift, f.demand_cells << f.demand_shift
    top_vdc = f.vdc_origin_raw + (f.vdc_cells << f.vdc_shift)
    for beyond in (0, 1, 1 << 12):
        i, j, k = f.speed_cells - 1, f.vdc_cells - 1, f.demand_cells - 1
        got = lookup.gamma_raw(marked, VDCLINK, top_speed + beyond, top_vdc + beyond, top_demand + beyond)
        assert got == ((i * f.vdc_cells + j) * f.demand_cells + k) % 101
        assert (
            lookup.gamma_raw(marked, VNORM, top_speed + beyond, 0, top_demand + beyond)
            == (i * f.demand_cells + k) % 101
        )
