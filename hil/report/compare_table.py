"""The `compare` command's output: the HIL's Table 6 beside the offline float run and the paper."""

from __future__ import annotations

from typing import Any

from hil.bench.run import HilResult
from hil.report.sim_table import as_json, benefit_pct, beside_the_paper, paper_note, pct
from plant import paper
from plant.simulate import SimResult


def as_compare_json(hil: dict[str, HilResult], offline: dict[str, SimResult]) -> dict[str, Any]:
    """The `sim --json` schema of the HIL runs, plus "timing" per strategy and the offline float energies."""
    doc = as_json({name: h.result for name, h in hil.items()})
    doc["timing"] = {name: h.timing for name, h in hil.items()}
    ref = offline.get("uniform")
    doc["offline_float"] = {
        name: {"energy_kj": r.energy_kj, "km_per_kwh": r.km_per_kwh, "benefit_pct": benefit_pct(r, ref)}
        for name, r in offline.items()
    }
    return doc


def table(hil: dict[str, HilResult], offline: dict[str, SimResult]) -> str:
    first = next(iter(hil.values()))
    r0, t0 = first.result, first.timing
    ref = hil["uniform"].result if "uniform" in hil else None
    ref_off = offline.get("uniform")
    paper_too = beside_the_paper(r0)
    lines = [
        f"vehicle {r0.vehicle} (sha {r0.vehicle_sha}), cycle {r0.cycle}: {r0.distance_km:.3f} km, SOC0 {r0.soc0:.0%}, "
        f"idle loss '{r0.idle_loss}', auxiliary {r0.aux_w:.0f} W; HIL over '{t0['interface']}', clock {t0['clock']}, "
        f"VCU '{r0.controller}'",
        "",
        f"{'':10}{'HIL':^29}|{'offline float':^29}" + (f"|{'paper, Table 6':^27}" if paper_too else ""),
        f"{'strategy':<10}{'J [kJ]':>10}{'km/kWh':>9}{'benefit':>10}|{'J [kJ]':>10}{'km/kWh':>9}{'benefit':>10}"
        + (f"|{'J [kJ]':>9}{'km/kWh':>8}{'benefit':>10}" if paper_too else ""),
    ]
    for name, h in hil.items():
        r, o = h.result, offline[name]
        line = (
            f"{name:<10}{r.energy_kj:>10.1f}{r.km_per_kwh:>9.3f}{pct(benefit_pct(r, ref)):>10}|"
            f"{o.energy_kj:>10.1f}{o.km_per_kwh:>9.3f}{pct(benefit_pct(o, ref_off)):>10}"
        )
        if paper_too:
            p_j, p_kmkwh, p_benefit = paper.TABLE6[name]
            line += f"|{p_j:>9.1f}{p_kmkwh:>8.2f}{pct(p_benefit):>10}"
        lines.append(line)
    return "\n".join([*lines, *paper_note(r0), "", *timing_lines(hil)])


def timing_lines(hil: dict[str, HilResult]) -> list[str]:
    """The bench's figures of each run, a line each (the table's last part; the report shows them alone)."""
    lines = []
    for name, h in hil.items():
        t = h.timing
        lat = t["latency_ms"]
        p50 = "-" if lat["p50"] is None else f"{lat['p50']:.3f}"
        p99 = "-" if lat["p99"] is None else f"{lat['p99']:.3f}"
        rejected = sum(t["frames_rejected"].values())
        worst = max((m["jitter_p99_ms"] for m in t["messages"].values()), default=0.0)
        # under the lockstep clock the cycle times are simulated: exact by construction, nothing to judge
        jitter = "cycle times simulated" if t["clock"] == "lockstep" else f"cycle jitter p99 <= {worst:.3f} ms"
        lines.append(
            f"{name:<10}frames sent {t['frames_sent']}, received {t['frames_received']}, rejected {rejected}; "
            f"latency p50 {p50} ms, p99 {p99} ms; {jitter}; deadline misses {t['deadline_misses']}"
        )
    return lines
