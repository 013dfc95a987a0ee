"""The VCU behind its receive path, driven by arbitrary frame sequences (hypothesis stateful, 1000 steps).

Each step files a drawn mix of frames (well formed with any in-range payload,
a flipped bit, a wrong length, a stale counter, random bytes on any ID) into
the mailbox, steps the Python VCU and the compiled C on the same inputs, and
checks: no exception, C == Python, every command within its DBC range and its
limits, the rate limit, and the mode machine's rules.
"""

from __future__ import annotations

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, rule

from firmware_model import config as c
from firmware_model import lookup
from firmware_model.calibration import CALIBRATION
from firmware_model.vcu import Vcu
from firmware_model.wire_layout import VCU_STATUS, VCU_TRQ_CMD_FL
from hil.ecu.host_c import CVcu
from tests.vcu_inputs import WireTraffic, wire_sequence

SETPOINT = VCU_TRQ_CMD_FL.signals[4]


class VcuOnTheWire(RuleBasedStateMachine):
    longest = 0  # steps of the longest example run

    @initialize(strategy=st.sampled_from([c.UNIFORM, c.VNORM, c.VDCLINK]))
    def start(self, strategy: int) -> None:
        self.vcu = Vcu(CALIBRATION, strategy)
        self.c_vcu = CVcu(VcuOnTheWire.c_library, strategy)
        self.traffic = WireTraffic()
        self.out = None
        self.previous = [0, 0, 0, 0]
        self.modes: list[int] = []

    @rule(seed=st.integers(0, 1 << 16))
    def step(self, seed: int) -> None:
        """One step's frames from a seed (hypothesis's buffer would not hold 1000 steps of drawn frames)."""
        inp = self.traffic.step(seed)
        self.out = self.vcu.step(inp)
        assert self.c_vcu.step(inp) == self.out
        self._check_rate()
        self.previous = list(self.out.setpoint)
        self.modes.append(self.out.vcu_mode)
        VcuOnTheWire.longest = max(VcuOnTheWire.longest, len(self.modes))

    def _check_rate(self) -> None:
        out = self.out
        rate = CALIBRATION.safe_ramp_per_tick if out.vcu_mode == c.SAFE else CALIBRATION.rate_per_tick
        for new, old in zip(out.setpoint, self.previous, strict=True):
            assert abs(new - old) <= rate or new in self._limits()

    def _limits(self) -> tuple[int, ...]:
        motoring, generating = self._vcu_limits()
        return (motoring, -generating, 0)

    def _vcu_limits(self) -> tuple[int, int]:
        s = sorted(self.vcu.store.inv_speed)
        speed = max((s[1] + s[2]) // 2 if (s[1] + s[2]) >= 0 else -((-(s[1] + s[2])) // 2), 0)
        motoring, generating = lookup.torque_limits(CALIBRATION, speed, self.out.vdc_used)
        if self.out.vcu_mode != c.NORMAL:
            motoring = motoring * c.DERATE_Q14 // c.Q14_ONE
            generating = generating * c.DERATE_Q14 // c.Q14_ONE
        return motoring, generating

    @invariant()
    def commands_stay_within_their_range_and_limits(self) -> None:
        if self.out is None:
            return
        motoring, generating = self._vcu_limits()
        for value in self.out.setpoint:
            assert SETPOINT.raw_min <= value <= SETPOINT.raw_max
            assert -generating <= value <= motoring
        gamma = VCU_STATUS.signals[4]
        assert gamma.raw_min <= self.out.gamma <= gamma.raw_max
        assert (self.out.cmd_mode == c.CMD_SAFE_STOP) == (self.out.vcu_mode == c.SAFE)

    @invariant()
    def the_mode_steps_down_only_after_the_recovery_run(self) -> None:
        m = self.modes
        if len(m) >= 2 and m[-1] < m[-2]:
            run = len(m) - 1 - next(i for i in range(len(m) - 2, -1, -1) if i == 0 or m[i - 1] != m[-2])
            assert run >= c.RECOVERY_TICKS, m[-c.RECOVERY_TICKS - 2 :]


def test_the_vcu_survives_arbitrary_frame_sequences_with_its_commands_in_limits(vcu_c):
    VcuOnTheWire.c_library = vcu_c
    VcuOnTheWire.TestCase.settings = settings(
        max_examples=8,
        stateful_step_count=1001,  # the start, then 1000 steps
        deadline=None,
        suppress_health_check=[HealthCheck.large_base_example, HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    VcuOnTheWire.TestCase().runTest()
    assert VcuOnTheWire.longest >= 1000


def test_the_frame_mixes_exercise_both_accepted_and_rejected_frames():
    steps = wire_sequence(0, 1000)
    assert sum(inp.rx_fresh != 0 for inp in steps) > 500
    assert sum(inp.rx_errors & c.RXERR_CRC != 0 for inp in steps) > 50
    assert sum(inp.rx_errors & c.RXERR_COUNTER != 0 for inp in steps) > 50
