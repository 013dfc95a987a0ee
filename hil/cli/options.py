"""The flags several verbs share, and what they turn into (a cycle, parameters, a bus, a log path)."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from hil.cli.main import PROG, HelpFormatter, UsageError, add_verbosity
from plant.cycle import decimal  # a number as written in decimal: float() would take '1_00' as 100

T = TypeVar("T")
HEX = re.compile(r"(0[xX])?[0-9A-Fa-f]{1,8}")  # python-can's can.logger takes 0x too
MAX_BATTERY_R_MOHM = 1000.0  # 1 Ohm: at the pack's lowest OCV, 73 V, it gives 1.3 kW at most


def command(sub, name: str, func, help_text: str, example: str) -> argparse.ArgumentParser:
    """A verb's sub-parser: its help, an example in the epilog, and the function that runs it."""
    p = sub.add_parser(
        name, help=help_text, description=help_text, epilog=f"example: {PROG} {example}", formatter_class=HelpFormatter
    )
    p.set_defaults(func=func)
    add_verbosity(p)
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
    return _parsed(kind, decimal, "a number", math.isfinite, "finite")


def positive(kind: str) -> Callable[[str], float]:
    """A finite number > 0 (a timeout)."""
    return _parsed(kind, decimal, "a number", lambda v: math.isfinite(v) and v > 0, "positive")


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
    p.add_argument("--aux-w", type=finite("--aux-w"), help="auxiliary (12 V DC-DC) load in W (default: the vehicle's)")
    p.add_argument(
        "--battery-r-mohm", type=finite("--battery-r-mohm"), help="pack internal resistance (default: the vehicle's)"
    )
    add_vehicle(p)


def add_vehicle(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--vehicle", default="shuttle", metavar="NAME|FILE",
        help="a shipped vehicle's name or a vehicle file's path (ends in .toml or holds a /; `vehicle schema`); "
        "default: shuttle, the paper's",
    )  # fmt: skip


def vehicle(args: argparse.Namespace):
    """The `plant.vehicle_file.VehicleSpec` that --vehicle names (loaded once per command)."""
    from plant import vehicle_file

    if getattr(args, "_vehicle", None) is None:
        args._vehicle = vehicle_file.load(getattr(args, "vehicle", "shuttle"))
    return args._vehicle


def params(args: argparse.Namespace):
    """The vehicle's parameters, with --battery-r-mohm if the verb has it and it was given."""
    base = vehicle(args).params
    if getattr(args, "battery_r_mohm", None) is None:
        return base
    return base.with_battery_resistance(checked_battery_r_mohm(args.battery_r_mohm) / 1e3)


def vehicle_json(args: argparse.Namespace) -> dict[str, str]:
    """What --json says of the vehicle: its name, where it came from, and the hash of the values the run used
    (with --battery-r-mohm, if given)."""
    spec = vehicle(args)
    return {"name": spec.name, "source": spec.source, "sha": params(args).sha}


def checked_battery_r_mohm(r_mohm: float) -> float:
    """A pack resistance a run can use (`--battery-r-mohm`, of `sim` and the like or of the sweep), else one line."""
    if not 0 < r_mohm <= MAX_BATTERY_R_MOHM:
        raise UsageError(
            f"{PROG}: --battery-r-mohm must be more than 0 and at most {MAX_BATTERY_R_MOHM:g} mOhm (a pack has some "
            f"resistance; more and it cannot carry the bus), got {r_mohm:g}"
        )
    return r_mohm


def add_bus_args(p: argparse.ArgumentParser) -> None:
    """python-can's bus flags, as its own tools spell them (`can.cli`), and the bench's clock."""
    import can.cli

    from dbc import BITRATE
    from hil.bench.bus_config import DEFAULT_INTERFACE
    from hil.bench.clock import CLOCKS

    title = "bus (python-can's flags; its config file and CAN_* environment fill the rest)"
    can.cli.add_bus_arguments(p, group_title=title)
    defaults = {
        "interface": f"python-can's configuration, else {DEFAULT_INTERFACE} (in-process)",
        "channel": "python-can's configuration; the virtual bus: a fresh one per run",
        "bitrate": f"python-can's configuration, else {BITRATE}, the DBC's",
    }
    for action in p._actions:
        if action.dest in defaults:
            action.help = f"{action.help} (default: {defaults[action.dest]})"
        if action.help and action.help.count("`") % 2:  # python-can 4.6's --bus-kwargs leaves its example open
            action.help += "`"
        if action.dest in ("bitrate", "data_bitrate"):  # python-can takes any int; a rate is at least 1 bit/s
            action.type = positive_int(action.option_strings[-1])
        if action.dest == "timing":  # python-can's action prints what it parsed to stdout (it would corrupt --json)
            action.__class__ = _silenced(type(action))
    p.add_argument(
        "--filter", dest="log_filters", nargs="+", type=_can_filter, metavar="ID:MASK|ID~MASK",
        help="log only the frames that match (hex, as python-can's tools: 100:7FC matches 0x100-0x103, ~ inverts); "
        "the nodes receive their frames whatever the filter (default: log every frame)",
    )  # fmt: skip
    p.add_argument("--clock", default="lockstep", choices=CLOCKS, help="lockstep (simulated time) or realtime")


def _silenced(action: type[argparse.Action]) -> type[argparse.Action]:
    class Silenced(action):  # type: ignore[misc, valid-type]
        def __call__(self, *args: Any, **kwargs: Any) -> None:
            with contextlib.redirect_stdout(io.StringIO()):
                super().__call__(*args, **kwargs)

    return Silenced


def _can_filter(text: str) -> dict[str, int]:
    """python-can's filter syntax: ID:MASK matches when id & mask == ID & mask, ID~MASK when it does not."""
    sep = ":" if ":" in text else "~" if "~" in text else None
    try:
        if sep is None:
            raise ValueError
        parts = text.split(sep)
        if len(parts) != 2 or not all(HEX.fullmatch(part) for part in parts):  # int(x, 16) takes '1_00', '0x7FC'
            raise ValueError
        can_id, can_mask = (int(part, 16) for part in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--filter must be ID:MASK or ID~MASK in hex, got '{text}'") from None
    if not (0 <= can_id < 1 << 29 and 0 <= can_mask < 1 << 29):
        raise argparse.ArgumentTypeError(f"--filter ID and MASK must be CAN identifiers (29 bits), got '{text}'")
    return {"can_id": can_id, "can_mask": can_mask, "invert": sep == "~"}


def bus_config(args: argparse.Namespace):
    """The bus the flags name (python-can's configuration fills what they leave out: `BusConfig.resolved`)."""
    from hil.bench.bus_config import BusConfig

    fields = ("interface", "channel", "bitrate", "fd", "data_bitrate", "timing")  # absent unless given (can.cli)
    given = {k: getattr(args, k) for k in fields if k in args}
    return BusConfig(**given, kwargs=getattr(args, "bus_kwargs", {}))


def add_secoc(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--secoc", type=Path, metavar="KEYFILE",
        help="with --fd: authenticate the secured messages (AUTOSAR SecOC, AES-128-CMAC) with the senders' keys in "
        "KEYFILE (TOML, mode 0600; `shuttle-hil secoc-keys` writes one); default: --fd sends them unauthenticated",
    )  # fmt: skip


def secoc_keys(args: argparse.Namespace, fd: bool | None = None) -> dict[str, bytes] | None:
    """--secoc KEYFILE's keys, or None; refused without the CAN FD bus (`fd`, else the bus the flags and
    python-can's configuration give), before any work."""
    from hil.bench.secoc_keys import load_keys

    path = getattr(args, "secoc", None)
    if path is None:
        return None
    if not (bus_config(args).resolved().fd if fd is None else fd):
        raise UsageError(f"{PROG}: --secoc needs --fd: a classical CAN frame has no room for SecOC's authenticator")
    return load_keys(path)


def add_log(p: argparse.ArgumentParser) -> None:
    from hil.bench.buslog import FORMATS

    p.add_argument(
        "--log", type=Path, help=f"log the bus to FILE, in the format its suffix names ({' '.join(FORMATS)}, as "
        "python-can writes them; .log is candump's; a further .gz compresses); several strategies: one file each, "
        "FILE-STRATEGY.SUFFIX",
    )  # fmt: skip


def log_path(args: argparse.Namespace, strategy: str, runs: int) -> Path | None:
    """--log FILE; with several strategies, one file each: FILE's name + '-' + strategy before its suffixes."""
    from hil.bench.buslog import LogError, check_log_path

    if args.log is None:
        return None
    try:
        check_log_path(args.log, fd=bool(getattr(args, "fd", None)))  # a bus configured FD elsewhere: BusLog's check
    except LogError as exc:
        raise UsageError(f"{PROG}: {exc}") from None
    return _one_per_run(args.log, strategy, runs)


def _one_per_run(path: Path, strategy: str, runs: int) -> Path:
    """`path` for one run; for several, one file each: '-' + strategy before its suffix (and a .gz after it)."""
    if runs == 1:
        return path
    suffixes = "".join(path.suffixes[-2:] if path.suffix.lower() == ".gz" else path.suffixes[-1:])
    return path.with_name(f"{path.name.removesuffix(suffixes)}-{strategy}{suffixes}")


def add_signals(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--signals", type=Path, metavar="FILE",
        help="write the run's time series to FILE (.mf4 for asammdf, .parquet, .csv): every DBC signal decoded "
        "from the frames and the plant's traces; several strategies: one file each, FILE-STRATEGY.SUFFIX",
    )  # fmt: skip


def signals_path(args: argparse.Namespace, strategy: str, runs: int) -> Path | None:
    """--signals FILE, checked; with several strategies, one file each (as `log_path`)."""
    from hil.bench.signal_export import SignalExportError, check_signals_path

    path = getattr(args, "signals", None)
    if path is None:
        return None
    try:
        check_signals_path(path)
    except SignalExportError as exc:
        raise UsageError(f"{PROG}: {exc}") from None
    return _one_per_run(path, strategy, runs)


def print_logs(timings: list[dict[str, Any]], verb: str, quiet: bool) -> None:
    """The bus logs and time series a run wrote, one line each on stderr unless `quiet` (`--json` has them under
    timing.log and timing.signals)."""
    if quiet:
        return
    for t in timings:
        if t.get("log"):
            print(f"{PROG} {verb}: bus log {t['log']['path']} ({t['log']['frames']} frames)", file=sys.stderr)
        if t.get("signals"):
            s = t["signals"]
            print(f"{PROG} {verb}: time series {s['path']} ({s['channels']} channels)", file=sys.stderr)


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


def output_file(flag: str, path: Path) -> Path:
    """An output file checked before any work: not a directory, in a directory that exists and may be written."""
    from plant.user_files import unwritable

    why = unwritable(path)
    if why is not None:
        raise UsageError(f"{PROG}: {flag} {why}")
    return path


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
    p.add_argument(
        "--workers", type=positive_int("--workers"),
        help="local processes (default: one per core; 1: this process)",
    )  # fmt: skip
    p.add_argument(
        "--scheduler", type=_scheduler, metavar="tcp://HOST:PORT",
        help="run the batch on this Dask scheduler's workers instead (they import this installation)",
    )  # fmt: skip


def executor(args: argparse.Namespace):
    """The executor --scheduler and --workers name (`hil.batch.executor.open_executor`); both given is refused:
    a Dask cluster has the workers it has."""
    import os

    from hil.batch.executor import open_executor

    if args.scheduler and args.workers is not None:
        raise UsageError(f"{PROG}: --workers sizes a local pool; with --scheduler the cluster's workers run the "
                         "batch: give one of them")  # fmt: skip
    return open_executor(args.scheduler, args.workers or os.cpu_count() or 1)


def retry_note(task, why: str) -> None:
    """A batch's failed task, before it runs once more."""
    print(f"{PROG}: warning: {task.label} failed ({why}); running it once more", file=sys.stderr)
