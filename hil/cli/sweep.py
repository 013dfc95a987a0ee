"""`shuttle-hil sweep`: the offline loop over the product of vehicles, cycles, SOC, loads, resistances, conventions,
strategies and controllers; a tidy table (CSV or Parquet) and the benefit against SOC."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from hil.cli import journaling, options
from hil.cli.main import EXIT_OK, PROG, UsageError

MAX_POINTS = 100_000


def register(sub) -> None:
    p = options.command(
        sub,
        "sweep",
        run,
        "the offline strategy comparison over a grid of cycles, SOC, loads and pack resistances, on one executor",
        "sweep --soc0 0.1:0.9:0.1 --idle-loss paper,physical --out sweep.csv --figure benefit.png",
    )
    p.add_argument("--cycle", default="manhattan", help="shipped cycle names, comma-separated (default manhattan)")
    p.add_argument("--cycle-file", type=Path, action="append", default=[], help="a CSV cycle (time_s,speed_kmh); "
                   "may be given several times, beside --cycle's")  # fmt: skip
    p.add_argument("--duration", type=options.finite("--duration"), help="run only the first S seconds of each")
    p.add_argument("--soc0", default="0.20", help="initial SOCs: A,B,... or START:STOP:STEP, STOP included")
    p.add_argument(
        "--vehicle", action="append", metavar="NAME|FILE",
        help="a shipped vehicle or a vehicle file; may be given several times (default: shuttle)",
    )  # fmt: skip
    p.add_argument("--aux-w", help="auxiliary loads in W (list or range; default: each vehicle's)")
    p.add_argument("--battery-r-mohm", help="pack resistances in mOhm (list or range; default: each vehicle's)")
    p.add_argument("--idle-loss", default="paper",
                   help="conventions, comma-separated: paper, physical or paper,physical (default paper)")  # fmt: skip
    p.add_argument("--strategy", default="uniform,vnorm,vdclink", help="strategies, comma-separated (default all)")
    p.add_argument("--controller", default="float",
                   help="controllers, comma-separated: float, fixed or float,fixed (default float)")  # fmt: skip
    p.add_argument(
        "--tables", default="shipped",
        help="the fixed controller's table resolutions, comma-separated: shipped, demand-64nm, "
        "speed-64rpm-demand-64nm, vdc-10.24v, coarse-x2 (default shipped)",
    )  # fmt: skip
    p.add_argument("--out", type=Path, help="the table: .csv or .parquet (default: a summary on stdout only)")
    p.add_argument("--figure", type=Path, help="a PNG of the benefit against SOC, per cycle and convention")
    journaling.add(p, "--journal", "run")
    options.add_executor(p)
    options.add_quiet(p)


def numbers(flag: str, text: str) -> list[float]:
    """`A,B,...` or `START:STOP:STEP` (STOP included when the steps reach it); every value finite."""
    try:
        if ":" in text:
            start, stop, step = (options.decimal(x) for x in text.split(":"))
            if not (math.isfinite(start) and math.isfinite(stop) and step > 0 and stop >= start):
                raise ValueError
            span = (stop - start) / step  # inf for a step that is too small: a count no int holds
            if not math.isfinite(span) or span >= MAX_POINTS:
                raise UsageError(f"{PROG}: {flag} {text} has more than {MAX_POINTS} values")
            n = math.floor(span + 1e-9) + 1
            return [round(start + i * step, 12) for i in range(n)]
        values = [options.decimal(x) for x in text.split(",")]
    except ValueError:
        raise UsageError(f"{PROG}: {flag} must be A,B,... or START:STOP:STEP with STEP > 0, got '{text}'") from None
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"{PROG}: {flag} must be finite, got '{text}'")
    return values


def names(flag: str, text: str, allowed: tuple[str, ...]) -> list[str]:
    out = [x.strip() for x in text.split(",") if x.strip()]
    bad = [x for x in out if x not in allowed]
    if not out or bad:
        raise UsageError(f"{PROG}: {flag} must name some of {', '.join(allowed)}, got '{text}'")
    return list(dict.fromkeys(out))


def _grid(args: argparse.Namespace):
    from hil.batch import sweep
    from plant import cycle, vehicle_file
    from plant.simulate import checked_aux_w
    from plant.split import IDLE_LOSS, STRATEGIES, require_split
    from plant.table_cost import FORMAT_SHIFTS

    vehicles = {}
    for ref in args.vehicle or ["shuttle"]:
        spec = vehicle_file.load(ref)
        if spec.name in vehicles and vehicles[spec.name] != spec.params:
            raise UsageError(f"{PROG}: two vehicles named '{spec.name}' (--vehicle {ref}): a sweep's rows name them")
        require_split(spec.params.driveline, spec.name)  # refused here, not by every worker
        vehicles[spec.name] = spec.params
    cycles = {}
    for name in names("--cycle", args.cycle, tuple(cycle.SHIPPED)) if args.cycle else []:
        cycles[name] = cycle.load_shipped(name).truncated(args.duration)
    for path in args.cycle_file:
        c = cycle.load_file(path).truncated(args.duration)
        cycles[c.name] = c
    if not cycles:
        raise UsageError(f"{PROG}: the sweep has no cycle: --cycle '' names none and no --cycle-file is given")
    for c in cycles.values():
        if c.distance_km <= 0.0:
            raise UsageError(f"{PROG}: {c.name}'s {c.duration_s:g} s drive 0 km: no km/kWh to compare (a longer "
                             "--duration)")  # fmt: skip
    soc0 = numbers("--soc0", args.soc0)
    aux = None if args.aux_w is None else numbers("--aux-w", args.aux_w)
    resistances = None if args.battery_r_mohm is None else numbers("--battery-r-mohm", args.battery_r_mohm)
    for r_mohm in resistances or ():
        options.checked_battery_r_mohm(r_mohm)
    grid = sweep.Grid(
        vehicles, cycles, soc0, aux, resistances, names("--idle-loss", args.idle_loss, IDLE_LOSS),
        names("--controller", args.controller, sweep.CONTROLLERS), names("--strategy", args.strategy, STRATEGIES),
        names("--tables", args.tables, tuple(FORMAT_SHIFTS)),
    )  # fmt: skip
    # every run can start (checked_aux_w's own one-line reasons): each SOC in range, then each load at the worst
    # corner, the lowest SOC (lowest OCV) with the highest resistance, where the pack gives least (Eq. 25)
    for name, vehicle in vehicles.items():
        worst = sweep.params_for(vehicle, max(grid.resistances_mohm(name)))
        for s in soc0:
            checked_aux_w(worst, s, 0.0)
        for a in grid.loads_w(name):
            checked_aux_w(worst, min(soc0), a)
    if "fixed" not in grid.controller and grid.tables != ["shipped"]:
        raise UsageError(f"{PROG}: --tables {args.tables} is the fixed controller's: add --controller fixed")
    n = len(vehicles) * len(cycles) * len(soc0) * len(aux or [0]) * len(resistances or [0])
    n *= len(grid.idle_loss) * len(grid.controller)
    if n * len(grid.strategy) * len(grid.tables) > MAX_POINTS:
        raise UsageError(f"{PROG}: the sweep has more than {MAX_POINTS} runs")
    return grid


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from hil.batch import sweep
    from hil.report import sweep_table

    if args.out is not None and args.out.suffix.lower() not in sweep_table.FORMATS:
        raise UsageError(f"{PROG}: --out must end in {' or '.join(sweep_table.FORMATS)}, got '{args.out}'")
    if args.figure is not None and args.figure.suffix.lower() != ".png":
        raise UsageError(f"{PROG}: --figure must end in .png, got '{args.figure}'")
    for flag, path in (("--out", args.out), ("--figure", args.figure)):
        if path is not None:
            options.output_file(flag, path)  # before any run, so that a refusal writes nothing
    grid = _grid(args)
    points = grid.points()
    batch = {"vehicles": {name: v.sha for name, v in grid.vehicles.items()},
             "cycles": {name: c.sha for name, c in grid.cycles.items()}}  # fmt: skip
    journaling.check(args, "--journal")
    executor = options.executor(args)
    try:  # the journal opened once the executor is: none left behind if it cannot be had
        keys = set(sweep.COLUMNS) - {"benefit_pct"}
        journal = journaling.open_journal(args, "sweep", batch, [p.label for p in points], keys)
        with journaling.kept(journal, len(points), "run") as record, tqdm(
            total=len(points), initial=len(journal.done) if journal else 0, desc="sweep", unit="run",
            disable=True if args.quiet else None,
        ) as bar:  # fmt: skip
            rows = sweep.run(grid, executor, bar.update, options.retry_note, journal.done if journal else None, record)
    finally:
        executor.close()
    if args.out is not None:
        options.writing("sweep", args.out.parent, lambda: sweep_table.write(rows, args.out))
    if args.figure is not None:
        options.writing("sweep", args.figure.parent, lambda: sweep_table.benefit_figure(rows, args.figure))
    print(sweep_table.summary(rows))  # --quiet silences the progress bar, not the result
    return EXIT_OK
