"""The live view of a long run: sampled at most twice a second, on a terminal only (checked under tmux)."""

from __future__ import annotations

import itertools
import shutil
import subprocess
import sys
import time
import uuid

import pytest

from firmware_model.calibration import CALIBRATION
from firmware_model.config import NORMAL, VDCLINK
from firmware_model.vcu import Vcu
from hil.bench.live import EVERY_S, LiveState, status_line
from hil.bench.run import run_in_process
from plant.params import DEFAULT

SHUTTLE_HIL = [sys.executable, "-m", "hil.cli"]


def test_the_plant_node_samples_its_state_at_most_twice_a_second(manhattan, loss_map):
    seen: list[LiveState] = []
    t0 = time.monotonic()
    run = run_in_process(manhattan.truncated(60.0), "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT, loss_map,
                         watch=seen.append, keep_trace=False)  # fmt: skip
    wall_s = time.monotonic() - t0
    assert 1 <= len(seen) <= wall_s / EVERY_S + 1
    assert all(b.wall_s - a.wall_s >= EVERY_S for a, b in itertools.pairwise(seen))
    assert seen[0].step == 0 and [s.step for s in seen] == sorted(s.step for s in seen)
    last = seen[-1]
    if len(seen) > 1:  # past the first step the VCU has reported, and the plant's state moves
        assert last.vcu_mode == NORMAL and last.frames > seen[0].frames
        assert abs(last.speed_kmh - last.speed_ref_kmh) < 2.0 and 0.0 < last.soc < 0.2 + 1e-9
    assert run.result.distance_km > 0


def test_the_status_line_names_speed_soc_vdc_gamma_mode_and_frames_per_second():
    before = LiveState(100, 1.0, 10.0, 10.5, 0.2, 82.0, 0.5, 0, 1000, 5.0)
    now = LiveState(200, 2.0, 12.34, 12.5, 0.1987, 81.25, 0.0, NORMAL, 3000, 5.5)
    line = status_line(now, before)
    assert "v  12.3/ 12.5 km/h" in line and "SOC 19.87 %" in line and "V_dc  81.2 V" in line
    assert "gamma 0.00" in line and "NORMAL" in line and "4,000 frames/s" in line
    assert "- frames/s" in status_line(now, None)


def test_no_live_view_when_the_output_is_not_a_terminal():
    done = subprocess.run([*SHUTTLE_HIL, "compare", "--duration", "20", "--strategy", "vdclink"],
                          capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "frames/s" not in done.stderr and "frames/s" not in done.stdout


@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux not installed (apt install tmux)")
def test_the_live_view_shows_the_runs_state_on_a_terminal():
    session = f"shuttle-hil-live-{uuid.uuid4().hex[:8]}"
    command = " ".join([*SHUTTLE_HIL, "compare", "--strategy", "vdclink", "--duration", "300"])
    subprocess.run(["tmux", "new-session", "-d", "-s", session, "-x", "230", "-y", "12", f"{command}; sleep 60"],
                   check=True)  # fmt: skip
    try:
        screens = []
        give_up = time.monotonic() + 120
        while time.monotonic() < give_up:
            screen = subprocess.run(["tmux", "capture-pane", "-p", "-t", session], capture_output=True, text=True,
                                    check=True).stdout  # fmt: skip
            screens.append(screen)
            if "frames/s" in screen and "NORMAL" in screen and "km/h" in screen and "t " in screen:
                break
            time.sleep(0.5)
        line = next((ln for ln in screens[-1].splitlines() if "frames/s" in ln), "")
        assert "SOC" in line and "V_dc" in line and "gamma" in line and "NORMAL" in line, screens[-1]
    finally:
        subprocess.run(["tmux", "kill-session", "-t", session], check=False)
