"""The C VCU against the Python model: bit for bit, under the sanitizers, and on the target."""

from __future__ import annotations

import shutil
import struct
import subprocess
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_model.calibration import CALIBRATION
from firmware_model.io import Inputs
from firmware_model.vcu import Vcu
from hil.ecu import target_check
from hil.ecu.host_c import CVcu, write_sources
from plant.gamma_tables import flash_bytes
from tests.sanitize import build_sanitized
from tests.vcu_inputs import (
    SEEDED_SEQUENCES,
    SEQUENCES,
    normal_driving,
    plausible_current,
    random_sequence,
    wire_sequence,
)


def _same_outputs(vcu_c, sequence, strategy: int) -> None:
    python, c = Vcu(CALIBRATION, strategy), CVcu(vcu_c, strategy)
    for inp in sequence:
        assert c.step(inp) == python.step(inp)


@settings(max_examples=200, deadline=None)
@given(SEQUENCES, st.sampled_from([0, 1, 2]))
def test_c_and_python_vcu_give_the_same_outputs_on_any_drawn_input_sequence(vcu_c, sequence, strategy):
    _same_outputs(vcu_c, sequence, strategy)


@settings(max_examples=1000, deadline=None)
@given(SEEDED_SEQUENCES, st.sampled_from([0, 1, 2]))
def test_c_and_python_vcu_give_the_same_outputs_on_seeded_input_sequences(vcu_c, sequence, strategy):
    _same_outputs(vcu_c, sequence, strategy)


def test_c_and_python_vcu_agree_on_the_whole_manhattan_input_trace(vcu_c, manhattan_fixed_runs):
    _, recorders = manhattan_fixed_runs
    steps = recorders["vdclink"].steps
    assert len(steps) >= 108_000
    c = CVcu(vcu_c, 2)
    mismatches = [k for k, (inp, out) in enumerate(steps) if c.step(inp) != out]
    assert mismatches == []


@pytest.fixture(scope="module")
def sanitized_driver(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("vcu_asan")
    return build_sanitized("vcu_driver", out, write_sources(out, CALIBRATION))


def test_c_vcu_has_no_undefined_behaviour_or_memory_error_under_the_sanitizers(sanitized_driver, manhattan_fixed_runs):
    """UBSan + ASan on 600 random sequences (edges and out-of-range values), 8 x 1000 steps of seeded frame mixes
    through the mailbox (tests.vcu_inputs.WireTraffic, as the stateful test drives) and the Manhattan trace."""
    _, recorders = manhattan_fixed_runs
    n_in = len(Inputs().flat())
    records, expected = [], []
    sequences = [(s % 3, random_sequence(s, 40)) for s in range(600)]
    sequences += [(s % 3, wire_sequence(s, 1000)) for s in range(8)]
    sequences.append((2, [inp for inp, _ in recorders["vdclink"].steps]))
    for strategy, seq in sequences:
        records.append(struct.pack("<2i", -1, strategy))
        python = Vcu(CALIBRATION, strategy)
        for inp in seq:
            records.append(struct.pack(f"<i{n_in}i", 0, *inp.flat()))
            expected.append(python.step(inp).as_tuple())
    proc = subprocess.run([str(sanitized_driver)], input=b"".join(records), capture_output=True, check=False)
    assert proc.returncode == 0, proc.stderr.decode()[-2000:]
    n_out = len(expected[0])
    got = list(struct.iter_unpack(f"<{n_out}i", proc.stdout))
    assert len(got) == len(expected)
    assert got == expected


needs_arm = pytest.mark.skipif(
    shutil.which("arm-none-eabi-gcc") is None, reason="arm-none-eabi-gcc not installed (apt install gcc-arm-none-eabi)"
)
needs_cppcheck = pytest.mark.skipif(
    shutil.which("cppcheck") is None, reason="cppcheck not installed (apt install cppcheck)"
)


@needs_arm
def test_controller_cross_compiles_for_cortex_m4_with_no_ram_and_the_tables_in_flash(tmp_path):
    sizes = {s.name: s for s in target_check.arm_sizes(write_sources(tmp_path, CALIBRATION))}
    assert sizes["vcu.c"].text > 0 and sizes["vcu.c"].data == 0 and sizes["vcu.c"].bss == 0
    table_bytes = sum(flash_bytes(CALIBRATION).values())
    assert sizes["gamma_tables.c"].text == table_bytes  # const tables: flash only
    assert sizes["gamma_tables.c"].data == 0


@needs_cppcheck
def test_misra_check_reports_a_violation_by_rule(tmp_path):
    bad = tmp_path / "bad.c"
    bad.write_text("int f(int x)\n{\n    if (x) return 1;\n    return 0;\n}\n")
    findings = target_check.misra_findings([bad])
    assert findings and all(k.startswith("misra-c2012-") for k in findings)


def test_the_c_state_fits_the_buffer_python_gives_it(tmp_path):
    from hil.ecu.host_c import STATE_BYTES

    out = tmp_path / "src"
    write_sources(out, CALIBRATION)
    probe = tmp_path / "size.c"
    probe.write_text(
        '#include <stdio.h>\n#include "vcu.h"\nint main(void) { printf("%zu", sizeof(vcu_state_t)); return 0; }\n'
    )
    exe = tmp_path / "size"
    subprocess.run(["gcc", f"-I{out}", "-o", str(exe), str(probe)], check=True, capture_output=True)
    size = int(subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout)
    assert 0 < size <= STATE_BYTES


@pytest.mark.parametrize(
    ("change", "names"),
    [
        ({"drive_to_shaft_q14": 70_000}, "GT_DRIVE_TO_SHAFT_Q14"),  # 32000 x 70000 > 2^31
        ({"generating_power_k": 20_000}, "GT_GENERATING_POWER_K"),
        ({"motoring_limit": (30_000,) * 360}, "a torque limit"),  # 4 x 30000^2 > 2^31
    ],
)
def test_a_calibration_whose_products_would_overflow_int32_does_not_compile(tmp_path, change, names):
    """The C's #error stops the build, and the Python twin of its rules (`firmware_model.headroom`, what a
    vehicle's calibration and a calibration file are refused by) names the same product."""
    from dbc.cbuild import BuildError
    from firmware_model.headroom import headroom_errors
    from hil.ecu.host_c import build_library

    grown = CALIBRATION._replace(**change)
    with pytest.raises(BuildError, match=f"headroom: .*{names}"):
        build_library(tmp_path, grown)
    assert headroom_errors(CALIBRATION) == []
    assert any(names.removeprefix("GT_").lower() in e for e in headroom_errors(grown))


@settings(max_examples=300, deadline=None)
@given(
    normal_driving(st.integers(-32000, 32000), st.integers(0, 18000)), st.sampled_from([0, 1, 2]),
    st.sampled_from([0, 1]),
)  # fmt: skip
def test_c_and_python_vcu_agree_in_normal_driving_up_to_every_limit(vcu_c, inp, strategy, drv_mode):
    """Into NORMAL, then any demand, speed, V_dc and power limits (at 0 the BMS gives nothing), in DRIVE or
    NEUTRAL: the allocation's limits and power caps, which the random sequences seldom reach in NORMAL."""
    inp.drv_mode = drv_mode
    python, c = Vcu(CALIBRATION, strategy), CVcu(vcu_c, strategy)
    for _ in range(25):
        assert c.step(inp) == python.step(inp)


@pytest.mark.parametrize(
    ("speed", "demand", "strategy", "power", "inverters", "mode"),
    [
        (4000, 17600, 1, 20000, [2] * 4, 0),  # 1000 rpm, 4400 Nm: vnorm's gamma puts the rear above its limit
        (1, -32000, 2, 20000, [2] * 4, 0),  # 0.25 rpm, full braking: the front at the generating limit
        (4300, -32000, 2, 20000, [2] * 4, 0),  # 1075 rpm, full braking: the rear at it too
        (4000, 1, 2, 0, [2] * 4, 0),  # a demand below one shaft count while the BMS gives nothing
        (4000, 17600, 2, 20000, [2, 2, 2, 3], 1),  # an inverter faulted: DEGRADED's uniform split
    ],
)  # fmt: skip
def test_c_and_python_vcu_agree_at_the_allocations_edges(vcu_c, speed, demand, strategy, power, inverters, mode):
    """The pack at 0 % SOC and 700 A: V_dc 66 V, plausible, so the limits are the lowest of the map."""
    inp = Inputs(
        drv_torque=demand, drv_mode=1, drv_ready=1, bms_voltage=6600, bms_current=7000, bms_soc=0,
        lim_discharge_power=power, lim_charge_power=20000, inv_state=inverters, inv_speed=[speed] * 4,
        rx_fresh=(1 << 7) - 1,
    )  # fmt: skip
    python, c = Vcu(CALIBRATION, strategy), CVcu(vcu_c, strategy)
    for _ in range(25):
        out = python.step(inp)
        assert c.step(inp) == out
    assert out.vcu_mode == mode and out.vdc_used == 6600


def _healthy_at(speed_raw: int, vdc_raw: int, demand_raw: int, power_raw: int = 20000) -> Inputs:
    """Every message fresh and in range, the BMS's voltage plausible for its SOC and current (Eq. 25)."""
    from firmware_model import lookup

    soc = min(range(0, 10001, 25), key=lambda s: abs(lookup.ocv_raw(CALIBRATION, s) - vdc_raw))
    current = plausible_current(vdc_raw, soc)
    return Inputs(
        drv_torque=demand_raw, drv_mode=1, drv_ready=1, bms_voltage=vdc_raw, bms_current=current, bms_soc=soc,
        lim_discharge_power=power_raw, lim_charge_power=power_raw, inv_state=[2] * 4, inv_speed=[speed_raw] * 4,
        rx_fresh=(1 << 7) - 1,
    )  # fmt: skip


def _same_steps(vcu_c, strategy: int, inputs: list[Inputs]) -> list:
    python, c = Vcu(CALIBRATION, strategy), CVcu(vcu_c, strategy)
    for _ in range(25):  # into NORMAL
        python.step(inputs[0]), c.step(inputs[0])
    outs = []
    for inp in inputs:
        out = python.step(inp)
        assert c.step(inp) == out, inp
        outs.append(out)
    assert {o.vcu_mode for o in outs} == {0}
    return outs


@pytest.mark.parametrize(("strategy", "vdc_cells"), [(1, 2), (2, CALIBRATION.fmt.vdc_cells)])
def test_c_and_python_vcu_report_the_same_gamma_in_every_table_cell(vcu_c, strategy, vdc_cells):
    """A step at the centre of the gamma cells in NORMAL (every speed and V_dc cell, every other demand cell): the
    reported gamma is the split of that step's targets, so a C lookup that reads another cell differs at once."""
    f = CALIBRATION.fmt
    cells = [
        ((i << f.speed_shift) + 256, f.vdc_origin_raw + (j << f.vdc_shift) + 256, (k << f.demand_shift) + 256)
        for i in range(f.speed_cells - 1) for j in range(vdc_cells) for k in range(1, f.demand_cells, 2)
    ]  # fmt: skip
    _same_steps(vcu_c, strategy, [_healthy_at(s, v, d, 20000) for s, v, d in cells])


def test_c_and_python_vcu_settle_at_the_same_torque_limits_over_the_whole_map(vcu_c):
    """Full demand and a large power limit at the nodes and mid-cells of the limit tables in speed and V_dc: the
    setpoints settle on the interpolated motoring limit (and the generating one when braking)."""
    f = CALIBRATION.fmt
    points = [
        (s, v)
        for s in range(64, (f.speed_cells << f.speed_shift), 1 << (f.speed_shift - 1))
        for v in range(f.vdc_origin_raw, f.vdc_origin_raw + (f.vdc_cells << f.vdc_shift), 1 << (f.vdc_shift - 1))
    ]
    for demand in (32000, -32000):
        steps = [_healthy_at(s, v, demand) for s, v in points for _ in range(3)]  # three steps each: settled
        _same_steps(vcu_c, 2, steps)


@pytest.mark.parametrize("fill", [0x55, 0xFF], ids=["0x55", "0xff"])
def test_vcu_init_sets_the_whole_state_whatever_the_memory_held(vcu_c, fill):
    """A state on the stack holds anything before vcu_init: after it, the steps equal those of a state that
    was zero (a setpoint left unset would ramp from garbage)."""
    import ctypes

    from tests.vcu_inputs import HEALTHY

    dirty, clean = CVcu(vcu_c, 2), CVcu(vcu_c, 2)
    ctypes.memset(dirty._state, fill, len(dirty._state))
    assert dirty.lib.vcu_init(dirty._state, ctypes.c_int32(2))
    for _ in range(30):
        assert dirty.step(HEALTHY) == clean.step(HEALTHY)
