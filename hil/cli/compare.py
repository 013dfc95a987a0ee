"""`shuttle-hil compare`: the three strategies over the CAN HIL, beside the offline float run and the paper."""

from __future__ import annotations

import argparse
import os
import sys

from hil.bench.guest import GUEST_ENV
from hil.cli import options
from hil.cli.main import EXIT_OK, PROG


def register(sub) -> None:
    from plant.split import STRATEGIES

    p = options.command(
        sub,
        "compare",
        run,
        "the three strategies over the CAN HIL (plant and VCU nodes), beside the offline float run and the paper",
        "compare --cycle manhattan --soc0 0.20",
    )
    options.add_cycle_args(p)
    options.add_run_args(p)
    p.add_argument("--strategy", default="all", choices=(*STRATEGIES, "all"), help="the split strategy, or all three")
    options.add_firmware(p)
    options.add_bus_args(p)
    options.add_log(p)
    options.add_signals(p)
    options.add_secoc(p)
    options.add_json(p)
    options.add_quiet(p, "no progress bar, no bus log lines")


def run(args: argparse.Namespace) -> int:
    from hil.report import compare_table
    from plant.maps import default_map
    from plant.split import STRATEGIES

    cycle = options.load_cycle(args)
    params = options.params(args)
    lm = default_map(params)
    names = STRATEGIES if args.strategy == "all" else (args.strategy,)
    args.secoc_keys = options.secoc_keys(args)
    hil, offline = compare_runs(
        args, cycle, params, lm, names, args.quiet or args.json, options.bus_config(args), args.clock,
        lambda name: options.log_path(args, name, len(names)),
    )  # fmt: skip
    doc = compare_table.as_compare_json(hil, offline)
    if args.json:
        options.print_json(doc, "compare")
    else:
        print(compare_table.table(hil, offline))
    options.print_logs([h.timing for h in hil.values()], "compare", args.quiet)
    options.print_warnings(doc["warnings"], "compare")
    if args.clock == "realtime" and os.environ.get(GUEST_ENV):
        print(f"{PROG} compare: note: timed in an emulated (TCG) guest: the timing is not judged", file=sys.stderr)
    return EXIT_OK


def compare_runs(
    args: argparse.Namespace, cycle, params, lm, names: tuple[str, ...], quiet: bool, bus, clock, logs,
    keep_trace: bool = False,
):  # fmt: skip
    """The HIL run and the offline float run of each strategy: ({name: HilResult}, {name: SimResult}).

    `logs(strategy)` is the bus log's path for that run, or None; the HIL runs keep their traces with
    `keep_trace` (the offline runs never do: only their figures are compared)."""

    from tqdm import tqdm

    from hil.bench.live import LiveView
    from hil.bench.run import run_in_process
    from hil.ecu.fixed_controller import make_vcu
    from plant.params import DT_S
    from plant.simulate import simulate

    steps = cycle.steps(DT_S)
    filters = getattr(args, "log_filters", None) or ()  # the report's runs have no --filter
    signals = {name: options.signals_path(args, name, len(names)) for name in names}  # checked before any run
    hil, offline = {}, {}
    with tqdm(
        total=steps * len(names), desc="HIL", unit="step", unit_scale=True, disable=True if quiet else None
    ) as bar:
        for name in names:
            vcu = make_vcu(args.controller, name, args.idle_loss, params, lm)
            hil[name] = run_in_process(
                cycle, name, vcu, args.controller, params, lm, args.idle_loss, args.soc0, args.aux_w,
                bus, clock, logs(name), bar.update, keep_trace=keep_trace, log_filters=filters,
                watch=None if bar.disable else LiveView(bar), signals_path=signals[name],
                secoc_keys=getattr(args, "secoc_keys", None),
            )  # fmt: skip
            offline[name] = simulate(cycle, name, args.idle_loss, args.soc0, args.aux_w, params, lm, keep_trace=False)
    return hil, offline
