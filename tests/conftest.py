"""Shared fixtures: the loss map and full-cycle runs are built once per session (once per run under xdist)."""

from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings

from dbc.scaling import UNIT
from plant.cycle import load_shipped
from plant.maps import default_map
from plant.params import DEFAULT
from plant.simulate import SimResult, simulate
from tests.docs_blocks import BUILD_TIME
from tests.once import computed_once
from tests.xcp_slave import xcp_lib, xcp_slave  # noqa: F401 (fixtures of tests/test_xcp*.py)

# no test times the code (speed is the benchmarks' job, bench/): the first call of a plant kernel compiles or
# loads it from numba's cache (plant.jit), which hypothesis's default 200 ms deadline would call a failure
settings.register_profile("untimed", deadline=None)
settings.load_profile("untimed")
_SESSION_START = {}


def pytest_sessionstart(session: pytest.Session) -> None:
    import time

    _SESSION_START["t"] = time.time()


def pytest_terminal_summary(terminalreporter) -> None:
    """The documentation site's build time, if this run built it (issue: keep it under a minute)."""
    if BUILD_TIME.is_file() and BUILD_TIME.stat().st_mtime >= _SESSION_START.get("t", 0.0):
        took = BUILD_TIME.read_text().strip()
        terminalreporter.write_line(f"docs: the site built in {took} s (sphinx-build -W --keep-going)")


@pytest.fixture(scope="session", autouse=True)
def plant_kernels_compiled():
    """The plant's kernels compiled (a machine's first run, about 15 s) or loaded from numba's cache before the
    first test, in this tree and in the installed copy that the CLI's processes import, so that no test's
    timeout (a node waiting for its peer across processes) meets the compile (`plant.jit`)."""
    from plant.allocation import FloatController
    from plant.simulate import load_kernels
    from plant.split import make_strategy

    lm, cycle = default_map(DEFAULT), load_shipped("manhattan").truncated(2.0)
    load_kernels(DEFAULT, lm)
    for strategy in ("uniform", "vnorm"):
        simulate(cycle, strategy, loss_map=lm)
        simulate(
            cycle,
            strategy,
            loss_map=lm,
            controller=FloatController(
                DEFAULT, lm, make_strategy(strategy, "paper", DEFAULT), True, 400.0
            ),
        )
    script = shutil.which("shuttle-hil", path=str(Path(sys.executable).parent))
    if script is not None:
        subprocess.run([script, "compare", "--duration", "1", "--quiet"], capture_output=True, timeout=900, check=False)


@pytest.fixture
def logs_from_one_epoch(monkeypatch):
    """The test's logs start at 1970 (SOURCE_DATE_EPOCH=0): two runs' logs then compare line by line."""
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "0")


@pytest.fixture(scope="session")
def loss_map():
    return default_map(DEFAULT)


@pytest.fixture(scope="session")
def manhattan():
    return load_shipped("manhattan")


@pytest.fixture(scope="session")
def manhattan_runs(manhattan, loss_map, tmp_path_factory) -> dict[tuple[str, str], SimResult]:
    """Full Manhattan runs at SOC 20 %: (strategy, idle_loss) -> result."""

    def compute() -> dict[tuple[str, str], SimResult]:
        runs = {}
        for idle in ("paper", "physical"):
            for strategy in ("uniform", "vnorm", "vdclink"):
                if idle == "physical" and strategy == "uniform":
                    runs[(strategy, idle)] = runs[(strategy, "paper")]  # no motor idles under uniform
                    continue
                runs[(strategy, idle)] = simulate(manhattan, strategy, idle, 0.20, loss_map=loss_map)
        return runs

    return computed_once(tmp_path_factory, "manhattan_runs", compute)


# gcov: with SHUTTLE_HIL_C_COVERAGE=DIR the C libraries of the tests are built there with --coverage, and the
# counts are written when pytest exits (`python -m bench.c_coverage DIR` reports them; .ci/run holds the floor)
C_COVERAGE = os.environ.get("SHUTTLE_HIL_C_COVERAGE")
COVERAGE_FLAGS = ("-O0", "--coverage")


def _c_build_dir(tmp_path_factory, name: str) -> tuple[Path, tuple[str, ...]]:
    if not C_COVERAGE:
        return tmp_path_factory.mktemp(name), ()
    out = Path(C_COVERAGE).resolve() / os.environ.get("PYTEST_XDIST_WORKER", "main") / name  # one build a worker
    out.mkdir(parents=True, exist_ok=True)
    return out, COVERAGE_FLAGS


@pytest.fixture(scope="session")
def wire_c(tmp_path_factory):
    """The generated wire C, compiled with -std=c99 -Wall -Wextra -Werror -pedantic."""
    from dbc.cbuild import build_wire_library
    from tests.wire_c import WireC

    return WireC(build_wire_library(*_c_build_dir(tmp_path_factory, "wire_c")))


@pytest.fixture(scope="session")
def secoc_c(tmp_path_factory):
    """The ECU's SecOC room (AES-128, CMAC, SecOC) alone, with UBSan (`tests.secoc_c`)."""
    from tests.secoc_c import SecocC

    return SecocC(*_c_build_dir(tmp_path_factory, "secoc_c"))


@pytest.fixture(scope="session")
def vcu_c(tmp_path_factory):
    """The C VCU (the whole ECU application) with the committed calibration, compiled with the strict flags."""
    from dbc.cbuild import compile_shared
    from firmware_model.calibration import CALIBRATION
    from hil.ecu.host_c import build_library, write_ecu_sources

    out, flags = _c_build_dir(tmp_path_factory, "vcu_c")
    if flags:  # gcov: a build of this run's own
        return build_library(out, CALIBRATION, extra_flags=flags)
    sources = write_ecu_sources(out, CALIBRATION)
    return _built_once(out, lambda lib: compile_shared(sources, lib), "libvcu.so")


@pytest.fixture(scope="session")
def c_library(tmp_path_factory):
    """The host C library of a calibration (another vehicle's): from the disk cache, or with
    SHUTTLE_HIL_C_COVERAGE a build of this run's own, so that its counts (one motor per axle's branches) count."""
    from hil.ecu.host_c import build_library, cached_library

    built: dict[str, Path] = {}

    def library(cal) -> Path:
        if not C_COVERAGE:
            return cached_library(cal)
        if cal.source_hash not in built:
            out, flags = _c_build_dir(tmp_path_factory, f"vcu_c_{cal.source_hash[:12]}")
            built[cal.source_hash] = build_library(out, cal, extra_flags=flags)
        return built[cal.source_hash]

    return library


def _built_once(sources_dir: Path, build, name: str) -> Path:
    """A library built from the sources in sources_dir, shared by every test process on this machine that
    builds the same sources (xdist workers, the mutation runs): kept under the temp directory by the sources'
    hash, written under a name of its own, then renamed into place."""
    import hashlib
    import shutil
    import tempfile

    digest = hashlib.sha256()
    for path in sorted(sources_dir.iterdir()):
        if path.suffix in (".c", ".h"):
            digest.update(path.name.encode() + b"\0" + path.read_bytes())
    cached = Path(tempfile.gettempdir()) / "shuttle-hil-c-cache" / digest.hexdigest()[:20] / name
    if not cached.exists():
        cached.parent.mkdir(parents=True, exist_ok=True)
        staged = cached.parent / f".{os.getpid()}.{name}"
        shutil.copyfile(build(sources_dir / name), staged)
        os.replace(staged, cached)  # atomic: a concurrent reader sees the whole library or none
    return cached


class RecordingVcu:
    """A firmware VCU that keeps every step's inputs and outputs."""

    def __init__(self, vcu) -> None:
        self.vcu = vcu
        self.steps = []

    def step(self, inp):
        out = self.vcu.step(inp)
        self.steps.append((copy.deepcopy(inp), out))
        return out


@pytest.fixture(scope="session")
def manhattan_fixed_runs(manhattan, loss_map, tmp_path_factory):
    """Full Manhattan runs with the Python firmware, each recording its steps: (runs, recorders) by strategy."""
    from firmware_model.calibration import CALIBRATION
    from firmware_model.config import STRATEGY_NAMES
    from firmware_model.vcu import Vcu
    from hil.ecu.fixed_controller import FixedController

    def compute() -> tuple[dict[str, SimResult], dict[str, RecordingVcu]]:
        runs, recorders = {}, {}
        for strategy in STRATEGY_NAMES:
            recorders[strategy] = RecordingVcu(Vcu(CALIBRATION, STRATEGY_NAMES.index(strategy)))
            ctrl = FixedController(recorders[strategy], DEFAULT, UNIT)
            runs[strategy] = simulate(manhattan, strategy, "paper", 0.20, loss_map=loss_map, controller=ctrl)
        return runs, recorders

    return computed_once(tmp_path_factory, "manhattan_fixed_runs", compute)


def _netns_unavailable() -> str | None:
    import os
    import shutil

    if shutil.which("ip") is None:
        return "the ip command (iproute2) is not installed"
    if os.geteuid() != 0:
        return "network namespaces need root (ip netns add)"
    return None


@pytest.fixture
def netns():
    """A network namespace with loopback alone and a multicast route on it; deleted afterwards.

    Yields (namespace name, a UDP port of its own for the test's bus).
    """
    import os
    import subprocess
    import uuid

    why = _netns_unavailable()
    if why:
        pytest.skip(why)
    name = f"shuttle-{uuid.uuid4().hex[:8]}"
    made = subprocess.run(["ip", "netns", "add", name], capture_output=True, text=True, check=False)
    if made.returncode != 0:
        pytest.skip(f"cannot make a network namespace here: {made.stderr.strip()}")
    try:
        subprocess.run(["ip", "-n", name, "link", "set", "lo", "up"], check=True)
        subprocess.run(["ip", "-n", name, "route", "add", "224.0.0.0/4", "dev", "lo"], check=True)
        yield name, 43000 + os.getpid() % 1000 * 10 + int(name[-2:], 16) % 10
    finally:
        subprocess.run(["ip", "netns", "del", name], check=False)


def _socketcan_unavailable(channel: str) -> str | None:
    import os
    import socket

    if not hasattr(socket, "AF_CAN"):
        return "this Python has no AF_CAN"
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
    except OSError as exc:
        return f"the kernel has no CAN support (socket(AF_CAN) failed: {exc.strerror})"
    if not os.path.exists(f"/sys/class/net/{channel}"):
        return f"no {channel} (run: sudo hil/bench/vcan-setup.sh {channel})"
    return None


def _unavailable(why: str) -> None:
    """Skip on a host without it; inside the vcan guest, where it must be there, fail."""
    import os

    from hil.bench.guest import GUEST_ENV

    if os.environ.get(GUEST_ENV):
        pytest.fail(f"inside the vcan guest, yet {why}")
    pytest.skip(f"{why}; here: shuttle-hil vcan-guest -- python -m pytest -m socketcan")


@pytest.fixture(scope="session")
def vcan0() -> str:
    """The kernel's vcan0 (skips without it, except in the guest)."""
    why = _socketcan_unavailable("vcan0")
    if why:
        _unavailable(why)
    return "vcan0"


@pytest.fixture(scope="session")
def can_utils() -> None:
    """candump, canplayer and cangen on PATH."""
    import shutil

    missing = [tool for tool in ("candump", "canplayer", "cangen") if shutil.which(tool) is None]
    if missing:
        _unavailable(f"{', '.join(missing)} not installed (apt install can-utils)")


@pytest.fixture(params=["python", "c"])
def make(request):
    """The VCU under test: the Python model, or the C through ctypes (each held to the table on its own)."""
    if request.param == "python":
        from firmware_model.calibration import CALIBRATION
        from firmware_model.vcu import Vcu

        return lambda strategy: Vcu(CALIBRATION, strategy)
    from hil.ecu.host_c import CVcu

    lib = request.getfixturevalue("vcu_c")
    return lambda strategy: CVcu(lib, strategy)
