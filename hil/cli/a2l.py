"""`shuttle-hil a2l`: the ECU's A2L for a vehicle (`hil.ecu.a2l`), for a calibration tool on its XCP slave."""

from __future__ import annotations

import argparse
from pathlib import Path

from hil.cli import options
from hil.cli.main import EXIT_OK


def register(sub) -> None:
    from plant.split import IDLE_LOSS

    p = options.command(
        sub,
        "a2l",
        run_a2l,
        "write the A2L (ASAM MCD-2 MC) of the vehicle's ECU: its calibration page, measurements, conversions and "
        "XCP on CAN, for CANape, INCA or pyxcp with pya2ldb",
        "a2l --vehicle orion-bus --out out/orion-bus.a2l",
    )
    p.add_argument("--out", type=Path, required=True, metavar="FILE", help="the A2L file to write")
    p.add_argument("--idle-loss", default="paper", choices=IDLE_LOSS, help="convention of the gamma tables")
    options.add_vehicle(p)
    options.add_quiet(p, "print nothing on success")


def run_a2l(args: argparse.Namespace) -> int:
    from firmware_model.render import xcp_ids
    from hil.ecu.a2l import a2l_text
    from plant import gamma_tables, wire_fit
    from plant.maps import default_map

    options.output_file("--out", args.out)
    params = options.params(args)
    lm = default_map(params)
    wire_fit.scales(params, lm)  # a vehicle its wire cannot carry is refused here, as by every other verb
    cal = gamma_tables.calibration(params, args.idle_loss, lm)
    options.writing("a2l", args.out, lambda: args.out.write_text(a2l_text(cal), encoding="latin-1"))
    if not args.quiet:
        ids = xcp_ids(cal)
        print(f"{args.out}: module {ids['a2l_name']}, EPK {ids['epk']} (the ECU built with calibration "
              f"{cal.source_hash})")  # fmt: skip
    return EXIT_OK
