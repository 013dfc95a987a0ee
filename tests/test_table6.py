"""Regression of the project's Table 6 figures: they move only when the physics or the controller changes.

Provenance: the offline float loop at SOC 20 % over the shipped Manhattan Bus Cycle (`shuttle-hil sim --strategy
all --controller float --soc0 0.20`, and `--idle-loss physical`), and the fixed-point firmware over the same loop
(`--controller fixed`, the figures `shuttle-hil compare` prints over the HIL), measured at commit be5be4f
(unchanged since the SOC-window change of session 4) and written in the README. A change that moves any of them
by more than 0.05 % (or a benefit by more than 0.05 points) must say why in the README and update this table.
The paper's own Table 6 (+5.3 %, +6.0 %) is not the reference here: the README explains the gap.
"""

from __future__ import annotations

import pytest

ENERGY_KJ = {  # (strategy, idle-loss convention): battery-terminal energy
    ("uniform", "paper"): 3452.40,
    ("vnorm", "paper"): 3281.23,
    ("vdclink", "paper"): 3279.55,
    ("vnorm", "physical"): 3452.40,
    ("vdclink", "physical"): 3452.40,
}
BENEFIT_PCT = {("vnorm", "paper"): 5.217, ("vdclink", "paper"): 5.270, ("vnorm", "physical"): 0.0,
               ("vdclink", "physical"): 0.0}  # fmt: skip
FIXED_ENERGY_KJ = {"uniform": 3453.0, "vnorm": 3282.4, "vdclink": 3280.9}  # the firmware model, paper convention


@pytest.mark.parametrize("key", ENERGY_KJ, ids="-".join)
def test_the_float_loops_energies_are_the_recorded_table6_figures(manhattan_runs, key):
    assert manhattan_runs[key].energy_kj == pytest.approx(ENERGY_KJ[key], rel=5e-4)


@pytest.mark.parametrize("key", BENEFIT_PCT, ids="-".join)
def test_the_benefits_over_uniform_are_the_recorded_figures(manhattan_runs, key):
    uniform = manhattan_runs[("uniform", "paper")].km_per_kwh
    benefit = (manhattan_runs[key].km_per_kwh / uniform - 1.0) * 100.0
    assert benefit == pytest.approx(BENEFIT_PCT[key], abs=0.05)


@pytest.mark.parametrize("strategy", FIXED_ENERGY_KJ)
def test_the_firmware_models_energies_are_the_recorded_figures(manhattan_fixed_runs, strategy):
    runs, _ = manhattan_fixed_runs
    assert runs[strategy].energy_kj == pytest.approx(FIXED_ENERGY_KJ[strategy], rel=5e-4)
