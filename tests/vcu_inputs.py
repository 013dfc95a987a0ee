"""The VCU's raw inputs for tests: hypothesis strategies (in the DBC's ranges, or anything int32), seeded
random sequences, and seeded frame mixes through the mailbox."""

from __future__ import annotations

import copy
import random

from hypothesis import strategies as st

from firmware_model import lookup
from firmware_model.calibration import CALIBRATION
from firmware_model.config import N_RX, VDC_PLAUSIBILITY_RAW
from firmware_model.io import INVERTER_SOURCES, SOURCES, Inputs
from firmware_model.rx_map import Mailbox
from firmware_model.wire_codec import CODECS
from firmware_model.wire_layout import MESSAGES


def normal_driving(demand: st.SearchStrategy[int], speed: st.SearchStrategy[int]) -> st.SearchStrategy[Inputs]:
    """Every message fresh and healthy, the driver in DRIVE: only demand, speed, V_dc and limits vary."""

    @st.composite
    def build(draw) -> Inputs:
        s = draw(speed)
        soc, current = draw(st.integers(0, 10000)), draw(st.integers(-3000, 3000))  # any SOC, +-300 A
        # a healthy BMS: its voltage within the plausibility band of OCV(SOC) - R I
        vdc = lookup.expected_vdc_raw(CALIBRATION, current, soc)
        return Inputs(
            drv_torque=draw(demand),
            drv_mode=1,
            drv_ready=1,
            bms_voltage=vdc + draw(st.integers(-VDC_PLAUSIBILITY_RAW, VDC_PLAUSIBILITY_RAW)),
            bms_current=current,
            bms_soc=soc,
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


PLANT_IDS = sorted(fid for fid, m in MESSAGES.items() if m.sender in ("DRIVER", "BMS") or m.sender.startswith("INV"))
HOW = "ok" * 6 + "bdsr"  # o/k well formed, b a flipped bit, d a wrong length, s a frozen counter, r noise


class WireTraffic:
    """Seeded mixes of the plant's frames, through the firmware's mailbox: a step's `Inputs` as the wire makes them.

    Per step up to 10 frames on the plant's IDs, each with any in-range payload, mostly
    well formed, else a flipped bit, a wrong length, a frozen counter or random bytes.
    """

    def __init__(self) -> None:
        self.counters = dict.fromkeys(PLANT_IDS, 0)
        self.mailbox = Mailbox()

    def _bytes(self, fid: int, rng: random.Random) -> bytes:
        layout = MESSAGES[fid]
        payload = [rng.randint(s.raw_min, s.raw_max) for s in layout.signals[2:]]
        how, counter = rng.choice(HOW), self.counters[fid]
        if how != "s":
            self.counters[fid] = (counter + 1) % 15
        data = bytearray(CODECS[fid].pack(counter, *payload))
        if how == "b":
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        elif how == "d":
            data = data[: rng.randrange(len(data))] if rng.random() < 0.5 else data + bytes(1)
        elif how == "r":
            data = bytearray(rng.randbytes(layout.dlc))
        return bytes(data)

    def step(self, seed: int) -> Inputs:
        """The inputs of one step (a copy), the frames drawn from `seed`."""
        rng = random.Random(seed)
        for _ in range(rng.randrange(11)):
            fid = rng.choice(PLANT_IDS)
            self.mailbox.frame(fid, self._bytes(fid, rng))
        inp = copy.deepcopy(self.mailbox.take())
        self.mailbox.clear()
        return inp


def wire_sequence(seed: int, steps: int) -> list[Inputs]:
    traffic, rng = WireTraffic(), random.Random(seed)
    return [traffic.step(rng.randrange(1 << 16)) for _ in range(steps)]
