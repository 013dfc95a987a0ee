"""`shuttle-hil sizing` and `shuttle-hil maps`: the design figures (Tables 3-4; Figs. 5 and 11)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hil.cli import options
from hil.cli.main import EXIT_OK, PROG, UsageError


def register(sub) -> None:
    from plant.split import IDLE_LOSS

    p = options.command(
        sub, "sizing", run_sizing, "Tables 3 and 4 beside the paper (the paper's requirements, for any vehicle)",
        "sizing",
    )  # fmt: skip
    options.add_vehicle(p)
    options.add_json(p)

    p = options.command(
        sub, "maps", run_maps, "efficiency (Fig. 5) and gamma_opt (Fig. 11) maps: npz and PNG", "maps --out out/maps"
    )
    options.add_out(p)
    p.add_argument("--idle-loss", default="paper", choices=IDLE_LOSS, help="the idle-motor convention of the maps")
    options.add_vehicle(p)


def run_sizing(args: argparse.Namespace) -> int:
    from plant import sizing

    params = options.params(args)
    out = []
    for title, rows in (("Table 3: vehicle", sizing.table3(params)), ("Table 4: per unit", sizing.table4(params))):
        out.append({"table": title, "rows": [r.__dict__ for r in rows]})
    if args.json:
        options.print_json(
            {"vehicle": options.vehicle_json(args), "tables": out, "driveline": sizing.driveline_lines(params)},
            "sizing",
        )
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
    print("\n".join(sizing.driveline_lines(params)))
    return EXIT_OK


def run_maps(args: argparse.Namespace) -> int:
    import numpy as np

    from hil.report import map_figures
    from plant.efficiency_maps import efficiency_maps, gamma_maps, gamma_voltages
    from plant.maps import default_map
    from plant.split import require_split

    params = options.params(args)
    require_split(params.driveline, params.name)  # Fig. 11 is the front/rear split
    out: Path = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"{PROG} maps: cannot create {out}: {exc.strerror}") from None
    maps = efficiency_maps(params)
    speed, demand, gamma = gamma_maps(params, default_map(params), args.idle_loss == "paper")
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
        gamma_v_dc=np.array(gamma_voltages(params.battery)),
        gamma_opt=gamma,
    )
    v_low, _, v_high = gamma_voltages(params.battery)
    map_figures.efficiency_figure(maps, (v_low, v_high), out / "fig5_efficiency.png")
    map_figures.gamma_figure(
        speed, demand, gamma, gamma_voltages(params.battery), f"gamma_opt, idle loss '{args.idle_loss}'",
        out / "fig11_gamma_opt.png",
    )
    if not args.quiet:
        for name in ("maps.npz", "fig5_efficiency.png", "fig11_gamma_opt.png"):
            print(out / name)
    return EXIT_OK
