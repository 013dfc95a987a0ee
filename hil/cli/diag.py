"""`shuttle-hil diag`: a small workshop tester for the ECU's UDS server (`hil.ecu.uds_client`, udsoncan
underneath): read and clear DTCs, read data identifiers, write the strategy, reset; or write the diagnostic
description file a tester loads."""

from __future__ import annotations

import argparse
import contextlib
import json
from collections.abc import Iterator
from pathlib import Path

from firmware_model.config import STRATEGY_NAMES
from hil.cli import options
from hil.cli.main import EXIT_OK, PROG, UsageError


def register(sub) -> None:
    from plant.split import IDLE_LOSS

    p = options.command(
        sub,
        "diag",
        run_diag,
        "a workshop tester on the ECU's UDS server (ISO 14229 over ISO-TP): read and clear DTCs with their status "
        "and freeze frame, read data identifiers, write the strategy, reset; or write the description file",
        "diag --interface socketcan --channel vcan0 --read-dtc",
    )
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--read-dtc", action="store_true", help="the DTCs (status mask --mask), snapshot and counters")
    what.add_argument("--clear-dtc", nargs="?", const="all", metavar="DTC",
                      help="clear all DTCs, or one (its code as read, e.g. U0111-00)")  # fmt: skip
    what.add_argument("--read-did", nargs="*", metavar="NAME", help="data identifiers by name (none: all)")
    what.add_argument("--write-strategy", choices=STRATEGY_NAMES,
                      help="the split strategy (extended session, unlocked by seed and key, standstill)")  # fmt: skip
    what.add_argument("--reset", action="store_true", help="ECUReset hardReset (extended session, at standstill)")
    what.add_argument("--describe", type=Path, metavar="FILE", help="write the diagnostic description (JSON)")
    p.add_argument("--mask", type=lambda t: int(t, 0), default=0xFF, help="--read-dtc's status mask (default 0xFF)")
    p.add_argument("--description", type=Path, metavar="FILE",
                   help="the ECU's description file (default: the one --vehicle's calibration gives)")  # fmt: skip
    p.add_argument("--kernel-isotp", action="store_true",
                   help="the kernel's ISO-TP sockets on the socketcan channel (modprobe can-isotp) instead of "
                   "can-isotp in Python")  # fmt: skip
    p.add_argument("--idle-loss", default="paper", choices=IDLE_LOSS, help="convention of the gamma tables")
    options.add_vehicle(p)
    options.add_bus_args(p)
    options.add_json(p)


def _calibration(args: argparse.Namespace):
    from plant import gamma_tables, wire_fit
    from plant.maps import default_map

    params = options.params(args)
    lm = default_map(params)
    wire_fit.scales(params, lm)
    return gamma_tables.calibration(params, args.idle_loss, lm)


def _document(args: argparse.Namespace) -> dict:
    from hil.ecu import diag_description

    if args.description is None:
        return diag_description.description(_calibration(args))
    try:
        return diag_description.load(args.description)
    except diag_description.DescriptionError as exc:
        raise UsageError(f"{PROG} diag: --description {exc}") from None


def _dtc_number(doc: dict, code: str) -> int:
    if code == "all":
        return 0xFFFFFF
    for d in doc["dtcs"]:
        if d["code"] == code.upper():
            return d["dtc"]
    raise UsageError(f"{PROG} diag: --clear-dtc: no DTC {code!r} in the description (e.g. {doc['dtcs'][0]['code']})")


def _print_dtcs(rows: list[dict]) -> None:
    if not rows:
        print("no DTC matches the mask")
    for r in rows:
        print(f"{r['dtc']}  status 0x{r['status']:02X} ({', '.join(r['bits'])})  {r['text']}")
        snapshot = ", ".join(f"{k} {v}" for k, v in r["snapshot"].items())
        counters = ", ".join(f"{k} {v}" for k, v in r["extended"].items())
        print(f"    first seen: {snapshot or 'no snapshot'}; {counters}")


@contextlib.contextmanager
def _tester_errors(doc: dict) -> Iterator[None]:
    """udsoncan's exceptions as one line: a refusal (NRC) is bad input, no answer a lost peer."""
    from udsoncan.exceptions import InvalidResponseException, NegativeResponseException, TimeoutException

    from hil.bench.clock import PeerLostError

    try:
        yield
    except NegativeResponseException as exc:
        r = exc.response
        raise UsageError(f"{PROG} diag: the ECU refused {r.service.get_name()}: NRC 0x{r.code:02X} "
                         f"{r.code_name}") from None  # fmt: skip
    except TimeoutException:
        ids = doc["addressing"]
        raise PeerLostError(f"diag: no answer on 0x{ids['response_id']:03X} to a request on "
                            f"0x{ids['request_id']:03X} (is the ECU on this bus?)") from None  # fmt: skip
    except InvalidResponseException as exc:
        raise UsageError(f"{PROG} diag: the ECU's answer does not parse: {exc}") from None


def run_diag(args: argparse.Namespace) -> int:
    from hil.ecu import diag_description, uds_client

    if args.describe is not None:
        options.output_file("--describe", args.describe)
        options.writing("diag", args.describe, lambda: diag_description.write(_calibration(args), args.describe))
        if not args.json:
            print(f"{args.describe}: the diagnostic description")
        return EXIT_OK
    doc = _document(args)
    names = {d["name"] for d in doc["dids"]}
    unknown = sorted(set(args.read_did or ()) - names)
    if unknown:
        raise UsageError(f"{PROG} diag: --read-did: no data identifier {unknown[0]!r} "
                         f"(choose from {', '.join(sorted(names))})")  # fmt: skip
    group = _dtc_number(doc, args.clear_dtc) if args.clear_dtc is not None else None
    result: object
    with _tester_errors(doc), uds_client.connect(doc, options.bus_config(args), args.kernel_isotp) as c:
        if args.read_dtc:
            result = uds_client.read_dtcs(c, doc, args.mask)
        elif group is not None:
            c.clear_dtc(group)
            result = {"cleared": args.clear_dtc}
        elif args.read_did is not None:
            result = uds_client.read_dids(c, doc, args.read_did)
        elif args.write_strategy is not None:
            uds_client.write_did(c, doc, "strategy", STRATEGY_NAMES.index(args.write_strategy))
            result = {"strategy": args.write_strategy}
        else:
            uds_client.hard_reset(c)
            result = {"reset": True}
    if args.json:
        print(json.dumps(result, indent=1))
    elif args.read_dtc:
        _print_dtcs(result)  # type: ignore[arg-type]
    else:
        for k, v in result.items():  # type: ignore[union-attr]
            print(f"{k}: {v}")
    return EXIT_OK
