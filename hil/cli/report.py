"""`shuttle-hil report`: the HTML report (Table 6 over the HIL, Figs. 5, 11, 15, 16, timing, fault campaign)."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from hil.cli import options
from hil.cli.compare import compare_runs
from hil.cli.main import EXIT_OK, PROG, UsageError

MAX_CAMPAIGN_BYTES = 256 << 20  # a `faults --json` report of the whole matrix is some 100 kB


def register(sub) -> None:
    p = options.command(
        sub,
        "report",
        run,
        "an HTML report with its figures: Table 6 over the HIL, Figs. 5, 11, 15, 16, the bench's timing, the faults",
        "report --out out/report",
    )
    p.add_argument("--out", type=options.directory, required=True, help="output directory (index.html and the PNGs)")
    options.add_cycle_args(p)
    options.add_run_args(p)
    options.add_firmware(p)
    p.add_argument("--realtime", type=options.finite("--realtime"), default=10.0, help="s of a real-time run (0: none)")
    p.add_argument("--faults-json", type=Path, help="a `faults --json` report to show instead of running one")
    p.add_argument(
        "--fault-duration", type=options.finite("--fault-duration"), default=120.0,
        help="s of the cycle the campaign runs",
    )  # fmt: skip
    p.add_argument("--fault-seeds", type=int, default=1, help="seeds per fault (default 1)")
    p.add_argument(
        "--sweep-soc", default="0.1:0.9:0.2",
        help="initial SOCs of the benefit-vs-SOC sweep (offline, float), A,B,... or START:STOP:STEP; 'none': no sweep",
    )  # fmt: skip
    p.add_argument(
        "--sweep-cycles", default="all",
        help="the sweep's cycles beside the report's own: shipped names, comma-separated, or 'all' (default) or "
        "'none' (the report's cycle only); each cut to --duration",
    )  # fmt: skip
    p.add_argument(
        "--pil", type=options.finite("--pil"), default=60.0,
        help="s of the cycle the Cortex-M4 firmware runs in QEMU for its target figures (0: none; default 60)",
    )  # fmt: skip
    options.add_quiet(p, "no progress bar, no list of files")


def run(args: argparse.Namespace) -> int:
    from hil.cli.main import version
    from hil.report import page
    from plant.maps import default_map
    from plant.split import STRATEGIES

    params = options.params(args)
    options.writing("report", args.out, lambda: args.out.mkdir(parents=True, exist_ok=True))  # before the runs
    faults = _read_campaign(args.faults_json) if args.faults_json is not None else None
    cycle = options.load_cycle(args)
    lm = default_map(params)
    hil, offline = compare_runs(
        args, cycle, params, lm, STRATEGIES, args.quiet, None, "lockstep", lambda _: None, keep_trace=True
    )
    realtime = _realtime_samples(args, cycle, params, lm) if args.realtime > 0 else None
    if faults is None and args.fault_duration > 0:
        faults = _campaign(args, cycle, params)
    pil = _pil(args, cycle, params, lm) if args.pil > 0 else None
    sweep_rows = _sweep(args, cycle, params) if args.sweep_soc != "none" else None
    traces = f"the HIL runs, VCU '{args.controller}'"
    inputs = page.ReportInputs(
        hil, offline, traces, realtime, faults, pil, sweep_rows, by_convention(args, cycle, params, offline),
        args.realtime, version(), args.command_line,
    )  # fmt: skip
    paths = options.writing(
        "report", args.out, lambda: page.write(args.out, inputs, params, lm, args.idle_loss == "paper")
    )
    if not args.quiet:
        print("\n".join(map(str, paths)))
    return EXIT_OK


def by_convention(args: argparse.Namespace, cycle, params, offline: dict) -> dict[str, dict]:
    """The offline float runs of both idle-loss conventions (the idle-loss finding): the report's own, and the
    other run here."""
    from plant.simulate import simulate
    from plant.split import IDLE_LOSS, STRATEGIES

    def runs(idle_loss: str) -> dict:
        return {s: simulate(cycle, s, idle_loss, args.soc0, args.aux_w, params, keep_trace=False) for s in STRATEGIES}

    return {c: offline if c == args.idle_loss else runs(c) for c in IDLE_LOSS}


def _sweep(args: argparse.Namespace, cycle, params) -> list[dict]:
    """The benefit against the initial SOC at this run's load, resistance and convention (`hil.batch.sweep`), on
    the report's cycle and the --sweep-cycles."""
    from tqdm import tqdm

    from hil.batch import sweep
    from hil.batch.executor import Executor
    from hil.cli.sweep import names, numbers
    from plant import cycle as cycles
    from plant.split import STRATEGIES

    aux_w = params.auxiliary.power_w if args.aux_w is None else args.aux_w
    r_mohm = params.battery.internal_resistance_ohm * 1e3
    shipped = tuple(cycles.SHIPPED)
    others = shipped if args.sweep_cycles == "all" else () if args.sweep_cycles == "none" else names(
        "--sweep-cycles", args.sweep_cycles, shipped
    )  # fmt: skip
    runs = {cycle.name: cycle} | {n: cycles.load_shipped(n).truncated(args.duration) for n in others if n != cycle.name}
    grid = sweep.Grid({params.name: params}, runs, numbers("--sweep-soc", args.sweep_soc), [aux_w], [r_mohm],
                      [args.idle_loss], ["float"], STRATEGIES)  # fmt: skip
    with tqdm(total=len(grid.points()), desc="sweep", unit="run", disable=True if args.quiet else None) as bar:
        return sweep.run(grid, Executor(os.cpu_count() or 1), bar.update)


def _read_campaign(path: Path) -> dict:
    """A `faults --json` report, checked row by row."""
    from hil.report import campaign_table
    from plant.user_files import read_regular

    try:
        faults = json.loads(read_regular(path, MAX_CAMPAIGN_BYTES, "a campaign report"))
        campaign_table.check(faults)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise UsageError(f"{PROG} report: cannot read the campaign JSON {path}: {exc}") from None
    return faults


def _realtime_samples(args: argparse.Namespace, cycle, params, lm):
    """The timing samples of a real-time vdclink run over the first --realtime seconds."""

    from hil.bench.run import run_in_process
    from hil.ecu.fixed_controller import make_vcu

    vcu = make_vcu(args.controller, "vdclink", args.idle_loss, params, lm)
    rt = run_in_process(
        cycle.truncated(args.realtime), "vdclink", vcu, args.controller, params, lm, args.idle_loss,
        args.soc0, args.aux_w, clock="realtime",
    )  # fmt: skip (its trace kept: a streamed run keeps no timing samples for the figure)
    return rt.samples


def _pil(args: argparse.Namespace, cycle, params, lm) -> dict | str:
    """The firmware's target figures over the first --pil seconds; without QEMU or the cross compiler, why not
    (the report says so, and so does stderr)."""
    import sys

    from tqdm import tqdm

    from dbc.cbuild import ToolMissingError
    from hil.ecu import target_figures
    from plant.params import DT_S

    short = cycle.truncated(args.pil)
    try:
        with tqdm(total=short.steps(DT_S), desc="PIL", unit="step", unit_scale=True,
                  disable=True if args.quiet else None) as bar:  # fmt: skip
            return target_figures.measure(short, "vdclink", params, lm, args.soc0, bar.update)
    except ToolMissingError as exc:
        print(f"{PROG} report: warning: no PIL figures: {exc}", file=sys.stderr)
        return str(exc)


def _campaign(args: argparse.Namespace, cycle, params) -> dict:
    """The fault campaign over the first --fault-duration seconds, one process per core."""
    from tqdm import tqdm

    from hil.batch.executor import Executor
    from hil.faults import campaign

    short = cycle.truncated(args.fault_duration)
    scenarios = campaign.matrix(short, args.fault_seeds, params=params)
    with tqdm(total=len(scenarios), desc="faults", unit="run", disable=True if args.quiet else None) as bar:
        return campaign.campaign(short, scenarios, Executor(os.cpu_count() or 1), bar.update, params=params)
