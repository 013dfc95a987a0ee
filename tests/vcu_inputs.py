"""The VCU's raw inputs for tests: hypothesis strategies (in the DBC's ranges, or anything int32), seeded
random sequences, and seeded frame mixes through the mailbox."""

from __future__ import annotations

import copy
import random

import can
from hypothesis import strategies as st

from firmware_model import lookup
from firmware_model.calibration import CALIBRATION
from firmware_model.config import N_RX
from firmware_model.io import INVERTER_SOURCES, SOURCES, Inputs
from firmware_model.rx_map import Mailbox
from firmware_model.secoc_port import SECURED_IDS, SecocPort
from firmware_model.wire_codec import CODECS
from firmware_model.wire_layout import BMS_LIMITS, BMS_STATUS, DRIVER_DEMAND, INV_FL_STATUS, MESSAGES
from hil.bench.clock import TICK
from hil.bench.frames import Transmitter
from hil.bench.plant_port import PLANT_SENDERS

# Every message fresh, the driver in DRIVE asking 2000 Nm at the wheels, 82 V at 20 % SOC, 1000 rpm: NORMAL.
# The pack gives the auxiliary load's 4.9 A (400 W at 82 V), the inverters nothing yet.
HEALTHY = Inputs(
    drv_torque=8000,
    drv_mode=1,
    drv_ready=1,
    bms_voltage=8200,
    bms_current=49,
    bms_soc=2000,
    lim_discharge_power=5900,
    lim_charge_power=4300,
    inv_state=[2] * 4,
    inv_speed=[4000] * 4,
    rx_fresh=(1 << N_RX) - 1,
)


def plausible_current(vdc_raw: int, soc_raw: int) -> int:
    """The BMS current (0.1 A) that makes this V_dc the pack's terminal voltage at this SOC: OCV(SOC) - R I."""
    return (lookup.ocv_raw(CALIBRATION, soc_raw) - vdc_raw) * (1 << 16) // CALIBRATION.ir_drop_q16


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
            bms_voltage=vdc + draw(st.integers(-CALIBRATION.vdc_plausibility_raw, CALIBRATION.vdc_plausibility_raw)),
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


INT32_EXTREMES = (-(1 << 31), (1 << 31) - 1)


def _field(lo: int, hi: int, wild: bool) -> st.SearchStrategy[int]:
    """A raw field: anywhere in range, at its edges, and (wild) just outside or at int32's extremes."""
    edges = st.sampled_from([lo, hi, 0] if lo <= 0 <= hi else [lo, hi])
    choices = [st.integers(lo, hi), edges]
    if wild:
        choices.append(st.sampled_from([lo - 1, hi + 1, *INT32_EXTREMES]))
    return st.one_of(*choices)


@st.composite
def drawn_inputs(draw, wild: bool = True) -> Inputs:
    """One step's inputs drawn field by field, so that a failure shrinks to the field and value that matter."""
    inp = Inputs()
    for group in SOURCES:
        for name, (lo, hi) in group:
            setattr(inp, name, draw(_field(lo, hi, wild)))
    for name, (lo, hi) in INVERTER_SOURCES:
        setattr(inp, name, [draw(_field(lo, hi, wild)) for _ in range(4)])
    inp.rx_fresh = draw(st.one_of(st.just((1 << N_RX) - 1), st.integers(0, (1 << N_RX) - 1)))
    inp.rx_errors = draw(st.integers(0, 3))
    return inp


# Input sequences hypothesis can search and shrink; the seeded ones (`random_sequence`) are an extra source.
SEQUENCES = st.lists(drawn_inputs(), min_size=1, max_size=12)
SEEDED_SEQUENCES = st.builds(random_sequence, st.integers(0, (1 << 32) - 1), st.integers(1, 40))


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

    def frames(self, rng: random.Random) -> list[tuple[int, bytes]]:
        """One step's frames: up to 10 on the plant's IDs, as `step` files them."""
        out = []
        for _ in range(rng.randrange(11)):
            fid = rng.choice(PLANT_IDS)
            out.append((fid, self._bytes(fid, rng)))
        return out

    def step(self, seed: int) -> Inputs:
        """The inputs of one step (a copy), the frames drawn from `seed`."""
        for fid, data in self.frames(random.Random(seed)):
            self.mailbox.frame(fid, data)
        inp = copy.deepcopy(self.mailbox.take())
        self.mailbox.clear()
        return inp


def wire_sequence(seed: int, steps: int) -> list[Inputs]:
    traffic, rng = WireTraffic(), random.Random(seed)
    return [traffic.step(rng.randrange(1 << 16)) for _ in range(steps)]


TICK_ID = MESSAGES[2032].frame_id
OTHER_IDS = sorted(set(MESSAGES) - set(PLANT_IDS) - {TICK_ID})  # the VCU's own messages and HIL_TICK_ACK


def _message(fid: int, data: bytes, extended: bool = False) -> can.Message:
    return can.Message(arbitration_id=fid, data=data, is_extended_id=extended, is_fd=len(data) > 8)


def _beyond_range(rng: random.Random, traffic: WireTraffic) -> tuple[int, bytes]:
    """A well-formed frame (CRC, next counter) with one payload signal just outside its DBC range."""
    fid = rng.choice(PLANT_IDS)
    layout = MESSAGES[fid]
    payload = [rng.randint(s.raw_min, s.raw_max) for s in layout.signals[2:]]
    narrow = [i for i, s in enumerate(layout.signals[2:]) if s.raw_max < (1 << s.length) - 1 and not s.signed]
    i = rng.choice(narrow)
    payload[i] = layout.signals[2 + i].raw_max + 1
    counter = traffic.counters[fid]
    traffic.counters[fid] = (counter + 1) % 15
    return fid, bytes(CODECS[fid].pack(counter, *payload))


def frame_steps(seed: int, steps: int) -> list[list[can.Message]]:
    """Seeded bus traffic for a whole VCU node, step by step: `WireTraffic`'s mixes, now and then a frame the
    node should not act on (an unknown or 29-bit ID, the VCU's own messages, a CAN FD payload), then HIL_TICK(k),
    mostly well formed, sometimes damaged, repeated or missing.  The first step's tick is START."""
    rng, traffic = random.Random(seed), WireTraffic()
    tick_counter, out = 0, []
    for k in range(steps):
        frames = [_message(fid, data) for fid, data in traffic.frames(rng)]
        if rng.random() < 0.2:
            fid = rng.choice([*OTHER_IDS, 0x7FF, 0x000, 0x123])
            frames.insert(rng.randrange(len(frames) + 1), _message(fid, rng.randbytes(rng.choice((0, 4, 8)))))
        if rng.random() < 0.05:
            frames.append(_message(rng.choice(PLANT_IDS), rng.randbytes(8), extended=True))
        if rng.random() < 0.02:
            frames.append(_message(rng.choice(PLANT_IDS), rng.randbytes(12)))
        if rng.random() < 0.05:
            frames.append(_message(*_beyond_range(rng, traffic)))
        how = "ok" if k == 0 else rng.choice("o" * 16 + "bsm")
        if how != "m":
            tick = bytearray(CODECS[TICK_ID].pack(tick_counter, 0xFFFFFFFE if k == 0 else k))
            if how == "b":
                tick[rng.randrange(len(tick))] ^= 1 << rng.randrange(8)
            if how != "s":
                tick_counter = (tick_counter + 1) % 15
            frames.append(_message(TICK_ID, bytes(tick)))
        out.append(frames)
    return out


TEST_KEYS = {sender: bytes([i]) * 16 for i, sender in enumerate(("VCU", *PLANT_SENDERS), start=1)}


def secured_steps(steps: list[list[can.Message]], keys: dict[str, bytes] | None, seed: int) -> list[list]:
    """`frame_steps`' traffic on the CAN FD bus: the plant's secured frames protected by its senders (`keys`;
    None: no SecOC), now and then a bit flipped in the 20 bytes, a replay of the message's last frame, its
    classical frame, a frame whose freshness value jumps ahead, or one made with another key."""
    rng = random.Random(seed)
    port, wrong = SecocPort(keys, PLANT_SENDERS), SecocPort({s: bytes(16) for s in TEST_KEYS}, PLANT_SENDERS)
    last: dict[int, bytes] = {}
    out = []
    for frames in steps:
        secured = []
        for msg in frames:
            fid = msg.arbitration_id
            if fid not in SECURED_IDS or msg.is_extended_id or msg.is_fd:
                secured.append(msg)
                continue
            how = rng.random()
            if how < 0.02:  # classical, where an FD frame belongs
                secured.append(msg)
                continue
            if how < 0.03 and fid in port.senders:
                port.senders[fid].freshness += rng.choice((40, 5000, 40000))
            data = bytearray((wrong if how > 0.99 else port).protect(fid, bytes(msg.data)))
            if 0.03 <= how < 0.06:
                data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
            elif 0.06 <= how < 0.08 and fid in last:
                data = bytearray(last[fid])
            last[fid] = bytes(data)
            secured.append(can.Message(arbitration_id=fid, data=bytes(data), is_extended_id=False, is_fd=True,
                                       bitrate_switch=True))  # fmt: skip
        out.append(secured)
    return out


class PlantFrames:
    """The frames a step's `Inputs` came from, as the plant's nodes send them: each fresh message packed from the
    inputs' raw values with its own alive counter, then HIL_TICK."""

    def __init__(self) -> None:
        self.driver, self.bms = Transmitter(DRIVER_DEMAND), Transmitter(BMS_STATUS)
        self.limits = Transmitter(BMS_LIMITS)
        self.inverters = [Transmitter(INV_FL_STATUS._replace(frame_id=INV_FL_STATUS.frame_id + w)) for w in range(4)]
        self.tick = Transmitter(TICK)

    def step(self, k: int, inp: Inputs) -> list:
        fresh, frames = inp.rx_fresh, []
        if fresh & 1:
            frames.append(self.driver.frame([inp.drv_mode, inp.drv_ready, inp.drv_torque, inp.drv_brake]))
        if fresh & 2:
            bits = [inp.bms_faults >> i & 1 for i in range(4)]
            frames.append(self.bms.frame([*bits, inp.bms_voltage, inp.bms_current, inp.bms_soc]))
        if fresh & 4:
            frames.append(self.limits.frame([inp.lim_discharge_power, inp.lim_charge_power,
                                             inp.lim_discharge_current, inp.lim_charge_current]))  # fmt: skip
        for w, tx in enumerate(self.inverters):
            if fresh & 1 << (3 + w):
                frames.append(tx.frame([inp.inv_state[w], inp.inv_derate[w], inp.inv_speed[w], inp.inv_torque[w],
                                        inp.inv_current[w]]))  # fmt: skip
        return [*frames, self.tick.frame([k])]


def lockstep_frames(logic, steps: list[list]) -> list[list[can.Message]]:
    """The node's answers as frames, tick by tick, after HIL_TICK(START)."""
    answers = []
    for frames in steps:
        out = []
        for msg in frames:
            tick = logic.receive(msg)
            if tick >= 0:
                out += logic.on_tick(tick)
        answers.append(out)
    return answers


def lockstep(logic, steps: list[list]) -> list[list[tuple[int, bytes]]]:
    """The node's answers, tick by tick, after HIL_TICK(START): (ID, bytes) of each frame."""
    return [[(f.arbitration_id, bytes(f.data)) for f in out] for out in lockstep_frames(logic, steps)]


def in_normal(make, strategy: int):
    """A VCU from `make(strategy)` stepped on HEALTHY into NORMAL (20 healthy steps in a row, and a margin)."""
    from firmware_model.config import NORMAL, RECOVERY_TICKS

    vcu = make(strategy)
    for _ in range(RECOVERY_TICKS + 5):
        out = vcu.step(HEALTHY)
    assert out.vcu_mode == NORMAL
    return vcu
