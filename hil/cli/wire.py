"""`shuttle-hil dbc-report` and `shuttle-hil codegen`: the wire protocol, from the DBC."""

from __future__ import annotations

import argparse

from hil.cli import options
from hil.cli.main import EXIT_OK


def register(sub) -> None:
    p = options.command(sub, "dbc-report", run_dbc_report, "messages of the DBC and the bus load", "dbc-report --fd")
    p.add_argument("--fd", action="store_true",
                   help="the CAN FD bus (dbc/shuttle_fd.dbc: the secured messages as FD frames with SecOC), at the "
                   "DBC's two bit rates, beside the classical bus's load")  # fmt: skip
    options.add_json(p)

    p = options.command(
        sub,
        "codegen",
        run_codegen,
        "write the ECU's wire C (pack/unpack, E2E) generated from the DBC",
        "codegen --out out/c",
    )
    options.add_out(p)


def run_dbc_report(args: argparse.Namespace) -> int:
    from dbc import busload, fd

    db = fd.database() if args.fd else None
    classical = busload.total_load_pct()
    if args.json:
        rows = [r._asdict() for r in busload.rows(db)]
        doc = {"bitrate": busload.BITRATE, "data_bitrate": busload.DATA_BITRATE if args.fd else None, "fd": args.fd,
               "messages": rows, "load_pct": busload.total_load_pct(db), "classical_load_pct": classical}  # fmt: skip
        options.print_json(doc, "dbc-report")
    else:
        print(busload.report(db))
        if args.fd:
            print(f"the classical bus at {busload.BITRATE // 1000} kbit/s, without SecOC: {classical:.2f} %")
    return EXIT_OK


def run_codegen(args: argparse.Namespace) -> int:
    from dbc.codegen import write_c

    paths = options.writing("codegen", args.out, lambda: write_c(args.out))
    if not args.quiet:
        print("\n".join(map(str, paths)))
    return EXIT_OK
