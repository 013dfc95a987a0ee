"""The fault injector as a python-can interface (`can.interface` entry point `shuttle-faulty`): it wraps any
other interface, so a user's own python-can code can run on a faulty bus.

    bus = can.Bus(interface="shuttle-faulty", channel="vcan0", wrapped_interface="socketcan",
                  fault="bit_flip", target="BMS_STATUS", start_s=1.0, duration_s=2.0, rate=0.5, seed=7)

or in python-can's configuration file (`[default]` `interface = shuttle-faulty`, `wrapped_interface = virtual`,
`fault = loss`, ...). Every keyword that is not the fault's goes to the wrapped bus. The faults are those of the
campaign (`hil.faults.inject.KINDS`) on the frames this bus sends, timed by the monotonic clock from the bus's
opening in 10 ms steps (there is no HIL_TICK to count); delayed frames go out with the next frame sent after
their release. `faults=[Fault, ...]` (Python) gives several at once, in steps. `vehicle=NAME|FILE` reads a
fault's volts and rpm (`vdc_high`, `speed_drift`) on that vehicle's wire (`dbc.scaling`; default the shuttle's).
An attack (`hil.faults.attacks`) sends the hostile node's frames beside this bus's, once a 10 ms step, from what
this bus has sent (wrap the plant's bus to forge its demand); the wrapper holds no SecOC key.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import can

from dbc.scaling import UNIT, Scales
from hil.faults.inject import KINDS, STEP_S, Fault, Injector

INTERFACE = "shuttle-faulty"


def _fault_from(kwargs: dict[str, Any]) -> Fault | None:
    """One fault from flat keywords (what a python-can configuration file can hold); None without `fault`."""
    kind = kwargs.pop("fault", None)
    names = ("target", "start_s", "duration_s", "rate", "delay_steps", "load", "value")
    given = {k: kwargs.pop(k) for k in names if k in kwargs}
    if kind is None:
        if given:
            raise ValueError(f"{INTERFACE}: {', '.join(given)} given without fault=KIND ({', '.join(KINDS)})")
        return None
    start_s, duration_s = float(given.pop("start_s", 0.0)), float(given.pop("duration_s", 3600.0))
    if not (start_s >= 0.0 and duration_s > 0.0):
        raise ValueError(f"{INTERFACE}: start_s must be >= 0 and duration_s > 0, got {start_s} and {duration_s}")
    numbers = {k: float(v) if k in ("rate", "load", "value") else int(v) for k, v in given.items() if k != "target"}
    return Fault.timed(str(kind), start_s, duration_s, str(given.get("target", "all")), **numbers)


def _wire_of(vehicle: str | None) -> Scales:
    """The steps of a vehicle's wire (its file read, its loss map from the disk cache)."""
    if vehicle is None:
        return UNIT
    from plant import vehicle_file, wire_fit
    from plant.maps import default_map

    params = vehicle_file.load(str(vehicle)).params
    return wire_fit.scales(params, default_map(params))


class FaultInjectingBus(can.BusABC):
    """A python-can bus that sends through the fault injector into the bus it wraps; it receives as that bus."""

    def __init__(
        self,
        channel: Any = None,
        wrapped_interface: str | None = None,
        faults: Sequence[Fault] = (),
        seed: int = 0,
        **kwargs: Any,
    ) -> None:
        if not wrapped_interface or wrapped_interface == INTERFACE:
            raise ValueError(f"{INTERFACE}: give wrapped_interface=NAME, the python-can interface to put faults on")
        one = _fault_from(kwargs)
        schedule = [*faults, *([one] if one else [])]
        self.injector = Injector(schedule, int(seed), scales=_wire_of(kwargs.pop("vehicle", None)))
        inner_kwargs = {k: v for k, v in kwargs.items() if k not in ("can_filters",)}
        self.inner = can.Bus(interface=wrapped_interface, channel=channel, **inner_kwargs)
        self.channel_info = f"{INTERFACE} over {self.inner.channel_info}"
        self._opened = time.monotonic()
        super().__init__(channel, can_filters=kwargs.get("can_filters"))

    def step(self) -> int:
        """The 10 ms step the bus is at, counted from its opening."""
        return int((time.monotonic() - self._opened) / STEP_S)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        step, inj = self.step(), self.injector
        if held_s := inj.stall_s(msg, step):  # a late node (`stall`): once in each step it reaches
            time.sleep(held_s)
            step = self.step()
            inj.stalled_to(step)
        due = [*inj.release(step, vcu=False), *inj.release(step, vcu=True), *inj.flood(step)]
        for frame in [*due, *inj.outgoing(msg, step), *inj.attack(step)]:  # the attacker after what it heard
            self.inner.send(frame, timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return self.inner.recv(timeout), False

    def shutdown(self) -> None:
        super().shutdown()
        self.inner.shutdown()
