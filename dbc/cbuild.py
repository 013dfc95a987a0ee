"""Build the generated wire C into a shared library for tests and tools (gcc)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from dbc.codegen import write_c

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
WIRE_SOURCES = ("shuttle_wire.c", "shuttle_wire_glue.c", "e2e_p01.c")


class BuildError(RuntimeError):
    """The compiler is missing or rejected the code; the message has its first lines of output."""


class ToolMissingError(BuildError):
    """A program the build or the bench needs is not installed; the message names its apt package."""


def tool(name: str, package: str) -> str:
    """The path of a program on PATH, else ToolMissingError naming the package that has it."""
    path = shutil.which(name)
    if path is None:
        raise ToolMissingError(f"{name} is not installed (apt install {package})")
    return path


def compile_shared(sources: list[Path], output: Path, extra_flags: tuple[str, ...] = ()) -> Path:
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise BuildError("no C compiler (gcc or cc) on PATH")
    # the extra flags last, so that they can override (`-O0 --coverage` for gcov)
    cmd = [cc, *STRICT_FLAGS, "-O2", *extra_flags, "-shared", "-fPIC", "-o", str(output), *map(str, sources)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        head = "\n".join(proc.stderr.splitlines()[:20])
        raise BuildError(f"{' '.join(cmd)} failed:\n{head}")
    return output


def build_wire_library(out_dir: Path, extra_flags: tuple[str, ...] = ()) -> Path:
    """Generate the wire C into out_dir and compile it to libshuttle_wire.so."""
    write_c(out_dir)
    return compile_shared([out_dir / s for s in WIRE_SOURCES], out_dir / "libshuttle_wire.so", extra_flags)
