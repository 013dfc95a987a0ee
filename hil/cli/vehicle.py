"""`shuttle-hil vehicle show|check|schema`: a vehicle file resolved with its units and derived figures, checked,
or the file format itself."""

from __future__ import annotations

import argparse
import sys
from dataclasses import fields

from hil.cli import options
from hil.cli.main import EXIT_BAD_INPUT, EXIT_OK, PROG, UsageError


def register(sub) -> None:
    p = options.command(
        sub, "vehicle", run, "a vehicle file: show it resolved, check files, or print the schema",
        "vehicle show shuttle",
    )  # fmt: skip
    p.add_argument(
        "action",
        choices=("show", "check", "schema"),
        help="show: one vehicle resolved with units and "
        "derived figures; check: each file refused or accepted, one line each; schema: the file format",
    )
    p.add_argument("vehicles", nargs="*", metavar="NAME|FILE", help="shipped names or files (show: one, default "
                   "shuttle; check: default every shipped vehicle)")  # fmt: skip
    options.add_json(p)


def run(args: argparse.Namespace) -> int:
    from plant import vehicle_file

    if args.action == "schema":
        print(vehicle_file.schema_markdown(), end="")
        return EXIT_OK
    if args.action == "show":
        if len(args.vehicles) > 1:
            raise UsageError(f"{PROG} vehicle show: takes one vehicle, got {len(args.vehicles)}")
        spec = vehicle_file.load(args.vehicles[0] if args.vehicles else "shuttle")
        derived = vehicle_file.derived_figures(spec.params)
        if args.json:
            options.print_json({"name": spec.name, "source": spec.source, "sha": spec.sha,
                                "description": spec.description, "values": _values(spec.params),
                                "derived": derived}, "vehicle")  # fmt: skip
        else:
            print(_text(spec, derived))
        return EXIT_OK
    return _check(args.vehicles or vehicle_file.shipped_names(), args.json)


def _check(refs: list[str], as_json: bool) -> int:
    """Each file loaded, its loss map built (the motor can reach every node of its map), its wire fitted and its
    calibration built (it fits the firmware's int32): one line each."""
    from plant import gamma_tables, vehicle_file, wire_fit
    from plant.maps import MapBuildError, default_map

    results = []
    for ref in refs:
        failed = {"vehicle": ref, "ok": False, "name": None, "sha": None}
        try:
            spec = vehicle_file.load(ref)
        except vehicle_file.VehicleFileError as exc:  # its message names the file
            results.append(failed | {"error": str(exc)})
            continue
        try:
            lm = default_map(spec.params)
            wire_fit.scales(spec.params, lm)
            if spec.params.driveline.driven_axles == "both":  # the firmware's calibration: its int32 headroom
                gamma_tables.calibration(spec.params, "paper", lm)
        except (MapBuildError, ValueError) as exc:  # WireFitError, and headroom's refusal, are ValueErrors
            results.append(failed | {"error": f"{spec.source}: {exc}"})
            continue
        results.append({"vehicle": ref, "ok": True, "name": spec.name, "sha": spec.sha, "error": None})
    if as_json:
        options.print_json({"results": results}, "vehicle")
    for r in results:
        if r["ok"] and not as_json:
            print(f"{r['vehicle']}: ok ({r['name']}, sha {r['sha']})")
        elif not r["ok"]:
            print(f"{PROG} vehicle check: {r['error']}", file=sys.stderr)
    return EXIT_OK if all(r["ok"] for r in results) else EXIT_BAD_INPUT


def _values(params) -> dict:
    """Each section's keys as the file sets them (`[motor]` with its `model`)."""
    from plant import params as pp
    from plant.vehicle_file import settable

    out = {}
    for section in pp.SECTIONS:
        group = getattr(params, section)
        values = {f.name: getattr(group, f.name) for f in settable(type(group))}
        if section == "motor":
            values = {"model": next(k for k, c in pp.MOTOR_MODELS.items() if isinstance(group, c)), **values}
        out[section] = values
    return out


def _shown(value) -> str:
    if isinstance(value, tuple):
        return ", ".join(f"{v:g}" for v in value)
    return str(value).lower() if isinstance(value, (bool, str)) else f"{value:g}"


def _text(spec, derived: dict) -> str:
    lines = [f"{spec.name}: {spec.description}", f"  from {spec.source}, sha {spec.sha}"]
    for section, values in _values(spec.params).items():
        group = getattr(spec.params, section)
        units = {f.name: f.metadata.get("unit", "") for f in fields(group)}
        lines.append(f"[{section}]")
        for key, value in values.items():
            lines.append(f"  {key:<26} {_shown(value)} {units.get(key, '')}".rstrip())
    lines.append("derived:")
    lines += [f"  {d['what']:<30} {d['value']:.4g} {d['unit']}".rstrip() if d["value"] is not None
              else f"  {d['what']}" for d in derived.values()]  # fmt: skip
    return "\n".join(lines)
