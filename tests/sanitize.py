"""Test drivers of the C built with AddressSanitizer and UBSan (any error ends the run with a report)."""

from __future__ import annotations

import subprocess
from pathlib import Path

from dbc.cbuild import STRICT_FLAGS

SANITIZE = ("-fsanitize=undefined,address", "-fno-sanitize-recover=all", "-g", "-O1")


def build_sanitized(driver: str, out: Path, sources: list[Path]) -> Path:
    """tests/c/<driver>.c with the sources (written to out, whose headers it includes), strict flags and both
    sanitizers; returns the executable."""
    exe = out / driver
    source = Path(__file__).with_name("c") / f"{driver}.c"
    cmd = ["gcc", *STRICT_FLAGS, *SANITIZE, f"-I{out}", "-o", str(exe), str(source), *map(str, sources)]
    subprocess.run(cmd, check=True, capture_output=True)
    return exe
