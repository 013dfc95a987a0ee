"""A user's own HIL tests with the `hil_bench` fixture (the shuttle-hil pytest plugin, loaded when the package
is installed):

    python -m pytest examples/test_my_vcu.py            # or --hil-interface socketcan --hil-channel vcan0
"""

from __future__ import annotations


def test_the_vcu_follows_the_first_half_minute_of_the_cycle(hil_bench):
    run = hil_bench.run(duration_s=30, strategy="vdclink", controller="fixed")
    assert run.result.max_speed_error_kmh < 2.0
    assert run.timing["deadline_misses"] == 0


def test_a_lost_torque_command_stream_is_survived(hil_bench):
    lost = hil_bench.fault("loss_burst", target="VCU_TRQ_CMD_FL", start_s=10, duration_s=0.5)
    run = hil_bench.run(duration_s=20, faults=[lost])
    assert run.result.max_speed_error_kmh < 2.0  # the inverter's torque held up: the bus kept to the cycle
