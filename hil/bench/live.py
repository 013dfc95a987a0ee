"""What a long HIL run shows on a terminal while it runs: the plant's state, sampled at most twice a second.

The plant node hands a `LiveState` to its watcher (`PlantNode.watch`) no more often than `EVERY_S`; the
command line puts it in its progress bar's status (tqdm, which draws only on a terminal, and not with
--quiet), so a run that is piped or quiet pays one clock read a step.
"""

from __future__ import annotations

from typing import NamedTuple

from dbc import database

EVERY_S = 0.5  # at most twice a second
_MODE = database().get_message_by_name("VCU_STATUS").get_signal_by_name("Vcu_Mode")
MODES = {int(k): str(v) for k, v in _MODE.choices.items()}  # the DBC's VAL_ table


class LiveState(NamedTuple):
    step: int
    time_s: float  # simulated time of the step
    speed_kmh: float
    speed_ref_kmh: float  # the cycle's
    soc: float
    v_dc: float
    gamma: float  # the front share the VCU reported last
    vcu_mode: int  # Vcu_Mode as reported last (-1: no VCU_STATUS yet)
    frames: int  # sent and received by the plant so far
    wall_s: float  # monotonic time of the sample


def status_line(now: LiveState, before: LiveState | None) -> str:
    """One line: speed against the cycle, SOC, V_dc, gamma, the VCU's mode and the frames per second."""
    fps = "-"
    if before is not None and now.wall_s > before.wall_s:
        fps = f"{(now.frames - before.frames) / (now.wall_s - before.wall_s):,.0f}"
    mode = MODES.get(now.vcu_mode, "-")
    return (
        f"t {now.time_s:6.1f} s  v {now.speed_kmh:5.1f}/{now.speed_ref_kmh:5.1f} km/h  SOC {100 * now.soc:5.2f} %  "
        f"V_dc {now.v_dc:5.1f} V  gamma {now.gamma:4.2f}  {mode}  {fps} frames/s"
    )


class LiveView:
    """The watcher the command line gives a run: the status line into a tqdm bar's postfix."""

    def __init__(self, bar) -> None:
        self.bar = bar
        self.last: LiveState | None = None

    def __call__(self, now: LiveState) -> None:
        self.bar.set_postfix_str(status_line(now, self.last), refresh=True)
        self.last = now
