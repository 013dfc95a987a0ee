"""The flags several verbs share, and what they turn into (a cycle, parameters, a bus, a log path)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from hil.cli.main import PROG, UsageError

T = TypeVar("T")
MAX_BATTERY_R_MOHM = 1000.0  # 1 Ohm: at the pack's lowest OCV, 73 V, it gives 1.3 kW at most


def command(sub, name: str, func, help_text: str, example: str) -> argparse.ArgumentParser:
    """A verb's sub-parser: its help, an example in the epilog, and the function that runs it."""
    p = sub.add_parser(name, help=help_text, description=help_text, epilog=f"example: {PROG} {example}")
    p.set_defaults(func=func)
    return p


def _parsed(kind: str, convert: Callable[[str], T], noun: str, ok: Callable[[T], bool], rule: str):
    """An argparse type: `convert` the text (else "KIND must be NOUN"), then check it (else "KIND must be RULE")."""

    def parse(text: str) -> T:
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be {noun}, got '{text}'") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"{kind} must be {rule}, got '{text}'")
        return value

    return parse


def finite(kind: str) -> Callable[[str], float]:
    return _parsed(kind, float, "a number", math.isfinite, "finite")


def positive(kind: str) -> Callable[[str], float]:
    """A finite number > 0 (a timeout)."""
    return _parsed(kind, float, "a number", lambda v: math.isfinite(v) and v > 0, "positive")


def positive_int(kind: str) -> Callable[[str], int]:
    return _parsed(kind, int, "a whole number", lambda v: v >= 1, "at least 1")


def directory(text: str) -> Path:
    """An output directory: a name is required ('' would silently mean the current directory)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("--out must name a directory, got ''")
    return Path(text)


def add_cycle_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cycle", default="manhattan", help="shipped cycle name (default: manhattan)")
    p.add_argument("--cycle-file", type=Path, help="CSV with header time_s,speed_kmh (overrides --cycle)")
    p.add_argument("--duration", type=finite("--duration"), help="run only the first S seconds")


def load_cycle(args: argparse.Namespace):
    from plant import cycle

    c = cycle.load_file(args.cycle_file) if args.cycle_file else cycle.load_shipped(args.cycle)
    return c.truncated(args.duration)


def add_run_args(p: argparse.ArgumentParser) -> None:
    from plant.split import IDLE_LOSS

    p.add_argument("--soc0", type=finite("--soc0"), default=0.20, help="initial SOC, 0..1 (default 0.20)")
    p.add_argument(
        "--idle-loss",
        default="paper",
        choices=IDLE_LOSS,
        help="paper: a motor at 0 Nm draws 0 W (Eq. 21); physical: it pays iron and field-weakening loss",
    )
    p.add_argument("--aux-w", type=finite("--aux-w"), help="auxiliary (12 V DC-DC) load in W (default 400)")
    p.add_argument("--battery-r-mohm", type=finite("--battery-r-mohm"), help="pack internal resistance (default 10)")


def params(args: argparse.Namespace):
    """The shipped parameters, with --battery-r-mohm if the verb has it and it was given."""
    import dataclasses

    from plant.params import DEFAULT

    if getattr(args, "battery_r_mohm", None) is None:
        return DEFAULT
    if not 0 < args.battery_r_mohm <= MAX_BATTERY_R_MOHM:
        raise UsageError(
            f"{PROG}: --battery-r-mohm must be within 0..{MAX_BATTERY_R_MOHM:g} mOhm (more and the pack cannot carry"
            f" the bus), got {args.battery_r_mohm:g}"
        )
    battery = dataclasses.replace(DEFAULT.battery, internal_resistance_ohm=args.battery_r_mohm / 1e3)
    return dataclasses.replace(DEFAULT, battery=battery)


def add_bus_args(p: argparse.ArgumentParser) -> None:
    from dbc import BITRATE
    from hil.bench.clock import CLOCKS

    p.add_argument(
        "--interface",
        help="python-can interface: virtual, socketcan, udp_multicast (default: python-can's config, else virtual)",
    )
    p.add_argument("--channel", help="python-can channel (virtual: a fresh one per run; socketcan: vcan0)")
    p.add_argument(
        "--bitrate", type=positive_int("--bitrate"), default=BITRATE, help=f"bit rate (default {BITRATE}, the DBC's)"
    )
    p.add_argument("--clock", default="lockstep", choices=CLOCKS, help="lockstep (simulated time) or realtime")


def bus_config(args: argparse.Namespace):
    from hil.bench.run import BusConfig

    return BusConfig(args.interface, args.channel, args.bitrate)


def add_log(p: argparse.ArgumentParser) -> None:
    p.add_argument("--log", type=Path, help="log the bus to FILE (.log candump, .asc, .blf; by its suffix)")


def log_path(args: argparse.Namespace, strategy: str, runs: int) -> Path | None:
    """--log FILE; with several strategies, one file each: FILE's stem + '-' + strategy."""
    from hil.bench.buslog import FORMATS

    if args.log is None:
        return None
    if args.log.suffix.lower() not in FORMATS:
        raise UsageError(f"{PROG}: --log {args.log}: the suffix must be one of {', '.join(FORMATS)}")
    if runs == 1:
        return args.log
    return args.log.with_name(f"{args.log.stem}-{strategy}{args.log.suffix}")


def add_firmware(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--controller",
        default="fixed",
        choices=("fixed", "c", "pil"),
        help="the VCU node: the Python firmware model (default), the C application built for this machine, or the "
        "Cortex-M4 firmware in QEMU (processor in the loop)",
    )


def add_out(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=directory, required=True, help="output directory")
    add_quiet(p, "print nothing on success")


def add_quiet(p: argparse.ArgumentParser, what: str = "no progress bar") -> None:
    p.add_argument("--quiet", action="store_true", help=what)


def add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object")


def writing(verb: str, out: Path, write: Callable[[], T]) -> T:
    """Run `write`; a file-system error is the user's: one line naming the directory."""
    try:
        return write()
    except OSError as exc:
        raise UsageError(f"{PROG} {verb}: cannot write to {out}: {exc.strerror}") from None


def print_json(doc: Any, verb: str) -> None:
    """The one way `--json` prints: strict JSON (RFC 8259).  A NaN or infinite number, which JSON cannot
    carry, is printed as null, and one warning line on stderr names where."""
    where: list[str] = []
    print(json.dumps(_strict(doc, "", where), indent=2, allow_nan=False))
    if where:
        shown = ", ".join(where[:5]) + (f" and {len(where) - 5} more" if len(where) > 5 else "")
        print(f"{PROG} {verb}: warning: not a finite number, printed as null: {shown}", file=sys.stderr)


def _strict(value: Any, path: str, where: list[str]) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        where.append(path or "the value")
        return None
    if isinstance(value, dict):
        return {k: _strict(v, f"{path}.{k}" if path else str(k), where) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v, f"{path}[{i}]", where) for i, v in enumerate(value)]
    return value


def print_warnings(warnings: list[str], verb: str) -> None:
    """A run's warnings, one line each on stderr, whatever its output's form."""
    for warning in warnings:
        print(f"{PROG} {verb}: warning: {warning}", file=sys.stderr)


def _scheduler(text: str) -> str:
    host, sep, port = text.removeprefix("tcp://").removeprefix("tls://").rpartition(":")
    if not (text.startswith(("tcp://", "tls://")) and sep and host and port.isdigit() and 0 < int(port) < 65536):
        raise argparse.ArgumentTypeError(f"--scheduler must be tcp://HOST:PORT (a Dask scheduler), got '{text}'")
    return text


def add_executor(p: argparse.ArgumentParser) -> None:
    """Where a batch runs (`hil.batch.executor`): a local pool of --workers processes, or a Dask cluster."""
    import os

    p.add_argument(
        "--workers", type=positive_int("--workers"), default=os.cpu_count() or 1,
        help="local processes (default: one per core; 1: this process)",
    )  # fmt: skip
    p.add_argument(
        "--scheduler", type=_scheduler, metavar="tcp://HOST:PORT",
        help="run the batch on this Dask scheduler's workers instead (they import this installation)",
    )  # fmt: skip


def retry_note(task, why: str) -> None:
    """A batch's failed task, before it runs once more."""
    print(f"{PROG}: warning: {task.label} failed ({why}); running it once more", file=sys.stderr)
