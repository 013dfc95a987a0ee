"""The fault campaign as a table (`--json` prints the report itself)."""

from __future__ import annotations

from typing import Any

ROW_KEYS = (
    "fault", "target", "seed", "start_s", "detected", "detection_ms", "ftti_ms", "within_ftti", "reaction",
    "recovery_ms", "energy_change_pct", "speed_error_kmh", "max_torque_error_nm", "limit_violations",
    "dtcs", "dtc_expected", "dtc_ok",
)  # fmt: skip


def check(report: object) -> None:
    """A `faults --json` report, or ValueError naming what is missing."""
    if not isinstance(report, dict) or not isinstance(report.get("results"), list):
        raise ValueError("no 'results' list (write it with `shuttle-hil faults --json`)")
    for key in ("cycle", "baseline"):
        if key not in report:
            raise ValueError(f"no '{key}'")
    for i, row in enumerate(report["results"]):
        missing = [k for k in ROW_KEYS if not isinstance(row, dict) or k not in row]
        if missing:
            raise ValueError(f"result {i} has no '{missing[0]}'")


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f}"


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _dtc(row: dict[str, Any]) -> str:
    """The DTC the fault must set: "U0001-83" when set, "no U0001-83" when not, "-" when none is expected."""
    if row["dtc_expected"] is None or row["dtc_ok"] is None:
        return "-"
    return row["dtc_expected"] if row["dtc_ok"] else f"no {row['dtc_expected']}"


def _beyond(row: dict[str, Any]) -> str:
    """An attack's commands past the authentic demand's, as its last column (nothing for a fault)."""
    return "" if row.get("beyond_authentic") is None else f" {row['beyond_authentic']:>8d}"


def _part(rows: list[dict[str, Any]]) -> list[str]:
    head = (
        f"{'fault':<14} {'target':<14} {'seed':>4} {'at s':>7} {'detected':>8} {'ms':>6} {'FTTI':>6} "
        f"{'reaction':<9} {'DTC':<11} {'recov ms':>8} {'energy %':>8} {'v err km/h':>10} {'max dT Nm':>9} "
        f"{'violations':>10}"
    )
    out = [
        f"{r['fault']:<14} {r['target']:<14} {r['seed']:>4} {r['start_s']:>7.2f} {_yes(r['detected']):>8} "
        f"{_ms(r['detection_ms']):>6} {_ms(r['ftti_ms']):>6} {r['reaction']:<9} {_dtc(r):<11} "
        f"{_ms(r['recovery_ms']):>8} "
        f"{r['energy_change_pct']:>+8.2f} {r['speed_error_kmh']:>10.2f} {r['max_torque_error_nm']:>9.2f} "
        f"{r['limit_violations']:>10d}{_beyond(r)}"
        for r in rows
    ]
    if any(r.get("beyond_authentic") is not None for r in rows):
        head += f" {'beyond':>8}"
    return [head, "-" * len(head), *out]


def table(report: dict[str, Any]) -> str:
    """The faults, then the attacks (their `beyond`: commands past the authentic demand's), then the totals."""
    attacks = attacks_of(report)
    faults = [r for r in report["results"] if r not in attacks]
    parts = _part(faults) if faults or not attacks else []
    if attacks:
        bus = report.get("bus", "classical CAN")
        parts += [*([""] if parts else []), f"attacks (a hostile node without the keys; {bus}):",
                  *_part(attacks)]  # fmt: skip
    return "\n".join([*parts, "", *footer(report)])


def attacks_of(report: dict[str, Any]) -> list[dict[str, Any]]:
    """The scenarios that were attacks (they have a `beyond_authentic` verdict)."""
    return [r for r in report["results"] if r.get("beyond_authentic") is not None]


def footer(report: dict[str, Any]) -> list[str]:
    """The campaign's totals, and the attacks' when it had any."""
    attacks = attacks_of(report)
    base = report["baseline"]
    late = [r for r in report["results"] if r["within_ftti"] is False]
    total = sum(r["limit_violations"] for r in report["results"]) + base["limit_violations"]
    judged = [r for r in report["results"] if r["dtc_ok"] is not None]
    foot = [
        f"cycle {report['cycle']}: fault-free run {base['energy_kj']:.1f} kJ, {base['limit_violations']} violations; "
        f"{len(report['results'])} scenarios, {sum(r['detected'] for r in report['results'])} detected, "
        f"{len(late)} later than their FTTI, {total} limit violations in all; "
        f"{sum(r['dtc_ok'] for r in judged)} of {len(judged)} set the DTC their fault must set",
    ]
    if attacks:
        through = [r for r in attacks if r["beyond_authentic"]]
        foot.append(f"attacks: {len(attacks) - len(through)} of {len(attacks)} got no torque command past the "
                    f"authentic demand's" + (f"; through: {', '.join(sorted({r['fault'] for r in through}))}"
                                              if through else ""))  # fmt: skip
    return foot
