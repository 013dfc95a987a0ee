"""`shuttle-hil faults`: the fault campaign over the cycle; exit 5 on a torque command beyond its limits."""

from __future__ import annotations

import argparse

from hil.cli import journaling, options
from hil.cli.main import EXIT_OK, EXIT_VIOLATION, PROG, UsageError


def register(sub) -> None:
    p = options.command(
        sub,
        "faults",
        run,
        "the fault campaign: each fault of the matrix times seeds over the cycle, lockstep, in a process pool",
        "faults --cycle manhattan --seeds 2",
    )
    options.add_cycle_args(p)
    p.add_argument("--seeds", type=int, default=2, help="seeds per fault: each starts it at its own time (default 2)")
    p.add_argument(
        "--faults",
        help="comma-separated fault kinds, or `attacks` (a hostile node's forgeries, replays and flood, and a node "
        "with a wrong key), or `all` (default: every fault of the matrix but the attacks)",
    )  # fmt: skip
    p.add_argument("--fd", action="store_true", help="every run on the CAN FD bus (the secured messages as FD frames)")
    options.add_secoc(p)
    options.add_executor(p)
    options.add_firmware(p)
    options.add_vehicle(p)
    journaling.add(p, "--out", "scenario")
    options.add_json(p)
    options.add_quiet(p)


def _journal(args: argparse.Namespace, cycle, params, scenarios):
    """The campaign's journal that --out or --resume names, or None."""
    from hil.faults import campaign
    from hil.report import campaign_table

    batch = {"cycle": cycle.name, "duration_s": cycle.duration_s, "vehicle": params.sha, "controller": args.controller,
             "bus": "fd+secoc" if args.secoc else "fd" if args.fd else "classical"}  # fmt: skip
    labels = [campaign.label(s) for s in scenarios]
    return journaling.open_journal(args, "faults", batch, labels, campaign_table.ROW_KEYS)


def run(args: argparse.Namespace) -> int:

    from tqdm import tqdm

    from firmware_model.secoc_port import FdBus
    from hil.ecu.fixed_controller import build_vcu
    from hil.faults import campaign
    from hil.report import campaign_table

    known = ", ".join([*campaign.MATRIX, "attacks", "all"])
    if args.faults is not None and not args.faults.strip(" ,"):
        raise UsageError(f"{PROG}: --faults names no fault (choose from {known})")
    groups = {"attacks": campaign.ATTACKS, "all": tuple(campaign.MATRIX)}
    named = [k.strip() for k in args.faults.split(",") if k.strip()] if args.faults else []
    kinds = tuple(dict.fromkeys(k for n in named for k in groups.get(n, (n,)))) or campaign.FAULTS
    unknown = [k for k in kinds if k not in campaign.MATRIX]
    if unknown:
        raise UsageError(f"{PROG}: unknown fault '{unknown[0]}' (choose from {known})")
    if args.seeds < 1:
        raise UsageError(f"{PROG}: --seeds must be at least 1")
    keys = options.secoc_keys(args, fd=args.fd)  # the campaign's own bus: --fd alone says
    fd = FdBus(keys) if args.fd else None
    cycle = options.load_cycle(args)
    params = options.params(args)
    scenarios = campaign.matrix(cycle, args.seeds, kinds, params)
    journaling.check(args, "--out")
    quiet = args.quiet or args.json
    executor = options.executor(args)
    try:
        journal = _journal(args, cycle, params, scenarios)  # opened once the executor is: none left if it fails
        with journaling.kept(journal, len(scenarios), "scenario") as record, tqdm(
            total=len(scenarios), initial=len(journal.done) if journal else 0, desc="faults", unit="run",
            disable=True if quiet else None,
        ) as bar:  # fmt: skip
            firmware = build_vcu(args.controller, "paper", params, None)
            report = campaign.campaign(
                cycle, scenarios, executor, bar.update, firmware, on_retry=options.retry_note, params=params, fd=fd,
                done=journal.done if journal else None,
                on_result=(lambda i, verdict: record(i, campaign.label(scenarios[i]), verdict)) if record else None,
            )  # fmt: skip
    finally:
        executor.close()
    if args.json:
        options.print_json(report, "faults")
    else:
        print(campaign_table.table(report))
    violations = report["baseline"]["limit_violations"] + sum(r["limit_violations"] for r in report["results"])
    return EXIT_VIOLATION if violations else EXIT_OK
