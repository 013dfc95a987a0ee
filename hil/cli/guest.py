"""`shuttle-hil vcan-guest`: a command in a Linux guest whose kernel has SocketCAN (vcan0, vcan1)."""

from __future__ import annotations

import argparse
import sys

from hil.cli import options
from hil.cli.main import EXIT_GUEST, PROG, UsageError


def register(sub) -> None:
    p = options.command(
        sub,
        "vcan-guest",
        run,
        "run a command in a QEMU guest of this machine's root whose kernel has vcan0 and vcan1 (kernel SocketCAN)",
        "vcan-guest -- shuttle-hil compare --interface socketcan --channel vcan0 --duration 30",
    )
    p.add_argument("--timeout", type=options.positive("--timeout"), default=900.0,
                   help="s the command may run in the guest (default 900)")  # fmt: skip
    p.add_argument("--boot-timeout", type=options.positive("--boot-timeout"), default=180.0,
                   help="s the guest may take to boot (default 180)")  # fmt: skip
    p.add_argument("--memory-mb", type=int, default=4096, help="guest memory (default 4096)")
    p.add_argument("--cpus", type=options.positive_int("--cpus"), default=2, help="guest processors (default 2)")
    p.add_argument("cmd", nargs=argparse.REMAINDER, help="the command and its arguments (after --)")


def run(args: argparse.Namespace) -> int:
    from hil.bench import guest

    cmd = args.cmd[1:] if args.cmd[:1] == ["--"] else args.cmd
    if not cmd:
        raise UsageError(f"{PROG} vcan-guest: give the command to run, e.g. {PROG} vcan-guest -- ip link show vcan0")
    if args.memory_mb < 256:
        raise UsageError(f"{PROG} vcan-guest: --memory-mb must be at least 256, got {args.memory_mb}")
    try:
        done = guest.run(
            cmd, timeout_s=args.timeout, boot_timeout_s=args.boot_timeout, memory_mb=args.memory_mb, cpus=args.cpus
        )
    except guest.GuestUnavailableError as exc:
        raise UsageError(f"{PROG} vcan-guest: {exc}") from None
    except guest.GuestError as exc:  # the boot's last console lines first, then the one line that says what failed
        print("".join(f"  console: {line}\n" for line in exc.console), end="", file=sys.stderr)
        print(f"{PROG} vcan-guest: {exc}", file=sys.stderr)
        return EXIT_GUEST
    if args.verbose:
        print(f"{PROG} vcan-guest: booted in {done.boot_s:.1f} s; exit status {done.returncode}", file=sys.stderr)
    return done.returncode
