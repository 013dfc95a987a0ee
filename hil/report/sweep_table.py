"""The sweep's output: the tidy table (one row a run; CSV or Parquet), a summary and the benefit-vs-SOC figure."""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path
from typing import Any

FORMATS = (".csv", ".parquet")


def _flat(row: dict[str, Any]) -> dict[str, Any]:
    return {**row, "warnings": "; ".join(row["warnings"])}


def write(rows: list[dict[str, Any]], path: Path) -> None:
    """The table in the format the suffix names; Parquet through pyarrow (`pip install ".[sweep]"`)."""
    flat = [_flat(r) for r in rows]
    if path.suffix.lower() == ".parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise ValueError("--out .parquet needs pyarrow: pip install 'shuttle-hil[sweep]'") from None
        pq.write_table(pa.Table.from_pylist(flat), path)
        return
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(flat[0]))
        writer.writeheader()
        writer.writerows(flat)


def _curves(rows: list[dict[str, Any]]) -> dict[tuple, list[tuple[float, float]]]:
    """(vehicle, cycle, idle loss, controller, aux, resistance, strategy, tables) -> [(SOC, benefit %)], the
    optimised only."""
    out: dict[tuple, list[tuple[float, float]]] = defaultdict(list)
    for r in rows:
        if r["strategy"] != "uniform" and r["benefit_pct"] is not None:
            key = (r["vehicle"], r["cycle"], r["idle_loss"], r["controller"], r["aux_w"], r["battery_r_mohm"],
                   r["strategy"], r["tables"])  # fmt: skip
            out[key].append((r["soc0"], r["benefit_pct"]))
    return {k: sorted(v) for k, v in out.items()}


def summary(rows: list[dict[str, Any]]) -> str:
    """One line a curve: its benefit at each SOC."""
    lines = [f"{len(rows)} runs; km/kWh benefit over the uniform split at each initial SOC:"]
    for (vehicle, cycle, idle, ctrl, aux, r_mohm, strategy, tables), points in _curves(rows).items():
        where = f"{vehicle}, {cycle}, {idle}, {ctrl}" + (f" ({tables})" if tables != "none" else "")
        where += f", {aux:g} W, {r_mohm:g} mOhm, {strategy}"
        lines.append(f"  {where:60s} " + "  ".join(f"{soc:.2f}: {b:+.2f} %" for soc, b in points))
    warnings = sorted({w for r in rows for w in r["warnings"]})
    lines += [f"  warning: {w}" for w in warnings]
    return "\n".join(lines)


MIN_SPAN_PCT = 0.2  # a flatter panel is drawn over this span of benefit, so rounding noise does not fill it


def _readable_axis(ax: Any) -> None:
    """A curve that barely moves is shown flat, not magnified under a '1e-12 + 5.07' offset."""
    low, high = ax.get_ylim()
    if high - low < MIN_SPAN_PCT:
        middle = (low + high) / 2
        ax.set_ylim(middle - MIN_SPAN_PCT / 2, middle + MIN_SPAN_PCT / 2)


def benefit_figure(rows: list[dict[str, Any]], path: Path) -> None:
    """The benefit over the uniform split against the initial SOC: a panel a vehicle (row) and cycle (column), a
    line a strategy and convention (and controller, load, resistance, tables when the sweep varies them)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = _curves(rows)
    vehicles = list(dict.fromkeys(k[0] for k in curves)) or [""]
    cycles = list(dict.fromkeys(k[1] for k in curves)) or [""]
    fig, axes = plt.subplots(len(vehicles), len(cycles), figsize=(5.5 * len(cycles), 4.0 * len(vehicles)),
                             squeeze=False, constrained_layout=True)  # fmt: skip
    for row, vehicle in enumerate(vehicles):
        mine = [k for k in curves if k[0] == vehicle]  # a vehicle's own load and resistance are no variation
        varied = [i for i in (3, 4, 5, 7) if len({k[i] for k in mine}) > 1]
        for ax, cycle in zip(axes[row], cycles, strict=True):
            for key, points in curves.items():
                if key[:2] != (vehicle, cycle):
                    continue
                label = ", ".join([key[6], key[2], *(f"{key[i]:g}" if i in (4, 5) else str(key[i]) for i in varied)])
                soc, benefit = zip(*points, strict=True)
                ax.plot([100 * s for s in soc], benefit, marker="o", label=label)
            ax.set_title(f"{vehicle}, {cycle}")
            ax.set_xlabel("initial SOC (%)")
            ax.set_ylabel("km/kWh over uniform (%)")
            ax.grid(True, alpha=0.3)
            _readable_axis(ax)
            if ax.lines:
                ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
