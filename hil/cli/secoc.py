"""`shuttle-hil secoc-keys`: a SecOC key file of fresh random keys, one per sender (`hil.bench.secoc_keys`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hil.cli import options
from hil.cli.main import EXIT_OK, PROG


def register(sub) -> None:
    p = options.command(
        sub,
        "secoc-keys",
        run_secoc_keys,
        "write a SecOC key file: a fresh AES-128 key (the OS's random source) for each sender of secured messages, "
        "mode 0600, for --fd --secoc KEYFILE; an existing file is not overwritten",
        "secoc-keys --out keys.toml",
    )
    p.add_argument("--out", type=Path, required=True, metavar="FILE", help="the key file to create")
    options.add_quiet(p, "print nothing on success")


def run_secoc_keys(args: argparse.Namespace) -> int:
    from hil.bench.secoc_keys import new_key_file

    keys = new_key_file(args.out)
    if not args.quiet:
        print(f"{PROG} secoc-keys: {args.out}: keys of {', '.join(keys)} (keep it secret: mode 0600)")
    return EXIT_OK
