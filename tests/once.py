"""A session fixture's value computed once for the whole run, however many pytest-xdist workers share it.

Under xdist (`pytest -n auto`) each worker has its own session, so an expensive fixture (a full-cycle run)
would be computed by every worker whose tests use it. `computed_once` makes the first worker compute it and
pickle it beside the workers' temporary directories (the run's own base directory, fresh every run), under a
lock the others wait on; they load the pickle. Without xdist it just computes.
"""

from __future__ import annotations

import fcntl
import os
import pickle
from collections.abc import Callable
from typing import TypeVar

import pytest

T = TypeVar("T")


def computed_once(tmp_path_factory: pytest.TempPathFactory, name: str, compute: Callable[[], T]) -> T:
    if "PYTEST_XDIST_WORKER" not in os.environ:
        return compute()
    root = tmp_path_factory.getbasetemp().parent  # the run's base directory, parent of every worker's
    path = root / f"{name}.pickle"
    with (root / f"{name}.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if path.exists():
            return pickle.loads(path.read_bytes())
        value = compute()
        path.write_bytes(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))
        return value
