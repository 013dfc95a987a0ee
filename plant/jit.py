"""numba for the 10 ms loop's arithmetic: `@kernel` compiles a plant function (nopython, cached on disk).

The kernels are the plant's own functions, written on floats and arrays so that numba compiles them; the
classes around them (`BatteryModel`, `MapSlice`, `FloatController`, ...) call them, and the offline loop
(`plant.offline`) runs them all in one compiled call. `NUMBA_DISABLE_JIT=1` runs the same functions as Python
(debugging, coverage, mutation testing).

numba's disk cache checks only the file of the function it compiled, not the files of the kernels it calls;
so the cache lives in a directory named by a hash of every plant module: an edit anywhere compiles afresh. A
cache file numba cannot read is a miss (one warning naming it), not an error in every later run.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import pickle
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numba
from numba.core import caching

F = TypeVar("F", bound=Callable)
logger = logging.getLogger(__name__)


def _cache_dir() -> str:
    here = Path(__file__).parent
    digest = hashlib.sha256()
    for source in sorted(here.glob("*.py")):
        digest.update(source.name.encode() + source.read_bytes())
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "shuttle-hil", f"numba-{numba.__version__}-{digest.hexdigest()[:16]}")


if not os.environ.get("NUMBA_CACHE_DIR"):  # the user's choice wins
    numba.config.CACHE_DIR = _cache_dir()
# Code for the baseline x86-64 (or whatever the triple's generic CPU is), not this CPU's extensions: numba keys
# its cache by the CPU's name and features, so a cache compiled for one CPU is a miss on another (the vcan
# guest's emulated CPU, where compiling takes minutes; a cluster's other machines). 10 % slower here.
if not os.environ.get("NUMBA_CPU_NAME"):
    numba.config.CPU_NAME = "generic"
    numba.config.CPU_FEATURES = ""


def _tolerant(load: Callable) -> Callable:
    """numba's cache read, with a file it cannot unpickle (truncated, junk: a killed writer, a full disk) taken
    as a miss: one warning naming it, the file removed, the kernel compiled again and cached afresh (numba
    itself raises, and every later run with it)."""

    def read(cache_file, *args):
        try:
            return load(cache_file, *args)
        except (EOFError, pickle.UnpicklingError, ValueError, TypeError, AttributeError, IndexError) as exc:
            index = cache_file._index_path
            logger.warning("numba's cache %s is unreadable (%s): compiled again", index, type(exc).__name__)
            with contextlib.suppress(OSError):
                os.remove(index)
            return {} if load.__name__ == "_load_index" else None

    return read


caching.IndexDataCacheFile._load_index = _tolerant(caching.IndexDataCacheFile._load_index)
caching.IndexDataCacheFile.load = _tolerant(caching.IndexDataCacheFile.load)


def plain(record: tuple) -> tuple:
    """A record (a NamedTuple, nested ones too) as plain tuples: what a kernel called from Python takes.

    numba reads a plain tuple's types in C, a NamedTuple's in Python (2-4 us an argument against 0.4 us), so
    the kernels the Python loop calls every step take their records plain and rebuild them (`Record(*t)`,
    free in compiled code)."""
    return tuple(plain(v) if isinstance(v, tuple) and hasattr(v, "_fields") else v for v in record)


def kernel(func: F) -> F:
    """Compile `func` in nopython mode, cached across processes; IEEE semantics kept (no fastmath)."""
    return numba.njit(cache=True, nogil=True)(func)
