"""The `shuttle-hil` command: the verbs in order, the exit codes (`EXIT_MEANINGS`, printed by `--help`)."""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import signal
import sys
import threading
from collections.abc import Sequence

from hil.bench import signals
from hil.bench.signals import Terminated

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_BAD_INPUT = 2
EXIT_PEER_LOST = 3
EXIT_MISMATCH = 4
EXIT_VIOLATION = 5
EXIT_GUEST = 6
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143  # 128 + SIGTERM, as a shell reports it
# what each exit code means: `--help`'s epilog and the documentation's exit-code page are made from it
EXIT_MEANINGS = {
    EXIT_OK: "success",
    EXIT_INTERNAL: "internal error (a bug; --debug or SHUTTLE_HIL_DEBUG=1 shows the traceback)",
    EXIT_BAD_INPUT: "bad input (a flag, a file, a value, a bus that cannot be opened, a log that cannot be written, a "
    "missing tool), with a one-line message on stderr",
    EXIT_PEER_LOST: "a peer was lost: the other node of a HIL run fell silent or died, or the Dask scheduler "
    "(--scheduler) could not be reached or went away",
    EXIT_MISMATCH: "a replay did not reproduce the recorded frames",
    EXIT_VIOLATION: "the fault campaign saw a torque command beyond the motor's limits",
    EXIT_GUEST: "the vcan guest did not boot or its command ran past --timeout (`vcan-guest` else exits with its "
    "command's status)",
    EXIT_INTERRUPTED: "interrupted (Ctrl-C, SIGINT), the bus log kept up to that point",
    EXIT_TERMINATED: "terminated (SIGTERM), the bus log kept up to that point",
}
DESCRIPTION = (
    "The traction controller of a four-motor electric bus and its CAN HIL bench: offline runs, the HIL's nodes, "
    "logs and replay, the fault campaign, sweeps, the report, the firmware's tables and checks."
)
PROG = "shuttle-hil"
# the modules of hil/cli that add verbs, in the order `--help` lists them; each has `register(subparsers)`
VERB_MODULES = (
    "sim",
    "compare",
    "nodes",
    "replay",
    "faults",
    "sweep",
    "report",
    "design",
    "wire",
    "firmware",
    "a2l",
    "diag",
    "secoc",
    "fit_motor",
    "vehicle",
    "guest",
)


class UsageError(Exception):
    """Bad input from the user; printed as one line, exit 2."""


TERMINATION_GRACE_S = 15.0  # what the `finally` blocks may take after SIGTERM before the process ends anyway


def _terminated(signum, frame) -> None:
    """Raise Terminated, and make sure the process ends even if the exception is lost (raised inside a
    finaliser, say) or the clean-up hangs: after TERMINATION_GRACE_S it exits 143 at once."""

    def end_now() -> None:
        print(f"{PROG}: terminated (the clean-up took over {TERMINATION_GRACE_S:.0f} s)", file=sys.stderr, flush=True)
        os._exit(EXIT_TERMINATED)

    watchdog = threading.Timer(TERMINATION_GRACE_S, end_now)
    watchdog.daemon = True
    watchdog.start()
    signals.terminate()


def version() -> str:
    """The installed distribution's version (the provenance the report and --version show)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as installed

    try:
        return installed("shuttle-hil")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown (not installed)"


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Every option's default in its help, unless the help says it already or there is none to say."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or action.default in (None, False, argparse.SUPPRESS) or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message} (see --help)")


def build_parser() -> argparse.ArgumentParser:
    epilog = "exit codes:\n" + "\n".join(f"  {code:<4d} {meaning}" for code, meaning in EXIT_MEANINGS.items())
    parser = _Parser(prog=PROG, description=DESCRIPTION, epilog=epilog, formatter_class=HelpFormatter)
    parser.add_argument("--version", action="version", version=f"{PROG} {version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in VERB_MODULES:  # imported here: each verb module imports this one for the exit codes
        importlib.import_module(f"hil.cli.{name}").register(sub)
    return parser


def add_verbosity(p: argparse.ArgumentParser) -> None:
    """Every verb's -v and --debug (after the verb, as python-can's tools take them)."""
    p.add_argument("-v", "--verbose", action="count", default=0, help="log lines on stderr: -v info, -vv debug")
    p.add_argument("--debug", action="store_true", help="debug log lines, and a bug's full traceback")


LOGGERS = ("hil", "plant", "firmware_model", "dbc", "can")  # this program's packages, and python-can


def _log_to_stderr(verbosity: int) -> logging.Handler | None:
    """-v: info, -vv: debug, of this program and of python-can (whose own tools take -v the same way); the
    handler, which `main` removes when it returns."""
    if verbosity <= 0:
        return None
    level = logging.INFO if verbosity == 1 else logging.DEBUG
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(f"{PROG}: %(levelname)s: %(name)s: %(message)s"))
    for name in LOGGERS:
        logging.getLogger(name).addHandler(handler)
        logging.getLogger(name).setLevel(level)
    return handler


def _said_terminated() -> int:
    print(f"{PROG}: terminated", file=sys.stderr)
    return EXIT_TERMINATED


def _internal(exc: Exception, debug: bool) -> int:
    """A bug: one line, unless the developer asks for the traceback."""
    if debug:
        raise exc
    print(f"{PROG}: internal error: {type(exc).__name__}: {exc} (--debug or SHUTTLE_HIL_DEBUG=1: the traceback)",
          file=sys.stderr)  # fmt: skip
    return EXIT_INTERNAL


def main(argv: Sequence[str] | None = None) -> int:
    from dbc.cbuild import ToolMissingError
    from hil.batch.executor import ClusterError, TaskFailedError
    from hil.bench.bus_config import BusOpenError
    from hil.bench.clock import PeerLostError
    from hil.bench.replay import ReplayError
    from plant.cycle import CycleError

    signals.reset()
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminated) if in_main_thread else None
    debug = bool(os.environ.get("SHUTTLE_HIL_DEBUG"))
    handler = None
    try:
        args = build_parser().parse_args(argv)
        args.command_line = (PROG, *(sys.argv[1:] if argv is None else argv))  # the report's provenance
        debug = debug or args.debug
        handler = _log_to_stderr(2 if args.debug else args.verbose)
        if "SOURCE_DATE_EPOCH" in os.environ:  # checked before numpy's f2py reads it (and fails on a huge one)
            from hil.bench.buslog import start_time_s

            start_time_s()
        return args.func(args)
    except Terminated:
        return _said_terminated()
    except SystemError as exc:  # Ctrl-C or SIGTERM wrapped by a C extension (`signals.interrupted`), or a bug
        if not (signals.interrupted(exc) or signals.terminated()):
            return _internal(exc, debug)
        terminated = signals.terminated() or isinstance(exc.__cause__, Terminated)
        print(f"{PROG}: {'terminated' if terminated else 'interrupted'}", file=sys.stderr)
        return EXIT_TERMINATED if terminated else EXIT_INTERRUPTED
    except (PeerLostError, ClusterError) as exc:
        if signals.terminated():  # what followed a SIGTERM whose exception was lost (`hil.bench.signals`)
            return _said_terminated()
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_PEER_LOST
    except TaskFailedError as exc:  # a batch's task failed twice: named, the batch stopped
        if signals.terminated():  # what followed a SIGTERM whose exception was lost (`hil.bench.signals`)
            return _said_terminated()
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_INTERNAL
    except (UsageError, CycleError, ValueError, BusOpenError, ReplayError, ToolMissingError) as exc:
        if signals.terminated():  # what followed a SIGTERM whose exception was lost (`hil.bench.signals`)
            return _said_terminated()
        text = str(exc)
        print(text if text.startswith(PROG) else f"{PROG}: error: {text}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        if signals.terminated():  # what followed a SIGTERM whose exception was lost (`hil.bench.signals`)
            return _said_terminated()
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader went away (`| head`): nothing left to say to it
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except Exception as exc:  # a bug: one line, unless the developer asks for the traceback
        if signals.terminated():
            return _said_terminated()
        return _internal(exc, debug)
    finally:
        signals.reset()  # the next command (or a library call) in this process starts without it
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        if handler is not None:
            for name in LOGGERS:
                logging.getLogger(name).removeHandler(handler)
                logging.getLogger(name).setLevel(logging.NOTSET)
