"""numba's disk cache as plant/jit.py uses it: a cache file numba cannot read (truncated or junk, as a killed
writer or a full disk leaves it) is a miss, named in one warning, compiled again and cached afresh; numba alone
raises on it in every later run (EOFError, UnpicklingError)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = """
import plant.jit  # its cache handling
from numba import njit

@njit(cache=True)
def twice(x):
    return 2 * x

print(twice(21))
"""


def _run(script: Path, cache: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(Path(__file__).parents[1])}
    env.pop("NUMBA_DISABLE_JIT", None)
    return subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=300,
                          check=False)  # fmt: skip


@pytest.mark.parametrize(("suffix", "junk"), [(".nbi", b""), (".nbi", b"\x0c\x01junk"), (".nbc", b"\x80\x05junk")])
def test_an_unreadable_cache_file_is_compiled_again_with_one_warning_naming_it(tmp_path, suffix, junk):
    script = tmp_path / "kernel.py"
    script.write_text(SCRIPT)
    cache = tmp_path / "cache"
    first = _run(script, cache)
    assert first.returncode == 0 and first.stdout.strip() == "42", first.stderr
    files = sorted(cache.rglob(f"*{suffix}"))
    assert files, sorted(cache.rglob("*"))
    for f in files:
        f.write_bytes(junk)
    hurt = _run(script, cache)
    assert hurt.returncode == 0 and hurt.stdout.strip() == "42", hurt.stderr
    lines = hurt.stderr.strip().splitlines()
    assert len(lines) == 1 and "numba's cache" in lines[0] and "is unreadable" in lines[0], hurt.stderr
    healed = _run(script, cache)  # cached afresh: read without a word
    assert healed.returncode == 0 and healed.stdout.strip() == "42" and not healed.stderr.strip(), healed.stderr
