"""`shuttle-hil tables` and `shuttle-hil ecu-check`: the ECU's generated sources and its Cortex-M4 checks."""

from __future__ import annotations

import argparse

from hil.cli import options
from hil.cli.main import EXIT_OK, PROG, UsageError


def register(sub) -> None:
    from plant.split import IDLE_LOSS, STRATEGIES

    p = options.command(
        sub,
        "tables",
        run_tables,
        "build the vehicle's calibration (gamma_opt tables, limits, constants) and write it as data "
        "(calibration.json) with the whole ECU's C, which compiles on its own, and the vehicle's DBC",
        "tables --out out/ecu --cost",
    )
    options.add_out(p)
    p.add_argument("--idle-loss", default="paper", choices=IDLE_LOSS, help="convention the tables optimise for")
    p.add_argument("--cost", action="store_true", help="also measure the lookup's energy cost on Manhattan")
    options.add_vehicle(p)
    options.add_json(p)

    p = options.command(
        sub,
        "ecu-check",
        run_ecu_check,
        "the ECU on its target: Cortex-M4 sizes and MISRA findings of its C, then the firmware in QEMU over the "
        "cycle (instructions per step, stack, flash, RAM)",
        "ecu-check --out out/ecu --duration 120",
    )
    options.add_out(p)
    options.add_cycle_args(p)
    p.add_argument("--strategy", default="vdclink", choices=STRATEGIES, help="the VCU's strategy (default vdclink)")
    p.add_argument("--soc0", type=options.finite("--soc0"), default=0.20, help="initial SOC, 0..1 (default 0.20)")
    p.add_argument("--no-pil", action="store_true", help="sizes and MISRA only: do not run the firmware in QEMU")
    options.add_vehicle(p)
    options.add_json(p)


def run_tables(args: argparse.Namespace) -> int:
    from dbc.scaling import derived_text
    from firmware_model.calib import to_json
    from hil.ecu.host_c import write_ecu_sources
    from plant import gamma_tables, wire_fit
    from plant.maps import default_map

    params = options.params(args)
    lm = default_map(params)
    scales = wire_fit.scales(params, lm)  # refused here, whether or not its calibration is in the cache
    cal = gamma_tables.calibration(params, args.idle_loss, lm)
    options.writing("tables", args.out, lambda: write_ecu_sources(args.out, cal))
    options.writing("tables", args.out, lambda: (args.out / "calibration.json").write_text(to_json(cal)))
    dbc_text = derived_text(scales, params.name)
    options.writing("tables", args.out, lambda: (args.out / f"{params.name}.dbc").write_text(dbc_text))
    flash = gamma_tables.flash_bytes(cal)
    report: dict = {
        "vehicle": options.vehicle_json(args),
        "source_hash": cal.source_hash,
        "idle_loss": cal.idle_loss,
        "format": cal.fmt._asdict(),
        "wire": {"dbc": f"{params.name}.dbc", **scales._asdict()},
    }
    report["flash_bytes"] = {**flash, "total": sum(flash.values())}
    if args.cost:
        report["lookup_cost"] = _lookup_cost(lm, params, args.idle_loss, args.quiet or args.json)
    if args.json:
        options.print_json(report, "tables")
    elif not args.quiet:
        print("\n".join(map(str, sorted(args.out.iterdir()))))
        print(f"tables (sha256 {cal.source_hash}, idle loss '{cal.idle_loss}'): " + ", ".join(
            f"{k} {v} B" for k, v in report["flash_bytes"].items()))  # fmt: skip
        if args.cost:
            from plant import table_cost

            print(table_cost.report(report["lookup_cost"]))
    return EXIT_OK


def _lookup_cost(lm, params, idle_loss: str, quiet: bool) -> list[dict]:
    """The energy each table format's lookup costs on Manhattan (`plant.table_cost.sweep`), with a progress bar."""
    from tqdm import tqdm

    from plant import table_cost

    with tqdm(total=len(table_cost.SWEEP), desc="lookup cost", unit="table", disable=True if quiet else None) as bar:
        costs = table_cost.sweep(lm, idle_loss, params, progress=bar.update)
    return [c._asdict() | {"fmt": c.fmt._asdict()} for c in costs]


def run_ecu_check(args: argparse.Namespace) -> int:
    from hil.ecu import target_check
    from hil.ecu.fixed_controller import calibration_for
    from hil.ecu.target_build import write_target_sources

    cycle = None if args.no_pil else options.load_cycle(args)
    if not 0.0 <= args.soc0 <= 1.0:
        raise UsageError(f"{PROG} ecu-check: --soc0 must be within 0..1, got {args.soc0}")
    cal = calibration_for(options.params(args), "paper", None)
    sources = options.writing("ecu-check", args.out, lambda: write_target_sources(args.out, cal))
    checked = [s for s in sources if s.name in target_check.CHECKED]
    try:
        sizes = target_check.arm_sizes(checked)
        findings = target_check.misra_findings(checked)
    except target_check.ToolMissingError:
        raise
    except target_check.BuildError as exc:
        raise UsageError(f"{PROG} ecu-check: {' '.join(str(exc).split())[:300]}") from None
    report = {"vehicle": options.vehicle_json(args), "cortex_m4": [s._asdict() for s in sizes], "misra": findings}
    if cycle is not None:
        report["pil"] = _pil_figures(args, cycle)
    if args.json:
        options.print_json(report, "ecu-check")
        return EXIT_OK
    print(f"Cortex-M4 ({' '.join(target_check.ARM_FLAGS)}):")
    for s in sizes:
        print(f"  {s.name:<16} text {s.text:>6} B  data {s.data:>4} B  bss {s.bss:>4} B")
    print("cppcheck --addon=misra: " + ("no finding" if not findings else ""))
    for rule, where in sorted(findings.items()):
        print(f"  {rule}: {len(where)} ({', '.join(where[:5])})")
    if cycle is not None:
        print(_pil_text(report["pil"]))
    return EXIT_OK


def _pil_figures(args: argparse.Namespace, cycle) -> dict:

    from tqdm import tqdm

    from hil.ecu import target_figures
    from plant.maps import default_map
    from plant.params import DT_S

    params = options.params(args)
    lm = default_map(params)
    with tqdm(
        total=cycle.steps(DT_S), desc="PIL", unit="step", unit_scale=True, disable=True if args.json else None
    ) as bar:
        return target_figures.measure(cycle, args.strategy, params, lm, args.soc0, bar.update)


def _pil_text(pil: dict) -> str:
    i = pil["instructions_per_step"]
    return "\n".join([
        f"PIL: the firmware in QEMU (mps2-an386, Cortex-M4) as the VCU over '{pil['cycle']}', strategy "
        f"'{pil['strategy']}': {i['steps']} steps, {pil['energy_kj']:.1f} kJ",
        f"  flash {pil['flash_bytes']} B, RAM {pil['ram_bytes']} B (stack region {pil['stack_region_bytes']} B, "
        f"{pil['stack_used_bytes']} B used)",
        f"  instructions per step (to {i['resolution_instructions']}): mean {i['mean']:.0f}, p99 {i['p99']:.0f}, "
        f"max {i['max']} at step {i['worst_step']}",
        f"  worst step at {i['clock_hz'] / 1e6:.0f} MHz, CPI {i['assumed_cpi']}: {i['worst_step_us']:.1f} us, "
        f"{i['worst_step_pct_of_period']:.2f} % of the 10 ms period (budget 1 %: "
        f"{'met' if i['within_budget'] else 'exceeded'})",
        _xcp_text(pil["xcp"]),
        _uds_text(pil["uds"]),
        _secoc_text(pil["secoc"]),
    ])  # fmt: skip


def _secoc_text(s: dict) -> str:
    d = s["with_secoc"]
    return "\n".join([
        f"  SecOC on the CAN FD bus (AES-128-CMAC, against the FD bus without it): verify "
        f"{s['verify_mean']:.0f} instructions a step on average, {s['verify_max']} at most "
        f"({s['frames_verified_per_step']:.1f} frames a step); generate {s['generate_mean']:.0f}, "
        f"{s['generate_max']} at most ({s['frames_generated_per_step']:.0f} frames)",
        f"  with SecOC the worst step {d['max']} instructions, {d['worst_step_pct_of_period']:.2f} % of the period "
        f"(budget 5 %: {'met' if d['within_budget'] else 'exceeded'}); its state {s['state_ram_bytes']} B of RAM",
    ])  # fmt: skip


def _xcp_text(x: dict | str) -> str:
    if isinstance(x, str):
        return f"  XCP: not measured ({x})"
    d = x["with_daq"]
    return "\n".join([
        f"  XCP, a DAQ list of {x['daq_measurements']} measurements every step ({x['daq_samples']} samples): "
        f"+{x['daq_added_mean']:.0f} instructions a step on average, +{x['daq_added_max']} at most; with it the "
        f"worst step {d['max']}, {d['worst_step_pct_of_period']:.2f} % of the period "
        f"(budget 1 %: {'met' if d['within_budget'] else 'exceeded'})",
        f"  XCP commands between steps ({x['commands']}): mean {x['command_mean']:.0f}, max {x['command_max']} "
        f"instructions; a tool at the bus's full rate ({x['commands_per_step_at_full_bus_rate']:.1f} a step) "
        f"at most {x['command_max'] * x['commands_per_step_at_full_bus_rate']:.0f} a step",
    ])  # fmt: skip


def _uds_text(u: dict | str) -> str:
    if isinstance(u, str):
        return f"  UDS: not measured ({u})"
    d = u["with_tester"]
    return "\n".join([
        f"  UDS, a tester reading every DTC before every step ({u['requests']} requests, up to "
        f"{u['dtcs_per_answer_max']} DTCs an answer): the steps +{u['step_added_mean']:.0f} instructions on "
        f"average, +{u['step_added_max']} at most; the worst step {d['max']}",
        f"  UDS frames from the tester ({u['tester_frames']}, {u['tester_frames_per_step']:.1f} a step): mean "
        f"{u['frame_mean']:.0f}, max {u['frame_max']} instructions; worst step plus its frames at most "
        f"{u['worst_10ms']} instructions a 10 ms period",
    ])  # fmt: skip
