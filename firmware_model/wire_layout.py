"""GENERATED from dbc/shuttle.dbc (sha256 378e9a9c787ebe01) by dbc/codegen.py: do not edit."""

from firmware_model.layout import MessageLayout, SignalLayout

VCU_TRQ_CMD_FL = MessageLayout(
    "VCU_TRQ_CMD_FL", 0x0A0, 4, 10, 0x10A0, "VCU",
    (
        SignalLayout("TrqCmd_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("TrqCmd_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("TrqCmd_Enable", 12, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("TrqCmd_Mode", 13, 2, False, 0, 2, (1, 1), ""),
        SignalLayout("TrqCmd_Setpoint", 16, 16, True, -20000, 20000, (1, 100), "Nm"),
    ),
    0x20A0,
)
VCU_TRQ_CMD_FR = MessageLayout(
    "VCU_TRQ_CMD_FR", 0x0A1, 4, 10, 0x10A1, "VCU",
    (
        SignalLayout("TrqCmd_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("TrqCmd_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("TrqCmd_Enable", 12, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("TrqCmd_Mode", 13, 2, False, 0, 2, (1, 1), ""),
        SignalLayout("TrqCmd_Setpoint", 16, 16, True, -20000, 20000, (1, 100), "Nm"),
    ),
    0x20A1,
)
VCU_TRQ_CMD_RL = MessageLayout(
    "VCU_TRQ_CMD_RL", 0x0A2, 4, 10, 0x10A2, "VCU",
    (
        SignalLayout("TrqCmd_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("TrqCmd_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("TrqCmd_Enable", 12, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("TrqCmd_Mode", 13, 2, False, 0, 2, (1, 1), ""),
        SignalLayout("TrqCmd_Setpoint", 16, 16, True, -20000, 20000, (1, 100), "Nm"),
    ),
    0x20A2,
)
VCU_TRQ_CMD_RR = MessageLayout(
    "VCU_TRQ_CMD_RR", 0x0A3, 4, 10, 0x10A3, "VCU",
    (
        SignalLayout("TrqCmd_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("TrqCmd_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("TrqCmd_Enable", 12, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("TrqCmd_Mode", 13, 2, False, 0, 2, (1, 1), ""),
        SignalLayout("TrqCmd_Setpoint", 16, 16, True, -20000, 20000, (1, 100), "Nm"),
    ),
    0x20A3,
)
DRIVER_DEMAND = MessageLayout(
    "DRIVER_DEMAND", 0x100, 5, 10, 0x1100, "DRIVER",
    (
        SignalLayout("Drv_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("Drv_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("Drv_Mode", 12, 2, False, 0, 2, (1, 1), ""),
        SignalLayout("Drv_Ready", 14, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Drv_TorqueDemand", 16, 16, True, -32000, 32000, (1, 4), "Nm"),
        SignalLayout("Drv_BrakeDemand", 32, 8, False, 0, 200, (1, 2), "%"),
    ),
    0x2100,
)
BMS_STATUS = MessageLayout(
    "BMS_STATUS", 0x110, 8, 10, 0x1110, "BMS",
    (
        SignalLayout("Bms_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("Bms_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("Bms_FltOverVoltage", 12, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Bms_FltUnderVoltage", 13, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Bms_FltOverCurrent", 14, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Bms_FltOverTemp", 15, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Bms_PackVoltage", 16, 16, False, 0, 20000, (1, 100), "V"),
        SignalLayout("Bms_PackCurrent", 32, 16, True, -15000, 15000, (1, 10), "A"),
        SignalLayout("Bms_Soc", 48, 16, False, 0, 10000, (1, 100), "%"),
    ),
    0x2110,
)
BMS_LIMITS = MessageLayout(
    "BMS_LIMITS", 0x111, 8, 100, 0x1111, "BMS",
    (
        SignalLayout("BmsLim_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("BmsLim_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("BmsLim_DischargePower", 16, 16, False, 0, 20000, (10, 1), "W"),
        SignalLayout("BmsLim_ChargePower", 32, 16, False, 0, 20000, (10, 1), "W"),
        SignalLayout("BmsLim_DischargeCurrent", 48, 8, False, 0, 250, (4, 1), "A"),
        SignalLayout("BmsLim_ChargeCurrent", 56, 8, False, 0, 250, (4, 1), "A"),
    ),
    0x2111,
)
INV_FL_STATUS = MessageLayout(
    "INV_FL_STATUS", 0x120, 8, 10, 0x1120, "INV_FL",
    (
        SignalLayout("Inv_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("Inv_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("Inv_State", 12, 3, False, 0, 3, (1, 1), ""),
        SignalLayout("Inv_Derate", 15, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Inv_MotorSpeed", 16, 16, True, -32000, 32000, (1, 4), "rpm"),
        SignalLayout("Inv_TorqueActual", 32, 16, True, -30000, 30000, (1, 100), "Nm"),
        SignalLayout("Inv_DcCurrent", 48, 16, True, -30000, 30000, (1, 100), "A"),
    ),
    0x2120,
)
INV_FR_STATUS = MessageLayout(
    "INV_FR_STATUS", 0x121, 8, 10, 0x1121, "INV_FR",
    (
        SignalLayout("Inv_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("Inv_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("Inv_State", 12, 3, False, 0, 3, (1, 1), ""),
        SignalLayout("Inv_Derate", 15, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Inv_MotorSpeed", 16, 16, True, -32000, 32000, (1, 4), "rpm"),
        SignalLayout("Inv_TorqueActual", 32, 16, True, -30000, 30000, (1, 100), "Nm"),
        SignalLayout("Inv_DcCurrent", 48, 16, True, -30000, 30000, (1, 100), "A"),
    ),
    0x2121,
)
INV_RL_STATUS = MessageLayout(
    "INV_RL_STATUS", 0x122, 8, 10, 0x1122, "INV_RL",
    (
        SignalLayout("Inv_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("Inv_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("Inv_State", 12, 3, False, 0, 3, (1, 1), ""),
        SignalLayout("Inv_Derate", 15, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Inv_MotorSpeed", 16, 16, True, -32000, 32000, (1, 4), "rpm"),
        SignalLayout("Inv_TorqueActual", 32, 16, True, -30000, 30000, (1, 100), "Nm"),
        SignalLayout("Inv_DcCurrent", 48, 16, True, -30000, 30000, (1, 100), "A"),
    ),
    0x2122,
)
INV_RR_STATUS = MessageLayout(
    "INV_RR_STATUS", 0x123, 8, 10, 0x1123, "INV_RR",
    (
        SignalLayout("Inv_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("Inv_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("Inv_State", 12, 3, False, 0, 3, (1, 1), ""),
        SignalLayout("Inv_Derate", 15, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Inv_MotorSpeed", 16, 16, True, -32000, 32000, (1, 4), "rpm"),
        SignalLayout("Inv_TorqueActual", 32, 16, True, -30000, 30000, (1, 100), "Nm"),
        SignalLayout("Inv_DcCurrent", 48, 16, True, -30000, 30000, (1, 100), "A"),
    ),
    0x2123,
)
VCU_STATUS = MessageLayout(
    "VCU_STATUS", 0x130, 7, 10, 0x1130, "VCU",
    (
        SignalLayout("Vcu_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("Vcu_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("Vcu_Mode", 12, 2, False, 0, 2, (1, 1), ""),
        SignalLayout("Vcu_Strategy", 14, 2, False, 0, 2, (1, 1), ""),
        SignalLayout("Vcu_Gamma", 16, 8, False, 0, 100, (1, 200), "1"),
        SignalLayout("Vcu_FltDriverStale", 24, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltBmsStale", 25, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltBmsLimitsStale", 26, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltInvFlStale", 27, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltInvFrStale", 28, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltInvRlStale", 29, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltInvRrStale", 30, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltCrcError", 31, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltCounterError", 32, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltOutOfRange", 33, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltSpeedImplausible", 34, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltBatteryFault", 35, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltInverterFault", 36, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltBrakeOverride", 37, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltVdcImplausible", 38, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_FltAuthError", 39, 1, False, 0, 1, (1, 1), ""),
        SignalLayout("Vcu_VdcUsed", 40, 16, False, 0, 20000, (1, 100), "V"),
    ),
    0x2130,
)
HIL_TICK = MessageLayout(
    "HIL_TICK", 0x7F0, 6, 0, 0x17F0, "HIL",
    (
        SignalLayout("Hil_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("Hil_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("Hil_Tick", 16, 32, False, 0, 4294967295, (1, 1), ""),
    ),
    0x0000,
)
HIL_TICK_ACK = MessageLayout(
    "HIL_TICK_ACK", 0x7F1, 6, 0, 0x17F1, "VCU",
    (
        SignalLayout("HilAck_CRC", 0, 8, False, 0, 255, (1, 1), ""),
        SignalLayout("HilAck_Counter", 8, 4, False, 0, 14, (1, 1), ""),
        SignalLayout("HilAck_Tick", 16, 32, False, 0, 4294967295, (1, 1), ""),
    ),
    0x0000,
)

# the senders of secured messages, each with its key
SECOC_SENDERS = ('VCU', 'DRIVER', 'BMS', 'INV_FL', 'INV_FR', 'INV_RL', 'INV_RR')
MESSAGES: dict[int, MessageLayout] = {m.frame_id: m for m in (VCU_TRQ_CMD_FL, VCU_TRQ_CMD_FR, VCU_TRQ_CMD_RL, VCU_TRQ_CMD_RR, DRIVER_DEMAND, BMS_STATUS, BMS_LIMITS, INV_FL_STATUS, INV_FR_STATUS, INV_RL_STATUS, INV_RR_STATUS, VCU_STATUS, HIL_TICK, HIL_TICK_ACK,)}
BY_NAME: dict[str, MessageLayout] = {m.name: m for m in MESSAGES.values()}
