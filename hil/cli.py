"""The `shuttle-hil` command.

Exit codes: 0 success; 1 internal error (a bug; SHUTTLE_HIL_DEBUG=1 shows the
traceback); 2 bad input (flag, file, value, a bus that cannot be opened), with a one-line
message; 3 the other node of a HIL run fell silent or died; 4 a replay did not
reproduce the recorded frames; 5 the fault campaign saw a torque command beyond its
limits; 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_BAD_INPUT = 2
EXIT_PEER_LOST = 3
EXIT_MISMATCH = 4
EXIT_VIOLATION = 5
EXIT_INTERRUPTED = 130
PROG = "shuttle-hil"
T = TypeVar("T")


class UsageError(Exception):
    """Bad input from the user; printed as one line, exit 2."""


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message} (see --help)")


def _finite(kind: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} must be a number, got '{text}'") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{kind} must be finite, got '{text}'")
        return value

    return parse


def _add_cycle_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cycle", default="manhattan", help="shipped cycle name (default: manhattan)")
    p.add_argument("--cycle-file", type=Path, help="CSV with header time_s,speed_kmh (overrides --cycle)")
    p.add_argument("--duration", type=_finite("--duration"), help="run only the first S seconds")


def _load_cycle(args: argparse.Namespace):
    from plant import cycle

    c = cycle.load_file(args.cycle_file) if args.cycle_file else cycle.load_shipped(args.cycle)
    return c.truncated(args.duration)


def _params(args: argparse.Namespace):
    import dataclasses

    from plant.params import DEFAULT

    if getattr(args, "battery_r_mohm", None) is None:
        return DEFAULT
    if not args.battery_r_mohm > 0:
        raise UsageError(f"{PROG}: --battery-r-mohm must be positive, got {args.battery_r_mohm}")
    battery = dataclasses.replace(DEFAULT.battery, internal_resistance_ohm=args.battery_r_mohm / 1e3)
    return dataclasses.replace(DEFAULT, battery=battery)


def cmd_sim(args: argparse.Namespace) -> int:
    import tempfile

    from tqdm import tqdm

    from hil import sim_report
    from hil.fixed_controller import make_controller
    from plant.maps import default_map
    from plant.simulate import simulate
    from plant.split import STRATEGIES

    cycle = _load_cycle(args)
    params = _params(args)
    names = STRATEGIES if args.strategy == "all" else (args.strategy,)
    lm = default_map(params)
    results = {}
    with tempfile.TemporaryDirectory(prefix="shuttle-hil-vcu-") as build_dir:
        for name in tqdm(names, desc="sim", unit="strategy", disable=True if args.quiet or args.json else None):
            ctrl = make_controller(args.controller, name, args.idle_loss, params, lm, Path(build_dir) / name)
            results[name] = simulate(cycle, name, args.idle_loss, args.soc0, args.aux_w, params, lm, ctrl)
    if args.json:
        print(json.dumps(sim_report.as_json(results), indent=2))
    else:
        print(sim_report.table(results))
    for warning in sim_report.as_json(results)["warnings"]:
        print(f"{PROG} sim: warning: {warning}", file=sys.stderr)
    return EXIT_OK


def _bus_config(args: argparse.Namespace):
    from hil.run import BusConfig

    return BusConfig(args.interface, args.channel, args.bitrate)


def _compare_runs(args: argparse.Namespace, cycle, params, lm, names: tuple[str, ...], quiet: bool, bus, clock, logs):
    """The HIL run and the offline float run of each strategy: ({name: HilResult}, {name: SimResult}).

    `logs(strategy)` is the bus log's path for that run, or None."""
    import tempfile

    from tqdm import tqdm

    from hil.fixed_controller import make_vcu
    from hil.run import run_in_process
    from plant.params import DT_S
    from plant.simulate import simulate

    steps = cycle.steps(DT_S)
    hil, offline = {}, {}
    with (
        tempfile.TemporaryDirectory(prefix="shuttle-hil-vcu-") as build_dir,
        tqdm(
            total=steps * len(names), desc="HIL", unit="step", unit_scale=True, disable=True if quiet else None
        ) as bar,
    ):
        for name in names:
            vcu = make_vcu(args.controller, name, args.idle_loss, params, lm, Path(build_dir) / name)
            hil[name] = run_in_process(
                cycle, name, vcu, args.controller, params, lm, args.idle_loss, args.soc0, args.aux_w,
                bus, clock, logs(name), bar.update,
            )  # fmt: skip
            offline[name] = simulate(cycle, name, args.idle_loss, args.soc0, args.aux_w, params, lm)
    return hil, offline


def cmd_compare(args: argparse.Namespace) -> int:
    from hil import compare_report
    from plant.maps import default_map
    from plant.split import STRATEGIES

    cycle = _load_cycle(args)
    params = _params(args)
    lm = default_map(params)
    names = STRATEGIES if args.strategy == "all" else (args.strategy,)
    hil, offline = _compare_runs(
        args, cycle, params, lm, names, args.quiet or args.json, _bus_config(args), args.clock,
        lambda name: _log_path(args, name, len(names)),
    )  # fmt: skip
    if args.json:
        print(json.dumps(compare_report.as_compare_json(hil, offline), indent=2))
    else:
        print(compare_report.table(hil, offline))
    return EXIT_OK


def cmd_plant(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from hil import sim_report
    from hil.run import run_plant
    from plant.maps import default_map
    from plant.params import DT_S

    cycle = _load_cycle(args)
    params = _params(args)
    lm = default_map(params)
    steps = cycle.steps(DT_S)
    with tqdm(total=steps, desc="plant", unit="step", unit_scale=True, disable=args.quiet or args.json or None) as bar:
        hil = run_plant(
            cycle, params, lm, args.idle_loss, args.soc0, args.aux_w, _bus_config(args), args.clock, args.log,
            bar.update, args.peer_timeout,
        )  # fmt: skip
    doc = sim_report.as_json({hil.result.strategy: hil.result}) | {"timing": hil.timing}
    if args.json:
        print(json.dumps(doc, indent=2))
    elif not args.quiet:
        r = hil.result
        print(
            f"plant: {r.cycle}, {r.distance_km:.3f} km, VCU strategy '{r.strategy}': {r.energy_kj:.1f} kJ, "
            f"{r.km_per_kwh:.3f} km/kWh; {hil.timing['frames_sent']} frames sent, "
            f"{hil.timing['frames_received']} received"
        )
    return EXIT_OK


def cmd_ecu(args: argparse.Namespace) -> int:
    import tempfile

    from hil.fixed_controller import make_vcu
    from hil.run import run_vcu
    from plant.maps import default_map

    params = _params(args)
    with tempfile.TemporaryDirectory(prefix="shuttle-hil-vcu-") as build_dir:
        vcu = make_vcu(args.controller, args.strategy, args.idle_loss, params, default_map(params), Path(build_dir))
        steps = run_vcu(vcu, _bus_config(args), args.clock, args.peer_timeout)
    if not args.quiet:
        print(f"ecu: {steps} steps, strategy '{args.strategy}', controller '{args.controller}'")
    return EXIT_OK


def cmd_replay(args: argparse.Namespace) -> int:
    import tempfile

    from firmware_model.config import STRATEGY_NAMES
    from hil.fixed_controller import make_vcu
    from hil.replay import read_log, recorded_strategy, replay
    from plant.maps import default_map
    from plant.params import DEFAULT

    frames = read_log(args.log)
    strategy = args.strategy
    if strategy is None:
        index = recorded_strategy(frames)
        if index is None or not 0 <= index < len(STRATEGY_NAMES):
            raise UsageError(f"{PROG} replay: {args.log} has no VCU_STATUS to take the strategy from (give --strategy)")
        strategy = STRATEGY_NAMES[index]
    with tempfile.TemporaryDirectory(prefix="shuttle-hil-vcu-") as build_dir:
        vcu = make_vcu(args.controller, strategy, args.idle_loss, DEFAULT, default_map(DEFAULT), Path(build_dir))
        report = replay(frames, vcu)
    same = not report.mismatches and report.missing == 0
    if args.json:
        print(json.dumps({"strategy": strategy, **report._asdict(), "identical": same}, indent=2, default=list))
    else:
        verdict = "identical" if same else f"{len(report.mismatches)}+ differ, {report.missing} missing"
        print(
            f"replay of {args.log}: {report.steps} steps, strategy '{strategy}', controller '{args.controller}': "
            f"{report.frames_compared} VCU frames compared, {verdict}"
        )
        for m in report.mismatches[:5]:
            print(f"  frame {m.index} (step {m.step}): recorded {m.recorded}, replayed {m.replayed}")
    return EXIT_OK if same else EXIT_MISMATCH


def _log_path(args: argparse.Namespace, strategy: str, runs: int) -> Path | None:
    """--log FILE; with several strategies, one file each: FILE's stem + '-' + strategy."""
    from hil.buslog import FORMATS

    if args.log is None:
        return None
    if args.log.suffix.lower() not in FORMATS:
        raise UsageError(f"{PROG}: --log {args.log}: the suffix must be one of {', '.join(FORMATS)}")
    if runs == 1:
        return args.log
    return args.log.with_name(f"{args.log.stem}-{strategy}{args.log.suffix}")


def cmd_sizing(args: argparse.Namespace) -> int:
    from plant import sizing
    from plant.params import DEFAULT

    out = []
    for title, rows in (("Table 3: vehicle", sizing.table3(DEFAULT)), ("Table 4: per unit", sizing.table4(DEFAULT))):
        out.append({"table": title, "rows": [r.__dict__ for r in rows]})
    if args.json:
        print(json.dumps({"tables": out, "driveline": sizing.driveline_lines(DEFAULT)}, indent=2))
        return EXIT_OK
    for table in out:
        print(table["table"])
        print(f"  {'requirement':<28}{'':3}{'quantity':<10}{'unit':<5}{'paper':>9}{'model':>9}{'error':>8}")
        for r in table["rows"]:
            err = 100 * (r["model"] / r["paper"] - 1)
            note = f"  ({r['note']})" if r["note"] else ""
            print(
                f"  {r['requirement']:<28}{r['allocation']:<3}{r['quantity']:<10}{r['unit']:<5}"
                f"{r['paper']:>9.1f}{r['model']:>9.1f}{err:>7.1f}%{note}"
            )
        print()
    print("\n".join(sizing.driveline_lines(DEFAULT)))
    return EXIT_OK


def cmd_maps(args: argparse.Namespace) -> int:
    import numpy as np

    from hil import figures
    from plant.efficiency_maps import GAMMA_V_DC, efficiency_maps, gamma_maps
    from plant.maps import default_map
    from plant.params import DEFAULT

    out: Path = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"{PROG} maps: cannot create {out}: {exc.strerror}") from None
    maps = efficiency_maps(DEFAULT)
    speed, demand, gamma = gamma_maps(DEFAULT, default_map(DEFAULT), args.idle_loss == "paper")
    np.savez_compressed(
        out / "maps.npz",
        speed_rpm=maps.speed_rpm,
        torque_nm=maps.torque_nm,
        v_dc=maps.v_dc,
        efficiency=maps.efficiency,
        p_cu_w=maps.p_cu_w,
        p_fe_w=maps.p_fe_w,
        torque_limit_nm=maps.torque_limit_nm,
        gamma_speed_rpm=speed,
        gamma_demand_wheel_nm=demand,
        gamma_v_dc=np.array(GAMMA_V_DC),
        gamma_opt=gamma,
    )
    figures.efficiency_figure(maps, (75.0, 105.0), out / "fig5_efficiency.png")
    figures.gamma_figure(
        speed, demand, gamma, GAMMA_V_DC, f"gamma_opt, idle loss '{args.idle_loss}'", out / "fig11_gamma_opt.png"
    )
    if not args.quiet:
        for name in ("maps.npz", "fig5_efficiency.png", "fig11_gamma_opt.png"):
            print(out / name)
    return EXIT_OK


def cmd_fit_motor(args: argparse.Namespace) -> int:
    from plant import motor_fit
    from plant.params import DEFAULT

    shipped, refit = motor_fit.evaluate(DEFAULT.motor), motor_fit.fit(DEFAULT.motor)
    if args.json:
        print(json.dumps({"shipped": shipped.as_json(), "refit": refit.as_json()}, indent=2))
        return EXIT_OK
    print("shipped parameters (plant/params.py):")
    print("\n".join(shipped.lines()[1:]))
    print("\nrefit from them:")
    print("\n".join(refit.lines()))
    return EXIT_OK


def cmd_dbc_report(args: argparse.Namespace) -> int:
    from dbc import busload

    if args.json:
        rows = [r._asdict() for r in busload.rows()]
        print(
            json.dumps({"bitrate": busload.BITRATE, "messages": rows, "load_pct": busload.total_load_pct()}, indent=2)
        )
    else:
        print(busload.report())
    return EXIT_OK


def _writing(command: str, out: Path, write: Callable[[], T]) -> T:
    """Run `write`; a file-system error is the user's: one line naming the directory."""
    try:
        return write()
    except OSError as exc:
        raise UsageError(f"{PROG} {command}: cannot write to {out}: {exc.strerror}") from None


def cmd_codegen(args: argparse.Namespace) -> int:
    from dbc.codegen import write_c

    paths = _writing("codegen", args.out, lambda: write_c(args.out))
    if not args.quiet:
        print("\n".join(map(str, paths)))
    return EXIT_OK


def cmd_tables(args: argparse.Namespace) -> int:
    from firmware_model.render import python_module
    from hil.ecu_c import write_sources
    from plant import gamma_tables, table_cost
    from plant.maps import default_map
    from plant.params import DEFAULT

    lm = default_map(DEFAULT)
    cal = gamma_tables.build(lm, DEFAULT, idle_loss=args.idle_loss)
    paths = _writing("tables", args.out, lambda: write_sources(args.out, cal))
    _writing("tables", args.out, lambda: (args.out / "calibration.py").write_text(python_module(cal)))
    flash = gamma_tables.flash_bytes(cal)
    report: dict = {"source_hash": cal.source_hash, "idle_loss": cal.idle_loss, "format": cal.fmt._asdict()}
    report["flash_bytes"] = {**flash, "total": sum(flash.values())}
    if args.cost:
        from tqdm import tqdm

        quiet = args.quiet or args.json
        with tqdm(
            total=len(table_cost.SWEEP), desc="lookup cost", unit="table", disable=True if quiet else None
        ) as bar:
            costs = table_cost.sweep(lm, args.idle_loss, progress=bar.update)
        report["lookup_cost"] = [c._asdict() | {"fmt": c.fmt._asdict()} for c in costs]
    if args.json:
        print(json.dumps(report, indent=2))
    elif not args.quiet:
        names = ("gamma_tables.h", "vcu.h", "vcu_config.h", "calibration.py")
        print("\n".join(map(str, sorted({*paths, *(args.out / n for n in names)}))))
        print(f"tables (sha256 {cal.source_hash}, idle loss '{cal.idle_loss}'): " + ", ".join(
            f"{k} {v} B" for k, v in report["flash_bytes"].items()))  # fmt: skip
        if args.cost:
            print(table_cost.report(report["lookup_cost"]))
    return EXIT_OK


def cmd_ecu_check(args: argparse.Namespace) -> int:
    from hil import ecu_check
    from hil.ecu_c import write_sources

    sources = _writing("ecu-check", args.out, lambda: write_sources(args.out))
    try:
        sizes = ecu_check.arm_sizes(sources)
        findings = ecu_check.misra_findings(sources)
    except ecu_check.BuildError as exc:
        raise UsageError(f"{PROG} ecu-check: {exc}") from None
    if args.json:
        print(json.dumps({"cortex_m4": [s._asdict() for s in sizes], "misra": findings}, indent=2))
        return EXIT_OK
    print(f"Cortex-M4 ({' '.join(ecu_check.ARM_FLAGS)}):")
    for s in sizes:
        print(f"  {s.name:<16} text {s.text:>6} B  data {s.data:>4} B  bss {s.bss:>4} B")
    print("cppcheck --addon=misra: " + ("no finding" if not findings else ""))
    for rule, where in sorted(findings.items()):
        print(f"  {rule}: {len(where)} ({', '.join(where[:5])})")
    return EXIT_OK


def cmd_faults(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from hil import campaign, campaign_report

    kinds = tuple(args.faults.split(",")) if args.faults else tuple(campaign.MATRIX)
    unknown = [k for k in kinds if k not in campaign.MATRIX]
    if unknown:
        raise UsageError(f"{PROG}: unknown fault '{unknown[0]}' (choose from {', '.join(campaign.MATRIX)})")
    if args.seeds < 1 or args.workers < 1:
        raise UsageError(f"{PROG}: --seeds and --workers must be at least 1")
    cycle = _load_cycle(args)
    scenarios = campaign.matrix(cycle, args.seeds, kinds)
    quiet = args.quiet or args.json
    with tqdm(total=len(scenarios), desc="faults", unit="run", disable=True if quiet else None) as bar:
        report = campaign.campaign(cycle, scenarios, args.workers, bar.update)
    print(json.dumps(report, indent=2) if args.json else campaign_report.table(report))
    violations = report["baseline"]["limit_violations"] + sum(r["limit_violations"] for r in report["results"])
    return EXIT_VIOLATION if violations else EXIT_OK


def cmd_report(args: argparse.Namespace) -> int:
    import tempfile

    from tqdm import tqdm

    from hil import campaign, campaign_report, report
    from hil.fixed_controller import make_vcu
    from hil.run import run_in_process
    from plant.maps import default_map
    from plant.split import STRATEGIES

    faults = None
    if args.faults_json is not None:
        try:
            faults = json.loads(args.faults_json.read_text(encoding="utf-8"))
            campaign_report.check(faults)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise UsageError(f"{PROG} report: cannot read the campaign JSON {args.faults_json}: {exc}") from None
    cycle = _load_cycle(args)
    params = _params(args)
    lm = default_map(params)
    hil, offline = _compare_runs(args, cycle, params, lm, STRATEGIES, args.quiet, None, "lockstep", lambda _: None)
    realtime = None
    if args.realtime > 0:
        with tempfile.TemporaryDirectory(prefix="shuttle-hil-vcu-") as build_dir:
            vcu = make_vcu(args.controller, "vdclink", args.idle_loss, params, lm, Path(build_dir))
            rt = run_in_process(
                cycle.truncated(args.realtime), "vdclink", vcu, args.controller, params, lm, args.idle_loss,
                args.soc0, args.aux_w, clock="realtime",
            )  # fmt: skip
        realtime = rt.samples
    if faults is None and args.fault_duration > 0:
        short = cycle.truncated(args.fault_duration)
        scenarios = campaign.matrix(short, args.fault_seeds)
        with tqdm(total=len(scenarios), desc="faults", unit="run", disable=True if args.quiet else None) as bar:
            faults = campaign.campaign(short, scenarios, os.cpu_count() or 1, bar.update)
    traces = f"the HIL runs, VCU '{args.controller}'"
    inputs = report.ReportInputs(hil, offline, traces, realtime, faults)
    paths = _writing("report", args.out, lambda: report.write(args.out, inputs, params, lm, args.idle_loss == "paper"))
    if not args.quiet:
        print("\n".join(map(str, paths)))
    return EXIT_OK


def _command(sub, name: str, func, help_text: str, example: str) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help=help_text, description=help_text, epilog=f"example: {PROG} {example}")
    p.set_defaults(func=func)
    return p


def _add_out(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="output directory")
    _add_quiet(p, "print nothing on success")


def _add_quiet(p: argparse.ArgumentParser, what: str = "no progress bar") -> None:
    p.add_argument("--quiet", action="store_true", help=what)


def _add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _add_firmware(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", default="fixed", choices=("fixed", "c"), help="the Python firmware or the C VCU")


def _add_log(p: argparse.ArgumentParser) -> None:
    p.add_argument("--log", type=Path, help="log the bus to FILE (.log candump, .asc, .blf; by its suffix)")


def _add_run_args(p: argparse.ArgumentParser) -> None:
    from plant.split import IDLE_LOSS

    p.add_argument("--soc0", type=_finite("--soc0"), default=0.20, help="initial SOC, 0..1 (default 0.20)")
    p.add_argument(
        "--idle-loss",
        default="paper",
        choices=IDLE_LOSS,
        help="paper: a motor at 0 Nm draws 0 W (Eq. 21); physical: it pays iron and field-weakening loss",
    )
    p.add_argument("--aux-w", type=_finite("--aux-w"), help="auxiliary (12 V DC-DC) load in W (default 400)")
    p.add_argument("--battery-r-mohm", type=_finite("--battery-r-mohm"), help="pack internal resistance (default 10)")


def _add_bus_args(p: argparse.ArgumentParser) -> None:
    from dbc import BITRATE
    from hil.clock import CLOCKS

    p.add_argument(
        "--interface",
        help="python-can interface: virtual, socketcan, udp_multicast (default: python-can's config, else virtual)",
    )
    p.add_argument("--channel", help="python-can channel (virtual: a fresh one per run; socketcan: vcan0)")
    p.add_argument("--bitrate", type=int, default=BITRATE, help=f"bit rate (default {BITRATE}, the DBC's)")
    p.add_argument("--clock", default="lockstep", choices=CLOCKS, help="lockstep (simulated time) or realtime")


def build_parser() -> argparse.ArgumentParser:
    from plant.split import IDLE_LOSS, STRATEGIES

    parser = _Parser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = _command(
        sub,
        "sim",
        cmd_sim,
        "offline strategy comparison (Table 6)",
        "sim --cycle manhattan --strategy all --soc0 0.20 --idle-loss paper",
    )
    _add_cycle_args(p)
    p.add_argument("--strategy", default="all", choices=(*STRATEGIES, "all"))
    _add_run_args(p)
    p.add_argument(
        "--controller",
        default="float",
        choices=("float", "fixed", "c"),
        help="float: the float64 reference; fixed: the firmware model fed raw signals; c: the compiled C VCU",
    )
    _add_json(p)
    _add_quiet(p)

    p = _command(
        sub,
        "compare",
        cmd_compare,
        "the three strategies over the CAN HIL (plant and VCU nodes), beside the offline float run and the paper",
        "compare --cycle manhattan --soc0 0.20",
    )
    _add_cycle_args(p)
    _add_run_args(p)
    p.add_argument("--strategy", default="all", choices=(*STRATEGIES, "all"))
    _add_firmware(p)
    _add_bus_args(p)
    _add_log(p)
    _add_json(p)
    _add_quiet(p)

    p = _command(
        sub,
        "plant",
        cmd_plant,
        "the plant (driver, BMS, inverters, vehicle) as bus nodes, for a VCU in another process or on hardware",
        "plant --interface socketcan --channel vcan0 --cycle manhattan",
    )
    _add_cycle_args(p)
    _add_run_args(p)
    _add_bus_args(p)
    _add_log(p)
    p.add_argument("--peer-timeout", type=_finite("--peer-timeout"), default=5.0, help="s of silence = VCU lost")
    _add_json(p)
    _add_quiet(p, "no progress bar, no summary")

    p = _command(
        sub,
        "ecu",
        cmd_ecu,
        "the VCU (Python firmware or compiled C) as a bus node, until the plant ends the run",
        "ecu --interface socketcan --channel vcan0 --strategy vdclink",
    )
    p.add_argument("--strategy", default="vdclink", choices=STRATEGIES)
    _add_firmware(p)
    p.add_argument("--idle-loss", default="paper", choices=IDLE_LOSS, help="convention of the gamma tables")
    _add_bus_args(p)
    p.add_argument("--peer-timeout", type=_finite("--peer-timeout"), default=5.0, help="s of silence = plant lost")
    _add_quiet(p, "no summary")

    p = _command(
        sub,
        "replay",
        cmd_replay,
        "feed a recorded lockstep log to a fresh VCU and check that it sends the recorded frames bit for bit",
        "replay out/run.log",
    )
    p.add_argument("log", type=Path, help="a bus log (.log, .asc, .blf) of a lockstep run")
    p.add_argument("--strategy", choices=STRATEGIES, help="default: the one the log's VCU_STATUS reports")
    _add_firmware(p)
    p.add_argument("--idle-loss", default="paper", choices=IDLE_LOSS, help="convention of the gamma tables")
    _add_json(p)

    p = _command(
        sub,
        "faults",
        cmd_faults,
        "the fault campaign: each fault of the matrix times seeds over the cycle, lockstep, in a process pool",
        "faults --cycle manhattan --seeds 2",
    )
    _add_cycle_args(p)
    p.add_argument("--seeds", type=int, default=2, help="seeds per fault: each starts it at its own time (default 2)")
    p.add_argument("--faults", help="comma-separated fault kinds (default: the whole matrix)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes (default: one per core)")
    _add_json(p)
    _add_quiet(p)

    p = _command(
        sub,
        "report",
        cmd_report,
        "an HTML report with its figures: Table 6 over the HIL, Figs. 5, 11, 15, 16, the bench's timing, the faults",
        "report --out out/report",
    )
    p.add_argument("--out", type=Path, required=True, help="output directory (index.html and the PNGs)")
    _add_cycle_args(p)
    _add_run_args(p)
    _add_firmware(p)
    p.add_argument("--realtime", type=_finite("--realtime"), default=10.0, help="s of a real-time run (0: none)")
    p.add_argument("--faults-json", type=Path, help="a `faults --json` report to show instead of running one")
    p.add_argument(
        "--fault-duration", type=_finite("--fault-duration"), default=120.0, help="s of the cycle the campaign runs"
    )
    p.add_argument("--fault-seeds", type=int, default=1, help="seeds per fault (default 1)")
    _add_quiet(p, "no progress bar, no list of files")

    p = _command(sub, "sizing", cmd_sizing, "Tables 3 and 4 beside the paper", "sizing")
    _add_json(p)

    p = _command(
        sub, "maps", cmd_maps, "efficiency (Fig. 5) and gamma_opt (Fig. 11) maps: npz and PNG", "maps --out out/maps"
    )
    _add_out(p)
    p.add_argument("--idle-loss", default="paper", choices=IDLE_LOSS)

    p = _command(sub, "dbc-report", cmd_dbc_report, "messages of the DBC and the bus load", "dbc-report")
    _add_json(p)

    p = _command(
        sub,
        "codegen",
        cmd_codegen,
        "write the ECU's wire C (pack/unpack, E2E) generated from the DBC",
        "codegen --out out/c",
    )
    _add_out(p)

    p = _command(
        sub,
        "tables",
        cmd_tables,
        "build the VCU's gamma_opt tables and write their C and Python, with the ECU's controller C",
        "tables --out out/ecu --cost",
    )
    _add_out(p)
    p.add_argument("--idle-loss", default="paper", choices=IDLE_LOSS, help="convention the tables optimise for")
    p.add_argument("--cost", action="store_true", help="also measure the lookup's energy cost on Manhattan")
    _add_json(p)

    p = _command(
        sub,
        "ecu-check",
        cmd_ecu_check,
        "cross-compile the controller for Cortex-M4 (sizes) and run cppcheck's MISRA addon on it",
        "ecu-check --out out/ecu",
    )
    _add_out(p)
    _add_json(p)

    p = _command(sub, "fit-motor", cmd_fit_motor, "the IPMSM parameter fit and its report", "fit-motor")
    _add_json(p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    from hil.clock import PeerLostError
    from hil.replay import ReplayError
    from hil.run import BusOpenError
    from plant.cycle import CycleError

    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except PeerLostError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_PEER_LOST
    except (UsageError, CycleError, ValueError, BusOpenError, ReplayError) as exc:
        text = str(exc)
        print(text if text.startswith(PROG) else f"{PROG}: error: {text}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader went away (`| head`): nothing left to say to it
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except Exception as exc:  # a bug: one line, unless the developer asks for the traceback
        if os.environ.get("SHUTTLE_HIL_DEBUG"):
            raise
        print(
            f"{PROG}: internal error: {type(exc).__name__}: {exc} (set SHUTTLE_HIL_DEBUG=1 for the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
