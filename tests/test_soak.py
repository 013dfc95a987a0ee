"""Long runs: the bench's timing summed up as it goes (memory flat however long the run; `bench/soak.py` measures
the 10-hour run), and a short soak as CI's version of it."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

from firmware_model.calibration import CALIBRATION
from firmware_model.config import VDCLINK
from firmware_model.tx_map import COMMAND_IDS
from firmware_model.vcu import Vcu
from firmware_model.wire_layout import MESSAGES
from hil.bench.run import run_in_process
from hil.bench.timing import TOLERANCE, Timing
from plant.params import DEFAULT


def test_the_summary_from_sums_is_what_numpy_makes_of_the_samples_to_the_microsecond():
    rng = np.random.default_rng(7)
    timing = Timing()
    fid = COMMAND_IDS[0]
    times = np.cumsum(0.010 + rng.normal(0.0, 0.0015, 5000).clip(-0.009, 0.030))
    for t in times:
        timing.arrived(fid, float(t))
    for lat in rng.exponential(0.0004, 3000):
        timing.latency_taken(float(lat))
    got = timing.summary()
    cycle = np.diff(times)
    off = np.abs(cycle - 0.010)
    msg = got["messages"][MESSAGES[fid].name]
    assert msg["mean_ms"] == pytest.approx(np.mean(cycle) * 1e3, rel=1e-9)
    assert msg["max_ms"] == pytest.approx(np.max(cycle) * 1e3, rel=1e-12)
    assert msg["jitter_p99_ms"] == pytest.approx(np.percentile(off, 99, method="inverted_cdf") * 1e3, abs=1e-3)
    assert msg["late"] == int(np.sum(cycle > (1 + TOLERANCE) * 0.010))
    assert msg["within_tolerance_pct"] == pytest.approx(100 * np.mean(off <= TOLERANCE * 0.010))
    lat = np.asarray(timing.latency_s)
    for q in (50, 99):
        assert got["latency_ms"][f"p{q}"] == pytest.approx(np.percentile(lat, q, method="inverted_cdf") * 1e3, abs=1e-3)


def test_a_streamed_run_keeps_no_timing_samples_and_sums_them_up_as_a_run_that_keeps_them(manhattan, loss_map):
    def run(keep: bool):
        return run_in_process(manhattan.truncated(20.0), "vdclink", Vcu(CALIBRATION, VDCLINK), "fixed", DEFAULT,
                              loss_map, keep_trace=keep)  # fmt: skip

    kept, streamed = run(True), run(False)
    assert not streamed.samples.arrivals and not streamed.samples.latency_s
    assert sum(len(v) for v in kept.samples.arrivals.values()) == kept.timing["frames_sent"] + kept.timing[
        "frames_received"]  # fmt: skip
    wall = ("latency_ms", "channel")  # wall-clock latency and the bus of its own differ; cycle times do not
    assert {k: v for k, v in streamed.timing.items() if k not in wall} == {
        k: v for k, v in kept.timing.items() if k not in wall
    }


def test_a_short_soak_reports_its_memory_and_the_log_size_its_frames_predict():
    out = subprocess.run(
        [sys.executable, "-m", "bench.soak", "--hours", "0.05"], capture_output=True, text=True, timeout=600,
        check=True,
    ).stdout  # fmt: skip
    rss = [float(x) for x in re.findall(r"min of cycle: RSS +([\d.]+) MB", out)]
    assert len(rss) == 1  # 3 minutes: the 1-minute mark (10 and 60 are the bench's)
    done = re.search(r"(\d+) frames logged, ([\d.]+) MB \(predicted ([\d.]+) MB\)", out)
    assert done is not None, out
    assert float(done[2]) == pytest.approx(float(done[3]), rel=0.01)
