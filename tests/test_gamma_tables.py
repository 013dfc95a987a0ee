"""The calibration builder: committed tables up to date, limits safe to interpolate, lookup cost."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from firmware_model import lookup
from firmware_model.calibration import CALIBRATION
from firmware_model.render import python_module
from plant import gamma_tables, table_cost

ROOT = Path(__file__).resolve().parents[1]


def test_committed_calibration_is_up_to_date_with_the_plant(loss_map):
    committed = (ROOT / "firmware_model" / "calibration.py").read_text()
    assert committed == python_module(gamma_tables.build(loss_map)), (
        "run: python -m plant.gamma_tables firmware_model/calibration.py"
    )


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
