"""An attack's verdict beyond the faults': the torque commands it got past the authentic demand's, the
campaign's "attacks" part (`hil.faults.attacks`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from hil.faults.attacks import ATTACKS

if TYPE_CHECKING:
    from hil.faults.campaign import Recorder
    from hil.faults.inject import Fault


def verdict(fault: Fault, run: Recorder, baseline: Recorder) -> dict[str, Any]:
    """beyond_authentic: the commands (step and wheel) during the attack above the fault-free run's in magnitude
    by more than one count: what the attacker commanded past the driver's own demand (0: nothing got through);
    None for a fault that is not an attack."""
    if fault.kind not in ATTACKS:
        return {"beyond_authentic": None}
    lo, hi = max(fault.start_step, run.first_step), min(fault.end_step, run.first_step + len(run.mode))
    if hi <= lo:
        return {"beyond_authentic": 0}
    got = np.abs(run.setpoint[lo - run.first_step : hi - run.first_step])
    authentic = np.abs(baseline.setpoint[lo - baseline.first_step : hi - baseline.first_step])
    return {"beyond_authentic": int((got > authentic + 1).sum())}
