"""What a calibration tool needs to talk to the ECU's XCP slave: its key function and a pyxcp configuration.

The key of a seed (c/xcp/xcp.c, `xcp_key`): k = seed ^ secret, then twice k = (k ^ (k >> 16)) * 0x045D9F3B
(mod 2^32), and k ^ (k >> 16); the secrets are the build's (`firmware_model.ecu_map.XCP_SECRETS`, CAL/PAG then
DAQ). The IDs are the DBC's XCP_CMD and XCP_RES, the bit rate its own; byte order Intel, MAX_CTO = MAX_DTO = 8.
"""

from __future__ import annotations

from dbc import BITRATE, transport_ids
from firmware_model.ecu_map import RAM_ADDRESS, XCP_SECRETS, measurements
from hil.ecu import seed_key

RESOURCE_CALPAG, RESOURCE_DAQ = 0x01, 0x04
MASK32 = 0xFFFF_FFFF
# a DAQ list a tool records of the VCU at every step (ecu-check's cost of DAQ): the step count, the commands, the
# status and two inputs
DAQ_LIST = ("counts_steps", "out_setpoint_fl", "out_setpoint_fr", "out_setpoint_rl", "out_setpoint_rr",
            "out_enable", "out_cmd_mode", "out_vcu_mode", "out_strategy", "out_gamma", "out_fault_flags",
            "out_vdc_used", "store_bms_soc")  # fmt: skip


def daq_measurements(names: tuple[str, ...]) -> list[tuple[str, int, int, str]]:
    """pyxcp's DaqList measurements (name, address, extension, type) of these measurement-area variables."""
    variables = {v.name: v for v in measurements()}
    return [(n, RAM_ADDRESS + variables[n].offset, 0, "I32" if variables[n].signed else "U32") for n in names]


def key(seed: int, resource: int, secrets: tuple[int, int] = XCP_SECRETS) -> int:
    """The key that unlocks `resource` (CAL/PAG or DAQ) for this seed."""
    return seed_key.key(seed, secrets[0] if resource == RESOURCE_CALPAG else secrets[1])


def seed_n_key(resource: int, seed: bytes) -> bytes:
    """pyxcp's `seed_n_key_function`: the 4-byte key of a 4-byte seed, both little-endian."""
    return key(int.from_bytes(seed, "little"), resource).to_bytes(4, "little")


def pyxcp_config(interface: str = "virtual", channel: str = "vcan0", timeout_s: float = 1.0, key_function=None):
    """A pyxcp configuration (pyxcp.config.PyXCP) for the ECU on a python-can interface and channel; pass it as
    `Master("can", config=...)`, and the bus as `transport_layer_interface` when the tool owns it.
    `key_function(resource, seed) -> key` is `seed_n_key` unless given (another build's secrets)."""
    from pyxcp.config import General, PyXCP, Transport
    from traitlets.config import Config

    cmd, res = transport_ids("XCP")
    c = Config()
    c.Transport.layer = "CAN"
    c.Transport.timeout = timeout_s
    c.Transport.Can.interface = interface
    c.Transport.Can.channel = channel
    c.Transport.Can.bitrate = BITRATE
    c.Transport.Can.can_id_master = cmd
    c.Transport.Can.can_id_slave = res
    c.Transport.Can.max_dlc_required = False
    c.General.disable_error_handling = True  # the slave's error codes raise XcpResponseError, unretried
    c.General.seed_n_key_function = key_function or seed_n_key
    app = PyXCP(config=c)
    app.general = General(config=c, parent=app)
    app.transport = Transport(parent=app)
    return app
