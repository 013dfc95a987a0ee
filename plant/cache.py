"""Disk caches of what a vehicle's file builds (its loss map, its calibrations): keyed by the values they are built
from and by the code that builds them, so that a second run with the same vehicle loads instead of building.

The root is `$XDG_CACHE_HOME/shuttle-hil` (`~/.cache/shuttle-hil`); an entry lives in `KIND-<code digest>/`, the
digest of the plant's modules, the calibration's types and the DBC: an edit to any of them builds afresh (old
folders can be deleted at will).  An entry is written whole (a temporary file renamed) and one that cannot be
read is built again and replaced.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")
LOG = logging.getLogger(__name__)


class CacheError(ValueError):
    """An entry that only the cache can hold could not be written; one line."""


def root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "shuttle-hil"


def files_digest(paths: Iterable[Path], base: Path) -> str:
    """The SHA-256 (hex) of `paths`, each as its path relative to `base`, a NUL and its bytes: what a cache entry or
    a journal's results were made by."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(str(path.relative_to(base)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


@functools.cache
def code_digest() -> str:
    """16 hex digits of the digest of the code and data a build depends on."""
    here = Path(__file__).resolve().parent
    sources = [*sorted(here.glob("*.py")), here.parent / "firmware_model" / "calib.py",
               *sorted((here.parent / "dbc").glob("*.dbc")), here.parent / "dbc" / "scaling.py"]  # fmt: skip
    return files_digest(sources, here.parent)[:16]


def key(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def cached(kind: str, name: str, build: Callable[[], T], save: Callable[[T, Path], None],
           load: Callable[[Path], T], reload: bool = False) -> T:  # fmt: skip
    """The entry `name` of `kind`: loaded, or built and saved (a cache that cannot be written is only skipped);
    `reload`: what a miss returns is the saved entry loaded (a file built in a temporary place, say)."""
    path = root() / f"{kind}-{code_digest()}" / name
    if path.is_file():
        try:
            return load(path)
        except Exception as exc:  # a truncated or foreign file: build it again
            if isinstance(exc, SystemError) and isinstance(exc.__cause__, KeyboardInterrupt):
                raise  # Ctrl-C or SIGTERM inside the unpickler (`hil.bench.signals.interrupted`): not a bad file
            LOG.info("cache entry %s unreadable (%s): building it again", path, exc)
    value = build()
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, suffix=path.suffix, delete=False) as f:
            tmp = Path(f.name)
        save(value, tmp)
        os.replace(tmp, path)
        if reload:
            return load(path)
    except OSError as exc:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        if reload:  # the value lives only in the cache
            raise CacheError(f"cannot write the cache {path.parent}: {exc.strerror} (set XDG_CACHE_HOME)") from None
        LOG.info("cache entry %s not written: %s", path, exc)
    return value
