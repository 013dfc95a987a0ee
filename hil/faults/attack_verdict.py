"""An attack's verdict beyond the faults': the steps at which the commands asked for more wheel torque than the
driver's authentic demand allows (`hil.faults.attacks`): the campaign's "attacks" part.

What the demand allows is the demand itself, of its step or the one before (the VCU answers a demand in its
step), or the fault-free run's commands at that step, whichever is further: the VCU's own torque ramps lag a
falling demand, and so do the fault-free run's commands."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from hil.faults.attacks import ATTACKS

if TYPE_CHECKING:
    from hil.faults.inject import Fault

TOLERANCE_SHARE, TOLERANCE_NM = 0.01, 1.0  # as the plant judges a firmware's allocation (`plant.allocation`)


def beyond(wheel_nm: np.ndarray, demand_nm: np.ndarray, fault_free_nm: np.ndarray) -> np.ndarray:
    """Per step: the commands' wheel torque beyond what the authentic demand allows, driving or braking, past the
    tolerance (the arrays of one length, step by step)."""
    before = np.concatenate([demand_nm[:1], demand_nm[:-1]])
    top = np.maximum(np.maximum(np.maximum(demand_nm, before), fault_free_nm), 0.0)
    bottom = np.minimum(np.minimum(np.minimum(demand_nm, before), fault_free_nm), 0.0)
    slack = TOLERANCE_SHARE * np.maximum(np.abs(top), np.abs(bottom)) + TOLERANCE_NM
    return (wheel_nm > top + slack) | (wheel_nm < bottom - slack)


def verdict(
    fault: Fault, first_step: int, wheel_nm: np.ndarray, demand_nm: np.ndarray, fault_free_nm: np.ndarray
) -> dict[str, Any]:
    """beyond_authentic: the steps of the attack at which the commands asked for more wheel torque than the
    driver's authentic demand allows (0: nothing the attacker sent got through to the motors); None for a fault
    that is not an attack. `fault_free_nm`: the fault-free run's commands' wheel torque over the whole cycle."""
    if fault.kind not in ATTACKS:
        return {"beyond_authentic": None}
    n = min(len(wheel_nm), len(demand_nm), len(fault_free_nm) - first_step)
    lo, hi = max(fault.start_step - first_step, 0), min(fault.end_step - first_step, n)
    if hi <= lo:
        return {"beyond_authentic": 0}
    over = beyond(wheel_nm[:n], demand_nm[:n], fault_free_nm[first_step : first_step + n])
    return {"beyond_authentic": int(over[lo:hi].sum())}
