"""`shuttle-hil report`: one HTML page with its PNGs, from the HIL comparison and the fault campaign.

The directory it writes is self-contained: `index.html` names its pictures by
relative path, styles itself inline and loads nothing from the network.
"""

from __future__ import annotations

import html
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil.bench.run import HilResult
from hil.bench.timing import Timing
from hil.report import campaign_table, run_figures, sections, sweep_table
from hil.report.compare_table import timing_lines
from hil.report.map_figures import efficiency_figure, gamma_figure
from hil.report.sim_table import beside_the_paper, paper_note, paper_run
from plant.efficiency_maps import efficiency_maps, gamma_maps, gamma_voltages
from plant.maps import LossMap
from plant.params import Params
from plant.simulate import SimResult

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1180px; margin: 2em auto; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 2em; border-bottom: 1px solid #ccc; }
img { max-width: 100%; border: 1px solid #ddd; } pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; }
table { border-collapse: collapse; font-size: 0.85em; } td, th { border: 1px solid #ccc; padding: 2px 6px; }
th { background: #eee; } td.num { text-align: right; } .bad { background: #fdd; } .note { color: #555; }
"""


SWEEP_CAPTION = (
    "km/kWh over the uniform split at each initial SOC (offline, float), a panel a cycle (the shipped bus cycles "
    "beside the report's): the paper shows one point, Manhattan at 20 %."
)


@dataclass
class ReportInputs:
    hil: dict[str, HilResult]  # the compare run, per strategy
    offline: dict[str, SimResult]  # the offline float runs
    traces_from: str  # what the Fig. 15/16 traces are: the HIL runs, or offline runs of the same firmware
    realtime: Timing | None  # a short real-time run's measurements (None: not run)
    faults: dict[str, Any] | None  # the campaign's report (`hil.faults.campaign.campaign`)
    pil: dict[str, Any] | str | None = None  # `hil.ecu.target_figures.measure`, or why it was not measured
    sweep: list[dict[str, Any]] | None = None  # `hil.batch.sweep.run`'s rows over the initial SOC (None: not run)
    by_convention: dict[str, dict[str, SimResult]] | None = None  # offline float runs per idle-loss convention
    realtime_s: float = 0.0  # how long the real-time run was
    version: str = "unknown"
    command: tuple[str, ...] = ()  # the command line that made the report


def write(out: Path, inputs: ReportInputs, params: Params, lm: LossMap, idle_paper: bool) -> list[Path]:
    """Figures and index.html into `out`; the paths written."""
    out.mkdir(parents=True, exist_ok=True)
    results = {name: h.result for name, h in inputs.hil.items()}
    maps = efficiency_maps(params)
    written = {
        "fig5_efficiency.png": lambda p: efficiency_figure(maps, gamma_voltages(params.battery), p),
        "fig11_gamma_opt.png": lambda p: gamma_figure(
            *gamma_maps(params, lm, idle_paper), gamma_voltages(params.battery),
            "gamma_opt (front share) of the optimiser", p,
        ),
        "fig15_operating_points.png": lambda p: run_figures.operating_points_figure(results, maps, params, p),
        "fig16_traces.png": lambda p: run_figures.traces_figure(results, p),
        "fig16_zoom.png": lambda p: run_figures.traces_figure(results, p, run_figures.zoom_window(results)),
        "hil_timing.png": lambda p: run_figures.timing_figure(
            {name: h.samples for name, h in inputs.hil.items()}, inputs.realtime, p
        ),
    }
    if inputs.sweep is not None:
        written["benefit_vs_soc.png"] = lambda p: sweep_table.benefit_figure(inputs.sweep, p)
    paths = []
    for name, draw in written.items():
        draw(out / name)
        paths.append(out / name)
    page = out / "index.html"
    page.write_text(_html(inputs, gamma_voltages(params.battery)), encoding="utf-8")
    return [*paths, page]


def _figure(name: str, caption: str) -> str:
    return f'<figure><img src="{name}" alt="{html.escape(caption)}"><figcaption>{caption}</figcaption></figure>'


def _faults_table(results: list[dict[str, Any]]) -> str:
    """The scenarios' verdicts; attacks with the commands they got past the authentic demand's."""
    cols = (
        ("fault", "fault"), ("target", "target"), ("seed", "seed"), ("start_s", "at [s]"), ("detected", "detected"),
        ("detection_ms", "detection [ms]"), ("ftti_ms", "FTTI [ms]"), ("within_ftti", "within FTTI"),
        ("reaction", "reaction"), ("recovery_ms", "recovery [ms]"), ("energy_change_pct", "energy [%]"),
        ("speed_error_kmh", "speed error [km/h]"), ("max_torque_error_nm", "max torque error [Nm]"),
        ("limit_violations", "limit violations"), ("dtcs", "DTCs set"),
        *((("beyond_authentic", "steps past the authentic demand"),) if results[0].get("beyond_authentic") is not None
          else ()),
    )  # fmt: skip
    keys = [k for k, _ in cols]

    def bad(i: int, j: int) -> bool:
        r, key = results[i], keys[j]
        return bool(
            (key in ("limit_violations", "beyond_authentic") and r[key]) or (key == "detected" and not r[key])
            or (key in ("detection_ms", "within_ftti") and r["within_ftti"] is False)
        )  # fmt: skip

    rows = [[", ".join(r[k]) if k == "dtcs" else r[k] for k in keys] for r in results]
    return sections.table([label for _, label in cols], rows, bad=bad)


def _pil_section(pil: dict[str, Any] | str) -> str:
    if isinstance(pil, str):
        return f"<p class='note'>Not measured: {html.escape(pil)}.</p>"
    i = pil["instructions_per_step"]
    rows = [
        ("run", f"{pil['cycle']}, {pil['strategy']}, {i['steps']} steps, {pil['energy_kj']:.1f} kJ "
                "(the same as the Python model's over the same bus)"),
        ("flash, RAM", f"{pil['flash_bytes']} B, {pil['ram_bytes']} B (of which stack region "
                       f"{pil['stack_region_bytes']} B)"),
        ("stack used (painted)", f"{pil['stack_used_bytes']} B"),
        ("instructions per step", f"mean {i['mean']:.0f}, p99 {i['p99']:.0f}, max {i['max']} (step "
                                  f"{i['worst_step']}), to {i['resolution_instructions']}"),
        ("worst step on silicon", f"{i['worst_step_us']:.1f} us at {i['clock_hz'] / 1e6:.0f} MHz with CPI "
                                  f"{i['assumed_cpi']}: {i['worst_step_pct_of_period']:.2f} % of the 10 ms period "
                                  f"(budget 1 %, {i['budget_cycles']} cycles: "
                                  f"{'met' if i['within_budget'] else 'exceeded'})"),
    ]  # fmt: skip
    body = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in rows)
    return (
        "<p class='note'>The VCU as Cortex-M4 firmware (arm-none-eabi-gcc -O2) in QEMU's mps2-an386, a node on "
        "the bus; -icount shift=0 makes SysTick count one per 40 instructions.</p>"
        f"<table>{body}</table>"
    )


def _html(inputs: ReportInputs, volts: tuple[float, ...]) -> str:
    """The page; `volts`: the figures' V_dc (Fig. 11's three, the middle one V_norm)."""
    first = next(iter(inputs.hil.values()))
    r0 = first.result
    paper_too = beside_the_paper(r0)
    shown = ", ".join(f"{v:g}" for v in volts[:-1]) + f" and {volts[-1]:g} V"
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>shuttle-hil report: {html.escape(r0.vehicle)}, {html.escape(r0.cycle)}</title>"
        f"<style>{STYLE}</style></head><body>",
        f"<h1>shuttle-hil: {html.escape(r0.vehicle)} on {html.escape(r0.cycle)} at SOC {r0.soc0:.0%}</h1>",
        f"<p class='note'>Vehicle '{html.escape(r0.vehicle)}', sha {html.escape(r0.vehicle_sha)}.</p>",
        "<p class='note'>Torque split between the axles (gamma, front share) for the least electric power, with motor "
        "maps that depend on the DC-link voltage. The plant and the VCU run as two CAN nodes talking only in the "
        "DBC's frames.</p>",
        "<h2>Energy over the cycle (Table 6)</h2>",
        sections.table6(inputs.hil, inputs.offline, paper_too),
        *[f"<p class='note'>{html.escape(line)}</p>" for line in paper_note(r0)],
        *(["<h3>The paper's Table 6 contradicts itself</h3>", sections.contradiction()] if paper_run(r0) else []),
        "<h2>Motor efficiency maps (Fig. 5)</h2>",
        _figure("fig5_efficiency.png", f"Motor efficiency over speed and torque at {shown} DC link."),
        "<h2>gamma_opt (Fig. 11)</h2>",
        _figure("fig11_gamma_opt.png", "The front share that minimises electric power, per speed and demand."),
        "<h2>Operating points (Fig. 15)</h2>",
        _figure(
            "fig15_operating_points.png",
            f"Front and rear motor operating points on the cycle over the {volts[1]:g} V efficiency map "
            f"({inputs.traces_from}).",
        ),
        "<h2>Time traces (Fig. 16)</h2>",
        _figure("fig16_traces.png", f"Speed, gamma, V_dc, SOC and battery energy ({inputs.traces_from})."),
        _figure("fig16_zoom.png", f"The same, {run_figures.ZOOM_S:.0f} s around the highest speed: gamma's steps."),
        "<h2>Idle motors: the paper's convention and the physical one</h2>",
        sections.idle_loss(inputs.by_convention["paper"], inputs.by_convention["physical"])
        if inputs.by_convention
        else "",
        "<h2>The bench's timing</h2>",
        f"<pre>{html.escape(chr(10).join(timing_lines(inputs.hil)))}</pre>",
        "<h3>Real time</h3>",
        sections.realtime(inputs.realtime.summary() if inputs.realtime is not None else None, inputs.realtime_s),
        _figure(
            "hil_timing.png",
            "Lockstep: wall time from HIL_TICK to the VCU's HIL_TICK_ACK per step."
            + (" Real time: cycle times of a plant and a VCU message." if inputs.realtime is not None else ""),
        ),
    ]
    if inputs.sweep is not None:
        parts += [
            "<h2>The benefit against the initial SOC</h2>",
            _figure("benefit_vs_soc.png", SWEEP_CAPTION),
            f"<pre>{html.escape(sweep_table.summary(inputs.sweep))}</pre>",
        ]
    if inputs.pil is not None:
        parts += ["<h2>The ECU on its target (processor in the loop)</h2>", _pil_section(inputs.pil)]
    if inputs.faults is not None:
        parts += [
            "<h2>Fault campaign</h2>",
            sections.campaign_scope(inputs.faults),
            *(f"<p>{html.escape(line)}.</p>" for line in campaign_table.footer(inputs.faults)),
        ]
        attacks = campaign_table.attacks_of(inputs.faults)
        faults = [r for r in inputs.faults["results"] if r not in attacks]
        parts += [_faults_table(faults)] if faults else []
        if attacks:
            bus = html.escape(inputs.faults.get("bus", "classical CAN"))
            parts += [f"<h3>Attacks: a hostile node without the keys ({bus})</h3>", _faults_table(attacks)]
    parts += ["<h2>Provenance</h2>", sections.provenance(inputs.version, inputs.command), "</body></html>"]
    return "\n".join(parts)
