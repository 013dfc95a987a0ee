"""`shuttle-hil replay`: a recorded lockstep log into a fresh VCU, compared bit for bit (exit 4 if not)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hil.cli import options
from hil.cli.main import EXIT_MISMATCH, EXIT_OK, PROG, UsageError


def register(sub) -> None:
    from plant.split import IDLE_LOSS, STRATEGIES

    p = options.command(
        sub,
        "replay",
        run,
        "feed a recorded lockstep log to a fresh VCU and check that it sends the recorded frames bit for bit",
        "replay out/run.log",
    )
    p.add_argument("log", type=Path, help="a bus log (.log, .asc, .blf) of a lockstep run")
    p.add_argument("--strategy", choices=STRATEGIES, help="default: the one the log's VCU_STATUS reports")
    options.add_firmware(p)
    p.add_argument("--idle-loss", default="paper", choices=IDLE_LOSS, help="convention of the gamma tables")
    options.add_vehicle(p)
    p.add_argument(
        "--secoc", type=Path, metavar="KEYFILE",
        help="the keys of a log of the CAN FD bus with SecOC (a log of the FD bus is replayed on it: read from the "
        "log)",
    )  # fmt: skip
    options.add_json(p)


def run(args: argparse.Namespace) -> int:

    from firmware_model.config import STRATEGY_NAMES
    from firmware_model.secoc_port import FdBus
    from hil.bench.log_read import read_log
    from hil.bench.replay import recorded_bus, recorded_strategy, replay
    from hil.bench.secoc_keys import load_keys
    from hil.ecu.fixed_controller import make_vcu

    params = options.params(args)
    frames, torn = read_log(args.log)
    fd, authenticated = recorded_bus(frames)
    if authenticated and args.secoc is None:
        raise UsageError(f"{PROG} replay: {args.log} is of the CAN FD bus with SecOC: give its keys, --secoc KEYFILE")
    if args.secoc is not None and not authenticated:
        raise UsageError(f"{PROG} replay: --secoc: {args.log} has no authenticated frame (a log of "
                         f"{'the FD bus without SecOC' if fd else 'the classical bus'})")  # fmt: skip
    bus = FdBus(load_keys(args.secoc) if args.secoc is not None else None) if fd else None
    strategy = args.strategy
    if strategy is None:
        index = recorded_strategy(frames)
        if index is None or not 0 <= index < len(STRATEGY_NAMES):
            raise UsageError(f"{PROG} replay: {args.log} has no VCU_STATUS to take the strategy from (give --strategy)")
        strategy = STRATEGY_NAMES[index]
    vcu = make_vcu(args.controller, strategy, args.idle_loss, params, None)
    report = replay(frames, vcu, fd=bus)
    same = not report.mismatches and report.missing == 0
    if args.json:
        options.print_json({"strategy": strategy, **report._asdict(), "torn": torn, "identical": same}, "replay")
    else:
        verdict = "identical" if same else f"{len(report.mismatches)}+ differ, {report.missing} missing"
        print(
            f"replay of {args.log}: {report.steps} steps, strategy '{strategy}', controller '{args.controller}': "
            f"{report.frames_compared} VCU frames compared, {verdict}"
            + (f"; the last {report.unanswered} ticks went unanswered (the VCU was lost)" if report.unanswered else "")
            + ("; the log ends before the run's end (no HIL_TICK END)" if report.cut else "")
        )
        if torn is not None:
            print(f"  {args.log}: {torn}: read up to its last whole frame (a writer killed before it closed the log)")
        for m in report.mismatches[:5]:
            print(f"  frame {m.index} (step {m.step}): recorded {m.recorded}, replayed {m.replayed}")
    return EXIT_OK if same else EXIT_MISMATCH
