"""PNG figures with matplotlib (Agg, no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from plant.efficiency_maps import EfficiencyMaps

EFFICIENCY_LEVELS = [0.70, 0.80, 0.85, 0.88, 0.90, 0.92, 0.93, 0.94, 0.95, 0.96]


def efficiency_figure(maps: EfficiencyMaps, v_dc: tuple[float, ...], path: Path) -> None:
    """Fig. 5: motor efficiency over speed and torque at each V_dc."""
    fig, axes = plt.subplots(1, len(v_dc), figsize=(5.5 * len(v_dc), 4.5), sharey=True, constrained_layout=True)
    for ax, v in zip(np.atleast_1d(axes), v_dc, strict=False):
        k = int(np.argmin(np.abs(maps.v_dc - v)))
        eta = maps.efficiency[:, :, k].T * 100
        mesh = ax.pcolormesh(maps.speed_rpm, maps.torque_nm, eta, vmin=70, vmax=97, cmap="viridis", shading="auto")
        cs = ax.contour(
            maps.speed_rpm, maps.torque_nm, eta, levels=[x * 100 for x in EFFICIENCY_LEVELS], colors="w", linewidths=0.7
        )
        ax.clabel(cs, fmt="%.0f", fontsize=8)
        ax.plot(maps.speed_rpm, maps.torque_limit_nm[:, k], "k-", lw=1.5, label="torque limit")
        ax.set_title(f"V_dc = {maps.v_dc[k]:.0f} V")
        ax.set_xlabel("motor speed [rpm]")
        ax.legend(loc="upper right", fontsize=8)
    np.atleast_1d(axes)[0].set_ylabel("motor torque [Nm]")
    fig.colorbar(mesh, ax=axes, label="motor efficiency [%]")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def gamma_figure(
    speed_rpm: np.ndarray, demand_nm: np.ndarray, gamma: np.ndarray, v_dc: tuple[float, ...], title: str, path: Path
) -> None:
    """Fig. 11: gamma_opt over motor speed and total wheel-torque demand at each V_dc."""
    fig, axes = plt.subplots(1, len(v_dc), figsize=(5.5 * len(v_dc), 4.5), sharey=True, constrained_layout=True)
    for ax, v, g in zip(np.atleast_1d(axes), v_dc, gamma, strict=False):
        mesh = ax.pcolormesh(speed_rpm, demand_nm, g.T, vmin=0, vmax=0.5, cmap="coolwarm", shading="auto")
        ax.set_title(f"V_dc = {v:.0f} V")
        ax.set_xlabel("motor speed [rpm]")
    np.atleast_1d(axes)[0].set_ylabel("total wheel torque demand T_d [Nm]")
    fig.colorbar(mesh, ax=axes, label="gamma_opt (front share)")
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
