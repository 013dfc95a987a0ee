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


def table(report: dict[str, Any]) -> str:
    head = (
        f"{'fault':<12} {'target':<14} {'seed':>4} {'at s':>7} {'detected':>8} {'ms':>6} {'FTTI':>6} "
        f"{'reaction':<9} {'DTC':<11} {'recov ms':>8} {'energy %':>8} {'v err km/h':>10} {'max dT Nm':>9} "
        f"{'violations':>10}"
    )
    rows = [
        f"{r['fault']:<12} {r['target']:<14} {r['seed']:>4} {r['start_s']:>7.2f} {_yes(r['detected']):>8} "
        f"{_ms(r['detection_ms']):>6} {_ms(r['ftti_ms']):>6} {r['reaction']:<9} {_dtc(r):<11} "
        f"{_ms(r['recovery_ms']):>8} "
        f"{r['energy_change_pct']:>+8.2f} {r['speed_error_kmh']:>10.2f} {r['max_torque_error_nm']:>9.2f} "
        f"{r['limit_violations']:>10d}"
        for r in report["results"]
    ]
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
    return "\n".join([head, "-" * len(head), *rows, "", *foot])
