"""Design constants of the VCU software (not plant-derived: those are in `calibration`).

Times count 10 ms steps; torques are counts of TrqCmd_Setpoint (motor-shaft torque: 0.01 Nm on the shuttle's
wire, the vehicle's step on its own, `calib.wire_steps`); fractions Q14.
"""

from __future__ import annotations

TICK_MS = 10

# Mode state machine (Vcu_Mode)
NORMAL, DEGRADED, SAFE = 0, 1, 2
RECOVERY_TICKS = 20  # consecutive steps without a fault before the mode steps down (200 ms)

# Strategies (Vcu_Strategy)
UNIFORM, VNORM, VDCLINK = 0, 1, 2
STRATEGY_NAMES = ("uniform", "vnorm", "vdclink")

# Torque command modes (TrqCmd_Mode)
CMD_OFF, CMD_TORQUE, CMD_SAFE_STOP = 0, 1, 2

# Inputs, in the order of their fresh bits: driver, BMS status, BMS limits, four inverters
RX_DRIVER, RX_BMS, RX_LIMITS, RX_INV0 = 0, 1, 2, 3
N_RX = 7
RX_NAMES = ("driver", "bms", "limits", "inv_fl", "inv_fr", "inv_rl", "inv_rr")
# a message is stale when no valid frame came for more than 3 of its periods
TIMEOUT_TICKS = (3, 3, 30, 3, 3, 3, 3)

# rx_errors bits, set by the receive path for the step
RXERR_CRC, RXERR_COUNTER, RXERR_AUTH = 1, 2, 4  # RXERR_AUTH: a secured frame failed SecOC

# the VCU's fault word; on the wire, bit b is the b-th Vcu_Flt* signal of VCU_STATUS (the DBC)
FLT_DRIVER_STALE = 1 << 0
FLT_BMS_STALE = 1 << 1
FLT_LIMITS_STALE = 1 << 2
FLT_INV_STALE0 = 1 << 3  # FL; FR, RL, RR follow
FLT_CRC = 1 << 7
FLT_COUNTER = 1 << 8
FLT_RANGE = 1 << 9
FLT_SPEED_PLAUSIBILITY = 1 << 10
FLT_BATTERY = 1 << 11
FLT_INVERTER = 1 << 12
FLT_BRAKE_OVERRIDE = 1 << 13
FLT_VDC_PLAUSIBILITY = 1 << 14
FLT_AUTH = 1 << 15  # a secured frame failed SecOC (MAC, freshness, form): the CAN FD bus with SecOC only
N_FAULT_FLAGS = 16

# Driver
DRV_MODE_DRIVE = 1  # Drv_Mode: NEUTRAL and REVERSE give no torque (reverse is outside this reference)
BRAKE_OVERRIDE_RAW = 20  # 10 % pedal with a positive torque demand: the demand is ignored
INV_STATE_FAULT = 3

# Torque shaping
DERATE_Q14 = 8192  # DEGRADED: torque limits at 50 %
Q14_ONE = 1 << 14

# Plausibility and fallbacks
SPEED_TOLERANCE_RAW = 800  # 200 rpm between a wheel and the median of the four (of two: the faster)
MIN_POWER_SPEED_RAW = 4  # below 1 rpm the power limit does not bind (P = T * omega = 0)
