"""Hypothesis strategies for the VCU's raw inputs (in the DBC's ranges, or anything int32)."""

from __future__ import annotations

import random

from hypothesis import strategies as st

from firmware_model.config import N_RX
from firmware_model.io import INVERTER_SOURCES, SOURCES, Inputs


def normal_driving(demand: st.SearchStrategy[int], speed: st.SearchStrategy[int]) -> st.SearchStrategy[Inputs]:
    """Every message fresh and healthy, the driver in DRIVE: only demand, speed, V_dc and limits vary."""

    @st.composite
    def build(draw) -> Inputs:
        s = draw(speed)
        return Inputs(
            drv_torque=draw(demand),
            drv_mode=1,
            drv_ready=1,
            bms_voltage=draw(st.integers(6600, 11600)),
            bms_soc=2000,
            lim_discharge_power=draw(st.integers(0, 20000)),
            lim_charge_power=draw(st.integers(0, 20000)),
            inv_state=[2] * 4,
            inv_speed=[s] * 4,
            rx_fresh=(1 << N_RX) - 1,
        )

    return build()


def _value(rng: random.Random, lo: int, hi: int, wild: bool) -> int:
    pick = rng.random()
    if wild and pick < 0.02:
        return rng.choice([-(1 << 31), (1 << 31) - 1, lo - 1, hi + 1, rng.randint(-(1 << 31), (1 << 31) - 1)])
    if pick < 0.15:
        return rng.choice([lo, hi, 0 if lo <= 0 <= hi else lo])
    return rng.randint(lo, hi)


def random_sequence(seed: int, length: int, wild: bool = True) -> list[Inputs]:
    """A reproducible input sequence: mostly in range, edges often, and (wild) some values outside."""
    rng = random.Random(seed)
    out = []
    for _ in range(length):
        inp = Inputs()
        for group in SOURCES:
            for name, (lo, hi) in group:
                setattr(inp, name, _value(rng, lo, hi, wild))
        for name, (lo, hi) in INVERTER_SOURCES:
            setattr(inp, name, [_value(rng, lo, hi, wild) for _ in range(4)])
        inp.rx_fresh = (1 << N_RX) - 1 if rng.random() < 0.5 else rng.randint(0, (1 << N_RX) - 1)
        inp.rx_errors = rng.randint(0, 3)
        out.append(inp)
    return out


SEQUENCES = st.builds(random_sequence, st.integers(0, (1 << 32) - 1), st.integers(1, 40))
