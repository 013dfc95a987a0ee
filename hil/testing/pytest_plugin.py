"""pytest plugin (entry point `pytest11` `shuttle_hil`): the bench as fixtures for a user's own HIL tests.

    def test_my_vcu_follows_the_cycle(hil_bench):
        assert hil_bench.run(duration_s=30).result.max_speed_error_kmh < 2.0

`hil_bench` is a `hil.testing.bench.Bench`, one per session, on the bus `--hil-interface/--hil-channel` name
(default: python-can's configuration, else the in-process virtual bus; an interface python-can does not know
stops the run at its start). Loading the plugin imports nothing of the bench: a pytest run that does not ask for
the fixture pays nothing.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("shuttle-hil", "the shuttle-hil bench (fixture hil_bench)")
    group.addoption("--hil-interface", default=None, help="python-can interface of hil_bench's runs")
    group.addoption("--hil-channel", default=None, help="python-can channel of hil_bench's runs")


def pytest_configure(config: pytest.Config) -> None:
    """A --hil-interface python-can does not know stops the run at its start (not every test's setup in turn)."""
    interface = config.getoption("--hil-interface", default=None)
    if interface is not None:
        from can.interfaces import VALID_INTERFACES

        if interface not in VALID_INTERFACES:
            known = ", ".join(sorted(VALID_INTERFACES))
            raise pytest.UsageError(f"--hil-interface {interface!r} is not a python-can interface (one of {known})")


@pytest.fixture(scope="session")
def hil_bench(request: pytest.FixtureRequest) -> Iterator[object]:
    """A `hil.testing.bench.Bench` for the session (its loss map built once; the C and the firmware from their
    caches)."""
    from hil.bench.bus_config import BusConfig
    from hil.testing.bench import Bench

    bus = BusConfig(request.config.getoption("--hil-interface"), request.config.getoption("--hil-channel"))
    yield Bench(bus=bus)
