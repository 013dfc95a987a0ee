"""The `sim` command's output: a Table-6-style table or one JSON object."""

from __future__ import annotations

from functools import cache
from typing import Any

from plant import paper
from plant.params import DT_S
from plant.simulate import SimResult


def benefit_pct(result: SimResult, reference: SimResult | None) -> float | None:
    """km/kWh gain over the uniform split, in percent."""
    if reference is None or not reference.km_per_kwh > 0.0:
        return None  # no reference, or nothing driven (a --duration inside the first idle)
    return 100.0 * (result.km_per_kwh / reference.km_per_kwh - 1.0)


def lossless_motor_km_per_kwh(r: SimResult) -> float:
    """km/kWh if the motors had no loss: the paper's absolute figures are checked against it."""
    chain = r.params_chain_efficiency
    e = r.energy
    battery_j = e.wheel_traction / chain - e.wheel_braking * chain + e.aux
    return r.distance_km / (battery_j / 3.6e6)


def as_json(results: dict[str, SimResult]) -> dict[str, Any]:
    first = next(iter(results.values()))
    reference = results.get("uniform")
    strategies = {}
    for name, r in results.items():
        strategies[name] = {**r.summary(), "benefit_pct": benefit_pct(r, reference), "distance_km": r.distance_km}
    return {
        "vehicle": {"name": first.vehicle, "sha": first.vehicle_sha},
        "cycle": first.cycle,
        "distance_km": first.distance_km,
        "idle_loss": first.idle_loss,
        "controller": first.controller,
        "aux_w": first.aux_w,
        "soc0": first.soc0,
        "strategies": strategies,
        "warnings": sorted({w for r in results.values() for w in r.warnings}),
    }


def pct(x: float | None) -> str:
    return "-" if x is None else f"{x:+.1f} %"


def paper_run(first: SimResult) -> bool:
    """The paper's shuttle on the Manhattan cycle (whole or part)."""
    return first.vehicle == "shuttle" and first.cycle == "manhattan"


@cache
def _whole_cycle_steps() -> int:
    from plant.cycle import load_shipped

    return load_shipped("manhattan").steps(DT_S)


def beside_the_paper(first: SimResult) -> bool:
    """Table 6 is the paper's shuttle over the whole Manhattan cycle: its figures stand beside that run only."""
    return paper_run(first) and first.figures.steps >= _whole_cycle_steps()


def paper_note(first: SimResult) -> list[str]:
    """Why Table 6 is not beside the paper's shuttle on part of its cycle (a line, or none)."""
    if not paper_run(first) or beside_the_paper(first):
        return []
    return [f"The paper's Table 6 is not shown: it is the whole cycle's ({_whole_cycle_steps() * DT_S:g} s); this "
            f"run drove its first {first.figures.steps * DT_S:g} s."]  # fmt: skip


def table(results: dict[str, SimResult]) -> str:
    first = next(iter(results.values()))
    reference = results.get("uniform")
    paper_too = beside_the_paper(first)
    lines = [
        f"vehicle {first.vehicle} (sha {first.vehicle_sha}), cycle {first.cycle}: {first.distance_km:.3f} km driven, "
        f"SOC0 {first.soc0:.0%}, "
        f"idle loss '{first.idle_loss}', auxiliary load {first.aux_w:.0f} W, controller '{first.controller}'",
        "",
        f"{'':10}{'model':^44}" + (f"| {'paper, Table 6':^40}" if paper_too else ""),
        f"{'strategy':<10}{'SOC0':>6}{'V_dc0':>8}{'J [kJ]':>10}{'km/kWh':>9}{'benefit':>10}"
        + (f" |{'J [kJ]':>9}{'km/kWh':>8}{'benefit':>9}{'J implied':>11}" if paper_too else ""),
    ]
    for name, r in results.items():
        s = r.summary()
        line = (
            f"{name:<10}{r.soc0 * 100:>5.0f}%{s['vdc_start_v']:>7.1f}V{r.energy_kj:>10.1f}{r.km_per_kwh:>9.3f}"
            f"{pct(benefit_pct(r, reference)):>10}"
        )
        if paper_too:
            p_j, p_kmkwh, p_benefit = paper.TABLE6[name]
            line += f" |{p_j:>9.1f}{p_kmkwh:>8.2f}{pct(p_benefit):>9}{paper.implied_energy_kj(p_kmkwh):>11.1f}"
        lines.append(line)
    bound = lossless_motor_km_per_kwh(first)
    lines += ["", "J is battery-terminal energy.", *paper_note(first)]
    if paper_too:
        lines += [
            "'J implied' is the paper's km/kWh turned back into kJ over 3.32 km:",
            "its third J (2380.6 kJ) contradicts its own 4.86 km/kWh.",
        ]
    lines += [
        f"Bound: with lossless motors (same wheel energies, inverter x gear {first.params_chain_efficiency:.1%}, "
        f"{first.aux_w:.0f} W auxiliary) "
        f"this cycle gives at most {bound:.2f} km/kWh.",
    ]
    for name, r in results.items():
        s = r.summary()
        lines.append(
            f"{name:<10}V_dc min {s['vdc_min_v']:.1f} V, SOC end {s['soc_end']:.2%}, wheel traction "
            f"{s['wheel_traction_kj']:.0f} kJ, regen {s['wheel_braking_kj']:.0f} kJ, friction "
            f"{s['friction_brake_kj']:.0f} kJ, max speed error {s['max_speed_error_kmh']:.2f} km/h"
        )
    return "\n".join(lines)
