"""The VCU's 10 ms task: validate, time out, choose the mode, allocate, shape, report.

Integer only, statement for statement the C of `c/vcu.c` (held bit-exact by
tests).  Per step:

1. Each input message with a fresh frame is range-checked against the DBC; a
   valid one is copied to the VCU's own store and its age reset; ages count
   steps and a message is stale above its `timeout_ticks`.  Until every
   message has been seen the inputs are stale (the VCU starts in SAFE).
   A frame of an inverter the vehicle does not have (FR, RR with one motor
   per axle, `calib.has_motor`) is not filed: that inverter is never stale,
   never bad, its command always 0 Nm.
2. The wheel speeds are checked against their median.
3. Mode: SAFE on a stale driver demand, a battery fault or two bad inverters;
   DEGRADED on a stale BMS message, one bad inverter or implausible speeds;
   NORMAL otherwise.  A worse mode is taken at once, a better one after
   `recovery_ticks` steps in a row that ask for it.
4. Allocation (`allocation`): the strategy's gamma from the tables (uniform in
   DEGRADED, with the limits derated), each motor's limit at the V_dc used,
   the battery's power limits; braking by the ideal distribution.  SAFE and a
   driver not in DRIVE ask for zero.
5. Each setpoint moves at most the calibration's `rate_per_tick` (`safe_ramp_per_tick` in SAFE)
   towards its target and is then clamped to the motor's limits.

The timeouts, recovery, brake override, speed tolerance and derate are `config`'s
design constants as the calibration page holds them (`cal_page.Tunables`, `self.tune`).
"""

from __future__ import annotations

from dataclasses import fields

from firmware_model import allocation, cal_page, lookup
from firmware_model.cal_page import REFERENCE_TUNABLES
from firmware_model.calib import Calibration, has_motor
from firmware_model.cint import div, i32, mul
from firmware_model.config import (
    CMD_OFF,
    CMD_SAFE_STOP,
    CMD_TORQUE,
    DEGRADED,
    DRV_MODE_DRIVE,
    FLT_AUTH,
    FLT_BATTERY,
    FLT_BMS_STALE,
    FLT_BRAKE_OVERRIDE,
    FLT_COUNTER,
    FLT_CRC,
    FLT_DRIVER_STALE,
    FLT_INV_STALE0,
    FLT_INVERTER,
    FLT_LIMITS_STALE,
    FLT_RANGE,
    FLT_SPEED_PLAUSIBILITY,
    FLT_VDC_PLAUSIBILITY,
    INV_STATE_FAULT,
    N_RX,
    NORMAL,
    Q14_ONE,
    RX_BMS,
    RX_DRIVER,
    RX_INV0,
    RX_LIMITS,
    RXERR_AUTH,
    RXERR_COUNTER,
    RXERR_CRC,
    SAFE,
    STRATEGY_NAMES,
    UNIFORM,
    VDCLINK,
    VNORM,
)
from firmware_model.io import INVERTER_SOURCES, SOURCES, Inputs, Outputs

_IMPLAUSIBLE = FLT_SPEED_PLAUSIBILITY | FLT_VDC_PLAUSIBILITY  # a sensor that lies: DEGRADED
_SCALAR_FIELDS = [[name for name, _ in group] for group in SOURCES]
_SCALAR_BOUNDS = [tuple(bounds for _, bounds in group) for group in SOURCES]
_INVERTER_BOUNDS = tuple(bounds for _, bounds in INVERTER_SOURCES)
assert [name for name, _ in INVERTER_SOURCES] == [f.name for f in fields(Inputs) if f.name.startswith("inv_")]


def _in_range(bounds, values) -> bool:
    """Every value within its (min, max): C's message_valid()."""
    for (lo, hi), v in zip(bounds, values, strict=True):
        if v < lo or v > hi:
            return False
    return True


def _median_speed(speeds: list[int], motors_per_axle: int) -> int:
    """Mean of the middle two of four (a compare-exchange network, as in C); with one motor per axle the faster
    of FL and RL (two sensors have no median: the faster gives the lower limits and power cap, and the slower
    deviates from it by their whole difference)."""
    if motors_per_axle == 1:
        return max(speeds[0], speeds[2])
    a, b, c, d = speeds
    if a > b:
        a, b = b, a
    if c > d:
        c, d = d, c
    low_max = a if a > c else c  # the larger of the two minima
    high_min = b if b < d else d  # the smaller of the two maxima
    return div(i32(low_max + high_min), 2)


def unknown_strategy(strategy: int) -> str:
    return f"unknown strategy {strategy!r} (choose from {', '.join(f'{i} {n}' for i, n in enumerate(STRATEGY_NAMES))})"


class Vcu:
    def __init__(self, calibration: Calibration, strategy: int) -> None:
        integer = hasattr(strategy, "__index__") and not isinstance(strategy, bool)
        if not integer or strategy not in (UNIFORM, VNORM, VDCLINK):
            raise ValueError(unknown_strategy(strategy))  # C's vcu_init refuses it too
        self.cal = calibration  # the page's fields of it can change between steps: `calibrate`
        self.tune = REFERENCE_TUNABLES
        self.strategy = strategy
        self.store = Inputs()  # the last valid value of every input
        self.age = [t + 1 for t in REFERENCE_TUNABLES.timeout_ticks]  # nothing seen yet: stale
        self.mode = SAFE
        self.recovery = 0
        self.setpoint = [0, 0, 0, 0]
        self.present = [has_motor(calibration.motors_per_axle, w) for w in range(4)]

    def calibrate(self, page: bytes) -> None:
        """Take the next steps' calibration from a page (`cal_page`: the ECU's working page, as the XCP slave
        holds it); the state carries on, as in the ECU when its page is written or switched."""
        self.cal, self.tune = cal_page.from_bytes(page, self.cal, REFERENCE_TUNABLES)

    # -- 1. inputs -----------------------------------------------------------
    def _accept(self, inp: Inputs) -> int:
        """Copy the fresh, valid messages into the store; return the FLT_RANGE flag (C: accept())."""
        flags = 0
        store = self.store
        for m in range(N_RX):
            fresh = (inp.rx_fresh >> m) & 1
            if m >= RX_INV0 and not self.present[m - RX_INV0]:
                fresh = 0  # no such inverter: its frames are not filed
            if fresh:
                if m < RX_INV0:
                    names = _SCALAR_FIELDS[m]
                    values = [getattr(inp, name) for name in names]
                    valid = _in_range(_SCALAR_BOUNDS[m], values)
                    if valid:
                        for name, value in zip(names, values, strict=True):
                            setattr(store, name, value)
                else:
                    w = m - RX_INV0
                    values = [
                        inp.inv_state[w],
                        inp.inv_derate[w],
                        inp.inv_speed[w],
                        inp.inv_torque[w],
                        inp.inv_current[w],
                    ]
                    valid = _in_range(_INVERTER_BOUNDS, values)
                    if valid:
                        store.inv_state[w], store.inv_derate[w], store.inv_speed[w] = values[0], values[1], values[2]
                        store.inv_torque[w], store.inv_current[w] = values[3], values[4]
                if not valid:
                    fresh, flags = 0, FLT_RANGE
            if fresh:
                self.age[m] = 0
            elif self.age[m] <= self.tune.timeout_ticks[m]:
                self.age[m] += 1
        return flags

    # -- 2, 3. faults and mode ---------------------------------------------------
    def _faults(self, speed: int) -> tuple[int, int]:
        """(fault flags, the mode they ask for)."""
        s = self.store
        flags, stale = 0, [self.age[m] > self.tune.timeout_ticks[m] for m in range(N_RX)]
        flags |= FLT_DRIVER_STALE if stale[RX_DRIVER] else 0
        flags |= FLT_BMS_STALE if stale[RX_BMS] else 0
        flags |= FLT_LIMITS_STALE if stale[RX_LIMITS] else 0
        bad_inverters = 0
        for w in range(4):
            if not self.present[w]:
                continue
            inv_stale = stale[RX_INV0 + w]
            flags |= (FLT_INV_STALE0 << w) if inv_stale else 0
            faulted = not inv_stale and s.inv_state[w] == INV_STATE_FAULT
            flags |= FLT_INVERTER if faulted else 0
            bad_inverters += 1 if inv_stale or faulted else 0
            deviation = s.inv_speed[w] - speed
            tolerance = self.tune.speed_tolerance_raw
            if not inv_stale and (deviation > tolerance or deviation < -tolerance):
                flags |= FLT_SPEED_PLAUSIBILITY
        if not stale[RX_BMS] and s.bms_faults != 0:
            flags |= FLT_BATTERY
        if not stale[RX_BMS] and not lookup.vdc_plausible(self.cal, s.bms_voltage, s.bms_current, s.bms_soc):
            flags |= FLT_VDC_PLAUSIBILITY
        if stale[RX_DRIVER] or flags & FLT_BATTERY or bad_inverters >= 2:
            return flags, SAFE
        if stale[RX_BMS] or stale[RX_LIMITS] or bad_inverters == 1 or flags & _IMPLAUSIBLE:
            return flags, DEGRADED
        return flags, NORMAL

    def _next_mode(self, wanted: int) -> None:
        if wanted >= self.mode:
            self.mode, self.recovery = wanted, 0
            return
        self.recovery += 1
        if self.recovery >= self.tune.recovery_ticks:
            self.mode, self.recovery = wanted, 0

    # -- 4, 5. allocation and shaping ----------------------------------------------
    def _targets(self, speed: int, vdc: int, motoring: int, generating: int) -> tuple[list[int], int, int]:
        """(the four wheels' targets, gamma raw for the status, brake-override flag); 0 where there is no motor."""
        s = self.store
        demand = s.drv_torque if s.drv_ready == 1 and s.drv_mode == DRV_MODE_DRIVE else 0
        override = 0
        if demand > 0 and s.drv_brake > self.tune.brake_override_raw:
            demand, override = 0, FLT_BRAKE_OVERRIDE
        if self.mode == SAFE or demand == 0 or (demand < 0 and speed <= 0):
            return [0, 0, 0, 0], 100, override
        if demand > 0:
            strategy = UNIFORM if self.mode == DEGRADED else self.strategy
            gamma = lookup.gamma_raw(self.cal, strategy, speed, vdc, demand)
            split = allocation.traction(self.cal, demand, gamma, motoring, s.lim_discharge_power, speed)
            total = split.front + split.rear
            # the applied front share; truncation can put the front a count above the rear: held at 0.5
            gamma = min(div(mul(200, split.front), total), 100) if total > 0 else 100
        else:
            split = allocation.braking(self.cal, demand, generating, s.lim_charge_power, speed)
            gamma = 100
        front_right, rear_right = (split.front, split.rear) if self.present[1] else (0, 0)
        return [split.front, front_right, split.rear, rear_right], gamma, override

    def step(self, inp: Inputs) -> Outputs:
        range_flag = self._accept(inp)
        s = self.store
        speed = _median_speed(s.inv_speed, self.cal.motors_per_axle)
        speed = speed if speed > 0 else 0
        flags, wanted = self._faults(speed)
        self._next_mode(wanted)
        # V_dc only from this step's BMS_STATUS, only if plausible, and lowered by the current's rise since
        # its reading (one that came late in sequence): an older one may be above the sagging link (limits too
        # high)
        if self.age[RX_BMS] == 0 and not flags & FLT_VDC_PLAUSIBILITY:
            vdc = lookup.vdc_now_raw(self.cal, s.bms_voltage, s.bms_current, s.inv_current)
        else:
            vdc = self.cal.vdc_fallback_raw
        motoring, generating = lookup.torque_limits(self.cal, speed, vdc)
        if self.mode != NORMAL:
            motoring = div(mul(motoring, self.tune.derate_q14), Q14_ONE)
            generating = div(mul(generating, self.tune.derate_q14), Q14_ONE)
        targets, gamma, override = self._targets(speed, vdc, motoring, generating)
        rate = self.cal.safe_ramp_per_tick if self.mode == SAFE else self.cal.rate_per_tick
        for w in range(4):
            previous = self.setpoint[w]
            value = targets[w]
            value = previous + rate if value > previous + rate else value
            value = previous - rate if value < previous - rate else value
            value = motoring if value > motoring else value
            value = -generating if value < -generating else value
            self.setpoint[w] = value
        flags |= range_flag | override
        flags |= FLT_CRC if inp.rx_errors & RXERR_CRC else 0
        flags |= FLT_COUNTER if inp.rx_errors & RXERR_COUNTER else 0
        flags |= FLT_AUTH if inp.rx_errors & RXERR_AUTH else 0
        moving = any(v != 0 for v in self.setpoint)
        driving = s.drv_ready == 1 and s.drv_mode == DRV_MODE_DRIVE
        enable = 1 if moving or (driving and self.mode != SAFE) else 0
        cmd_mode = CMD_SAFE_STOP if self.mode == SAFE else CMD_TORQUE if enable else CMD_OFF
        return Outputs(list(self.setpoint), enable, cmd_mode, self.mode, self.strategy, gamma, flags, vdc)
