"""Shared fixtures: the loss map and full-cycle runs are built once per session."""

from __future__ import annotations

import pytest

from plant.cycle import load_shipped
from plant.maps import default_map
from plant.params import DEFAULT
from plant.simulate import SimResult, simulate


@pytest.fixture(scope="session")
def loss_map():
    return default_map(DEFAULT)


@pytest.fixture(scope="session")
def manhattan():
    return load_shipped("manhattan")


@pytest.fixture(scope="session")
def manhattan_runs(manhattan, loss_map) -> dict[tuple[str, str], SimResult]:
    """Full Manhattan runs at SOC 20 %: (strategy, idle_loss) -> result."""
    runs = {}
    for idle in ("paper", "physical"):
        for strategy in ("uniform", "vnorm", "vdclink"):
            if idle == "physical" and strategy == "uniform":
                runs[(strategy, idle)] = runs[(strategy, "paper")]  # no motor idles under uniform
                continue
            runs[(strategy, idle)] = simulate(manhattan, strategy, idle, 0.20, loss_map=loss_map)
    return runs


@pytest.fixture(scope="session")
def wire_c(tmp_path_factory):
    """The generated wire C, compiled with -std=c99 -Wall -Wextra -Werror -pedantic."""
    from dbc.cbuild import build_wire_library
    from tests.wire_c import WireC

    return WireC(build_wire_library(tmp_path_factory.mktemp("wire_c")))
