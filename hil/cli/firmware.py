"""`shuttle-hil tables` and `shuttle-hil ecu-check`: the ECU's generated sources and its Cortex-M4 checks."""

from __future__ import annotations

import argparse

from hil.cli import options
from hil.cli.main import EXIT_OK, PROG, UsageError


def register(sub) -> None:
    from plant.split import IDLE_LOSS

    p = options.command(
        sub,
        "tables",
        run_tables,
        "build the VCU's gamma_opt tables and write their C and Python, with the ECU's controller C",
        "tables --out out/ecu --cost",
    )
    options.add_out(p)
    p.add_argument("--idle-loss", default="paper", choices=IDLE_LOSS, help="convention the tables optimise for")
    p.add_argument("--cost", action="store_true", help="also measure the lookup's energy cost on Manhattan")
    options.add_json(p)

    p = options.command(
        sub,
        "ecu-check",
        run_ecu_check,
        "cross-compile the controller for Cortex-M4 (sizes) and run cppcheck's MISRA addon on it",
        "ecu-check --out out/ecu",
    )
    options.add_out(p)
    options.add_json(p)


def run_tables(args: argparse.Namespace) -> int:
    from firmware_model.render import python_module
    from hil.ecu.host_c import write_sources
    from plant import gamma_tables
    from plant.maps import default_map
    from plant.params import DEFAULT

    lm = default_map(DEFAULT)
    cal = gamma_tables.build(lm, DEFAULT, idle_loss=args.idle_loss)
    paths = options.writing("tables", args.out, lambda: write_sources(args.out, cal))
    options.writing("tables", args.out, lambda: (args.out / "calibration.py").write_text(python_module(cal)))
    flash = gamma_tables.flash_bytes(cal)
    report: dict = {"source_hash": cal.source_hash, "idle_loss": cal.idle_loss, "format": cal.fmt._asdict()}
    report["flash_bytes"] = {**flash, "total": sum(flash.values())}
    if args.cost:
        report["lookup_cost"] = _lookup_cost(lm, args.idle_loss, args.quiet or args.json)
    if args.json:
        options.print_json(report, "tables")
    elif not args.quiet:
        names = ("gamma_tables.h", "vcu.h", "vcu_config.h", "calibration.py")
        print("\n".join(map(str, sorted({*paths, *(args.out / n for n in names)}))))
        print(f"tables (sha256 {cal.source_hash}, idle loss '{cal.idle_loss}'): " + ", ".join(
            f"{k} {v} B" for k, v in report["flash_bytes"].items()))  # fmt: skip
        if args.cost:
            from plant import table_cost

            print(table_cost.report(report["lookup_cost"]))
    return EXIT_OK


def _lookup_cost(lm, idle_loss: str, quiet: bool) -> list[dict]:
    """The energy each table format's lookup costs on Manhattan (`plant.table_cost.sweep`), with a progress bar."""
    from tqdm import tqdm

    from plant import table_cost

    with tqdm(total=len(table_cost.SWEEP), desc="lookup cost", unit="table", disable=True if quiet else None) as bar:
        costs = table_cost.sweep(lm, idle_loss, progress=bar.update)
    return [c._asdict() | {"fmt": c.fmt._asdict()} for c in costs]


def run_ecu_check(args: argparse.Namespace) -> int:
    from hil.ecu import target_check
    from hil.ecu.host_c import write_sources

    sources = options.writing("ecu-check", args.out, lambda: write_sources(args.out))
    try:
        sizes = target_check.arm_sizes(sources)
        findings = target_check.misra_findings(sources)
    except target_check.BuildError as exc:
        raise UsageError(f"{PROG} ecu-check: {exc}") from None
    if args.json:
        options.print_json({"cortex_m4": [s._asdict() for s in sizes], "misra": findings}, "ecu-check")
        return EXIT_OK
    print(f"Cortex-M4 ({' '.join(target_check.ARM_FLAGS)}):")
    for s in sizes:
        print(f"  {s.name:<16} text {s.text:>6} B  data {s.data:>4} B  bss {s.bss:>4} B")
    print("cppcheck --addon=misra: " + ("no finding" if not findings else ""))
    for rule, where in sorted(findings.items()):
        print(f"  {rule}: {len(where)} ({', '.join(where[:5])})")
    return EXIT_OK
