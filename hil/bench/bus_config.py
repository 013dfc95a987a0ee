"""Which CAN bus a node opens: python-can's own conventions (`can.util.load_config`).

The fields given here (the command line's `-i/-c/-b/--fd/--data-bitrate/--timing/--bus-kwargs`) win;
python-can's configuration (`~/.canrc`, `~/.can`, `/etc/can.conf`, `CAN_CONFIG`) and environment
(`CAN_INTERFACE`, `CAN_CHANNEL`, `CAN_BITRATE`) fill every field left out; what is still missing then is
the bench's default: the in-process virtual bus at the DBC's bit rate (and, with `--fd`, its data bit rate).
"""

from __future__ import annotations

import configparser
import logging
import os
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import can

from dbc import BITRATE, DATA_BITRATE

DEFAULT_INTERFACE = "virtual"
logger = logging.getLogger(__name__)


class BusOpenError(RuntimeError):
    """The interface or channel cannot be opened; the message says which and why."""


def _file_config() -> dict[str, str]:
    """python-can's configuration files' [default] section; a file it cannot parse is named in one line."""
    try:
        return can.util.load_file_config()
    except configparser.Error as exc:
        first = str(exc).splitlines()[0].rstrip(".")
        if isinstance(exc, configparser.ParsingError) and not isinstance(exc, configparser.MissingSectionHeaderError):
            line, text = exc.errors[0]
            first = f"line {line} is not KEY = VALUE: {text}"
        raise BusOpenError(f"python-can's configuration file {getattr(exc, 'source', '')}: {first}") from None
    except UnicodeDecodeError:
        bad = next((p for p in map(os.path.expanduser, can.util.CONFIG_FILES) if not _utf8(p)), "?")
        raise BusOpenError(f"python-can's configuration file {bad}: not a text file (UTF-8)") from None


def _utf8(path: str) -> bool:
    try:
        with open(path, encoding="utf-8") as f:
            f.read()
    except UnicodeDecodeError:
        return False
    except OSError:
        return True  # absent or unreadable: python-can skips it
    return True


def _bit_rate(name: str, value: Any) -> int:
    """A bit rate from any source: a whole number of bit/s above 0."""
    if isinstance(value, float) and value.is_integer():  # python-can reads CAN_BITRATE=1.5e5 as 150000.0
        value = int(value)
    text = str(value).strip()
    if not (text.isdigit() and int(text) > 0):
        source = "CAN_BITRATE, a configuration file or --bus-kwargs" if name == "bitrate" else "the configuration"
        raise BusOpenError(f"{name} ({source}) must be a whole number of bit/s above 0, got '{value}'")
    return int(text)


@dataclass(frozen=True)
class BusConfig:
    interface: str | None = None
    channel: str | int | None = None
    bitrate: int | None = None
    fd: bool | None = None
    data_bitrate: int | None = None
    timing: can.BitTiming | can.BitTimingFd | None = None
    kwargs: Mapping[str, Any] = field(default_factory=dict)  # passed to `can.Bus` as they are (--bus-kwargs)

    def _given(self) -> dict[str, Any]:
        named = {
            "interface": self.interface, "channel": self.channel, "bitrate": self.bitrate, "fd": self.fd,
            "data_bitrate": self.data_bitrate, "timing": self.timing,
        }  # fmt: skip
        return {**self.kwargs, **{k: v for k, v in named.items() if v is not None}}

    def resolved(self) -> BusConfig:
        """Every field filled: given, else python-can's configuration or environment, else the default."""
        given = self._given()
        file_config = _file_config()  # checked even when the flags name everything: python-can reads it anyway
        if "interface" not in given:
            found = {**file_config, **can.util.load_environment_config()}.get("interface")
            given["interface"] = found or DEFAULT_INTERFACE
        try:
            config = dict(can.util.load_config(config=given))
        except (can.CanInterfaceNotImplementedError, ValueError, TypeError) as exc:
            raise BusOpenError(f"python-can's bus configuration: {exc}") from None
        for name in ("bitrate", "data_bitrate"):  # python-can passes a file's or CAN_BITRATE's text on as it is
            if config.get(name) is not None:
                config[name] = _bit_rate(name, config[name])
        interface, channel, bitrate = config.pop("interface"), config.pop("channel", None), config.pop("bitrate", None)
        fd, data_bitrate, timing = config.pop("fd", None), config.pop("data_bitrate", None), config.pop("timing", None)
        data_bitrate = data_bitrate or (DATA_BITRATE if fd else None)
        return BusConfig(interface, channel, bitrate or BITRATE, fd, data_bitrate, timing, config)

    def own_channel(self) -> BusConfig:
        """The virtual bus without a channel gets one of its own, so that concurrent runs do not hear each other."""
        if self.interface == DEFAULT_INTERFACE and self.channel is None:
            return replace(self, channel=f"shuttle-hil-{uuid.uuid4().hex[:8]}")
        return self

    def open(self) -> can.BusABC:
        """A python-can bus with every resolved field (call on a resolved config)."""
        kwargs = self._given()
        logger.debug("opening can.Bus(%s)", ", ".join(f"{k}={v!r}" for k, v in kwargs.items()))
        try:
            return can.Bus(**kwargs)
        except (can.CanError, OSError, ValueError, TypeError, ImportError) as exc:
            where = f"{self.interface}" + (f" channel {self.channel}" if self.channel is not None else "")
            raise BusOpenError(f"cannot open the CAN bus ({where}): {exc}") from None
