"""`shuttle-hil plant` and `shuttle-hil ecu`: the two halves of the bench, each a node of its own."""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Iterator
from pathlib import Path

from hil.cli import options
from hil.cli.main import EXIT_OK, PROG, UsageError

XCP_CONTROLLERS = ("c", "pil")  # the C application's controllers, which have the XCP slave
NV_MAX_BYTES = 64 * 1024  # far above any build's DTC memory image (firmware_model/c/uds/dtc.h: dtc_nv_t)


def register(sub) -> None:
    from plant.split import IDLE_LOSS, STRATEGIES

    p = options.command(
        sub,
        "plant",
        run_plant,
        "the plant (driver, BMS, inverters, vehicle) as bus nodes, for a VCU in another process or on hardware",
        "plant --interface socketcan --channel vcan0 --cycle manhattan",
    )
    options.add_cycle_args(p)
    options.add_run_args(p)
    options.add_bus_args(p)
    options.add_secoc(p)
    options.add_log(p)
    options.add_signals(p)
    p.add_argument(
        "--peer-timeout", type=options.positive("--peer-timeout"), default=5.0, help="s of silence = VCU lost"
    )
    options.add_json(p)
    options.add_quiet(p, "no progress bar, no summary")

    p = options.command(
        sub,
        "ecu",
        run_ecu,
        "the VCU (Python firmware or compiled C) as a bus node, until the plant ends the run",
        "ecu --interface socketcan --channel vcan0 --strategy vdclink",
    )
    p.add_argument("--strategy", default="vdclink", choices=STRATEGIES, help="the VCU's split strategy")
    options.add_firmware(p)
    p.add_argument("--idle-loss", default="paper", choices=IDLE_LOSS, help="convention of the gamma tables")
    options.add_vehicle(p)
    options.add_bus_args(p)
    options.add_secoc(p)
    p.add_argument(
        "--peer-timeout", type=options.positive("--peer-timeout"), default=5.0, help="s of silence = plant lost"
    )
    p.add_argument(
        "--xcp", action=argparse.BooleanOptionalAction, default=None,
        help="serve a calibration tool on XCP_CMD/XCP_RES (the C and PIL ECUs' slave; the A2L: `a2l`); default: "
        "on for --controller c and pil, which have the slave, off for the Python firmware, which has none",
    )  # fmt: skip
    p.add_argument(
        "--nv", type=Path, metavar="FILE",
        help="the C and PIL ECUs' DTC memory: its non-volatile image (an emulated flash), read at start and written "
        "as it changes, so DTCs outlive the run; default: an empty memory each run",
    )  # fmt: skip
    options.add_quiet(p, "no summary")


def _check_nv_file(path: Path) -> None:
    """`--nv`: a regular file (or a new one's name), since the image is written to a file beside it and renamed
    over it, and small enough to be an image: a device or a large file named by mistake is refused, not replaced."""
    from plant.user_files import RefusedFileError, read_regular, unwritable

    why = unwritable(path)
    if why is None and path.exists():
        try:
            read_regular(path, NV_MAX_BYTES, "a DTC memory image")
        except RefusedFileError as exc:
            why = f"{path}: {exc}"
        except OSError as exc:
            why = f"{path}: {exc.strerror}"
    if why is not None:
        raise UsageError(f"{PROG} ecu: --nv {why}")


def run_plant(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from hil.bench.live import LiveView
    from hil.bench.run import run_plant
    from hil.report import sim_table
    from plant.maps import default_map
    from plant.params import DT_S

    cycle = options.load_cycle(args)
    params = options.params(args)
    lm = default_map(params)
    steps = cycle.steps(DT_S)
    with tqdm(total=steps, desc="plant", unit="step", unit_scale=True, disable=args.quiet or args.json or None) as bar:
        bus, keys = options.bus_config(args), options.secoc_keys(args)
        with _hint_for_the_virtual_bus(bus):
            hil = run_plant(
                cycle, params, lm, args.idle_loss, args.soc0, args.aux_w, bus, args.clock,
                args.log, bar.update, args.peer_timeout, keep_trace=False, log_filters=args.log_filters or (),
                watch=None if bar.disable else LiveView(bar), signals_path=options.signals_path(args, "", 1),
                secoc_keys=keys,
            )  # fmt: skip
    doc = sim_table.as_json({hil.result.strategy: hil.result}) | {"timing": hil.timing}
    if args.json:
        options.print_json(doc, "plant")
    elif not args.quiet:
        r = hil.result
        print(
            f"plant: {r.cycle}, {r.distance_km:.3f} km, VCU strategy '{r.strategy}': {r.energy_kj:.1f} kJ, "
            f"{r.km_per_kwh:.3f} km/kWh; {hil.timing['frames_sent']} frames sent, "
            f"{hil.timing['frames_received']} received; {hil.timing['deadline_misses']} deadline misses"
        )
    options.print_logs([hil.timing], "plant", args.quiet)
    options.print_warnings(doc["warnings"], "plant")
    return EXIT_OK


def run_ecu(args: argparse.Namespace) -> int:

    from hil.bench.run import run_vcu
    from hil.ecu.fixed_controller import make_vcu

    params = options.params(args)
    if args.xcp and args.controller not in XCP_CONTROLLERS:
        raise UsageError(f"{PROG} ecu: --xcp: the {args.controller!r} controller has no XCP slave "
                         f"(--controller {' or '.join(XCP_CONTROLLERS)})")  # fmt: skip
    if args.nv is not None and args.controller not in XCP_CONTROLLERS:
        raise UsageError(f"{PROG} ecu: --nv: the {args.controller!r} controller keeps no DTC memory across runs "
                         f"(--controller {' or '.join(XCP_CONTROLLERS)})")  # fmt: skip
    if args.nv is not None:
        _check_nv_file(args.nv)
    keys = options.secoc_keys(args)
    vcu = make_vcu(args.controller, args.strategy, args.idle_loss, params, None, args.nv)
    bus = options.bus_config(args)
    with _hint_for_the_virtual_bus(bus):
        node = run_vcu(vcu, bus, args.clock, args.peer_timeout, xcp=args.xcp is not False, secoc_keys=keys)
    if not args.quiet:
        xcp = "XCP on" if node.tool_ids else "no XCP"
        misses = f"; {node.misses} deadline misses" if args.clock == "realtime" else ""
        print(
            f"ecu: {node.steps} steps, strategy '{args.strategy}', controller '{args.controller}', {xcp}; "
            f"{node.foreign} frames of other IDs reached the node{misses}"
        )
    return EXIT_OK


@contextlib.contextmanager
def _hint_for_the_virtual_bus(bus) -> Iterator[None]:
    """A lost peer on python-can's virtual bus: that bus joins the nodes of one process only."""
    from hil.bench.clock import PeerLostError

    try:
        yield
    except PeerLostError as exc:
        if bus.resolved().interface != "virtual":
            raise
        raise PeerLostError(
            f"{exc} (the virtual bus joins the nodes of one process only: for two processes give both "
            "--interface socketcan or udp_multicast)"
        ) from None
