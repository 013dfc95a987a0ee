"""A real Dask cluster on this machine: `dask scheduler` and `dask worker` processes on 127.0.0.1, started and
stopped together (the tests and `bench/bench_campaign.py` use it; a user's cluster is started the same way on
each host, the workers with this project installed)."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

BIN = Path(sys.executable).parent  # `dask` of this installation


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def local_cluster(workers: int = 2, timeout_s: float = 120.0) -> Iterator[str]:
    """The scheduler's address, once `workers` single-threaded workers have joined; every process stopped
    (SIGTERM, then SIGKILL after 30 s) when the block ends, however it ends."""
    from distributed import Client

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "start_new_session": True}
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(Path.cwd()), os.environ.get("PYTHONPATH")]))}
    scheduler = [BIN / "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"]
    worker = [BIN / "dask", "worker", address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
              "--host", "127.0.0.1"]  # fmt: skip
    procs = [subprocess.Popen(scheduler, env=env, **quiet)]
    try:
        procs += [subprocess.Popen(worker, env=env, **quiet) for _ in range(workers)]
        with Client(address, timeout=timeout_s) as client:
            client.wait_for_workers(workers, timeout=timeout_s)
        yield address
    finally:
        for p in reversed(procs):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
