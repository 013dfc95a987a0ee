"""Coverage-guided fuzzing of the ECU's C with libFuzzer (clang), under AddressSanitizer and UBSan, and of the
plant's side of the wire and the log readers with atheris (libFuzzer for Python).

    .venv/bin/python -m bench.fuzz --seconds 3600            # every harness an hour, one after the other
    .venv/bin/python -m bench.fuzz --harness ecu xcp --seconds 600 --jobs 2 --merge   # and keep what it found
    .venv/bin/python -m bench.fuzz --seed-corpus              # (re)write tests/fuzz/corpus from the bench's logs
    .venv/bin/python -m bench.fuzz --seed-corpus --harness logs   # only that harness's seeds

The harnesses are tests/fuzz/fuzz_<name>.c (each states its input and the invariants it checks): `ecu` (the whole
application: receive path, E2E, SecOC, mailbox, step, XCP, ISO-TP and UDS), `wire` (the generated unpack and
range checks), `e2e`, `xcp` (the slave on a guarded memory map), `isotp` (against a model of ISO 15765-2),
`secoc` (the receiver against a hostile node); and tests/fuzz/fuzz_<name>.py: `plant_rx` (the plant's receive
path and inverters against a hostile VCU), `logs` (`replay`'s readers of every log format). Each runs from its
committed seed corpus (tests/fuzz/corpus/<name>, from bus logs of the bench: `--seed-corpus`) and its regression
inputs (tests/fuzz/regressions/<name>: inputs that once failed, each run first) with a dictionary (the DBC's
frame IDs; the logs harness: the formats' tokens); what it finds new goes to a scratch corpus, added to the
committed one only with `--merge`. Prints per harness the executions and executions per second, the edges
covered (of the instrumented edges; a Python harness's total is not known), the corpus, the peak memory and the
findings (a crash, a sanitizer report, an uncaught Python exception or a broken invariant: its input is kept
under out/fuzz/<name>/); exits 1 on a finding.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

from dbc import database
from hil.batch.journal import PACKAGES  # what a Python harness's planted bug is given a copy of

ROOT = Path(__file__).resolve().parents[1]
HARNESS_DIR = ROOT / "tests" / "fuzz"
CORPUS_DIR = HARNESS_DIR / "corpus"
REGRESSION_DIR = HARNESS_DIR / "regressions"
SANITIZERS = ("-fsanitize=fuzzer,address,undefined", "-fno-sanitize-recover=all", "-g", "-O1")
# libFuzzer options of a harness: the SecOC one holds the sender, whose frames the fuzzer must not learn from the
# harness's own comparisons (it would then "forge" a frame it has seen the sender make in another input)
OPTIONS = {"secoc": ("-use_cmp=0",)}
# libFuzzer's memory bound (an input over it is a finding). Not lower for the Python harnesses: Linux keeps a
# process's peak RSS across exec, so a harness started by a test counts the test process's RSS at the start (a
# 1 GB bound for `logs` failed so in CI, at 1,633 MB before any input)
RSS_LIMIT_MB = 2048
REPLAY_TIMEOUT_S = 60  # an input's, replayed (fuzzing's is 10 s): room for a loaded CI machine
# the ECU C each harness links (the names write_ecu_sources writes); `ecu` takes the whole application
SOURCES = {
    "wire": ("shuttle_wire.c", "shuttle_wire_glue.c"),
    "e2e": ("e2e_p01.c",),
    "xcp": ("xcp.c", "xcp_cal.c", "xcp_daq.c", "seed_key.c", "crc32.c"),
    "isotp": ("isotp.c",),
    "secoc": ("aes128.c", "cmac.c", "secoc.c"),
}
# atheris (Python) harnesses: the plant's side of the wire, the bus log readers `replay` uses
PY_HARNESSES = ("plant_rx", "logs")
HARNESSES = ("ecu", *SOURCES, *PY_HARNESSES)
# bytes of an input (libFuzzer's -max_len)
MAX_LEN = {"ecu": 8192, "xcp": 2048, "isotp": 2048, "secoc": 2048, "plant_rx": 8192, "logs": 16384}


class FuzzError(RuntimeError):
    """clang is missing or rejected a harness."""


@dataclass
class Result:
    harness: str
    seconds: float
    executions: int
    per_second: int
    edges: int
    edges_total: int
    corpus: int
    peak_rss_mb: int
    finding: str | None  # the report's first line, or None
    artifact: str | None  # the input that failed


def clang() -> str:
    path = shutil.which("clang")
    if path is None:
        raise FuzzError("clang is not installed (apt install clang libclang-rt-dev)")
    return path


def missing() -> str | None:
    """Why this machine cannot build a harness (clang or its libFuzzer runtime missing), or None."""
    if shutil.which("clang") is None:
        return "clang is not installed (apt install clang libclang-rt-dev)"
    with tempfile.TemporaryDirectory() as tmp:
        source = Path(tmp) / "probe.c"
        source.write_text("#include <stddef.h>\n#include <stdint.h>\n"
                          "int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) { (void)d; (void)n; return 0; }\n")
        probe = subprocess.run([clang(), *SANITIZERS, "-o", str(Path(tmp) / "probe"), str(source)],
                               capture_output=True, text=True, check=False)  # fmt: skip
    return None if probe.returncode == 0 else "clang has no libFuzzer runtime (apt install libclang-rt-dev)"


def _run(cmd: list[str], what: str) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise FuzzError(f"building {what} failed:\n" + "\n".join(proc.stderr.splitlines()[:20]))


def build(harness: str, out: Path, patch: Callable[[Path], None] | None = None) -> Path:
    """tests/fuzz/fuzz_<harness>.c with the ECU's C (written to out, then given to `patch`: a test plants a bug
    there) as a libFuzzer executable. The SecOC room's comparisons are not traced: the fuzzer is an attacker, who
    does not see the tag a receiver computes. A Python harness (`PY_HARNESSES`): a launcher of its script."""
    if harness in PY_HARNESSES:
        return _python_launcher(harness, out, patch)
    from firmware_model.calibration import CALIBRATION
    from hil.ecu.host_c import SECOC_FILES, write_ecu_sources

    sources = write_ecu_sources(out, CALIBRATION)
    if patch is not None:
        patch(out)
    if harness != "ecu":
        sources = [out / name for name in SOURCES[harness]]
    cc = [clang(), "-std=c99", "-Wall", "-Wextra", "-Werror", *SANITIZERS, f"-I{out}"]
    objects = []
    for source in sources:
        flags = ("-fno-sanitize-coverage=trace-cmp",) if source.name in SECOC_FILES else ()
        objects.append(source.with_suffix(".o"))
        _run([*cc, *flags, "-c", str(source), "-o", str(objects[-1])], source.name)
    exe = out / f"fuzz_{harness}"
    _run([*cc, "-o", str(exe), str(HARNESS_DIR / f"fuzz_{harness}.c"), *map(str, objects)], exe.name)
    return exe


def _python_launcher(harness: str, out: Path, patch: Callable[[Path], None] | None) -> Path:
    """out/fuzz_<harness>: runs tests/fuzz/fuzz_<harness>.py with this Python; with `patch`, on a copy of the
    project's packages (out/src, given to `patch`: a test plants a bug there) put first on the path."""
    out.mkdir(parents=True, exist_ok=True)
    path = ""
    if patch is not None:
        src = out / "src"
        for package in PACKAGES:  # copy2: the sources' times kept, so numba's cache still holds their kernels
            shutil.copytree(ROOT / package, src / package, ignore=shutil.ignore_patterns("__pycache__"))
        patch(src)
        path = f"PYTHONPATH='{src}' "
    exe = out / f"fuzz_{harness}"
    # the harness hands libFuzzer "$0" as its argv[0]: -merge=1 runs argv[0] again, and the script alone cannot be run
    exe.write_text(f"#!/bin/sh\n{path}SHUTTLE_HIL_FUZZ_LAUNCHER=\"$0\" exec '{sys.executable}' "
                   f"'{HARNESS_DIR / f'fuzz_{harness}.py'}' \"$@\"\n")  # fmt: skip
    exe.chmod(0o755)
    return exe


def available(harness: str) -> str | None:
    """Why this machine cannot run the harness (`missing` for the C ones; atheris for the Python ones), or None."""
    if harness not in PY_HARNESSES:
        return missing()
    try:
        import atheris  # noqa: F401
    except ImportError:
        return "atheris is not installed (pip install atheris)"
    return None


# the logs harness's dictionary: what each format's reader looks for (python-can's readers; SQLite, MDF 4)
LOG_TOKENS = ("(0.000000) ", " can0 ", "0A0#", "##1", " R", "date Mon Jan 1 00:00:00.000 am 2026", "base hex",
              "timestamps absolute", "Begin Triggerblock", "End TriggerBlock", " Rx ", " Tx ", " d 8 ", "CANFD",
              "LOGG", "LOBJ", ";$FILEVERSION=2.1", ";$STARTTIME=", "timestamp,arbitration_id,extended,remote,"
              "error,dlc,data", "SQLite format 3", "MDF     4.10    ")  # fmt: skip


def dictionary(path: Path, harness: str = "ecu") -> Path:
    """libFuzzer's dictionary: every frame ID of the DBC as the two little-endian bytes an input gives it (the
    logs harness: `LOG_TOKENS`)."""
    if harness == "logs":
        path.write_text("".join(f"t{i}={json.dumps(t)}\n" for i, t in enumerate(LOG_TOKENS)))
        return path
    ids = sorted({m.frame_id for m in database().messages})
    path.write_text("".join(f'id_{i:03x}="\\x{i & 0xFF:02x}\\x{i >> 8:02x}"\n' for i in ids))
    return path


def regressions(harness: str) -> list[Path]:
    folder = REGRESSION_DIR / harness
    return sorted(p for p in folder.iterdir() if p.is_file()) if folder.is_dir() else []


def replay(exe: Path, inputs: list[Path]) -> subprocess.CompletedProcess:
    """Each input run once (libFuzzer given files, under the memory bound and a time bound: a hang
    fails, libFuzzer's own bound is 20 minutes): rc 0 when none fails (a failing one is written beside exe)."""
    return subprocess.run([str(exe), f"-artifact_prefix={exe.parent}/", f"-rss_limit_mb={RSS_LIMIT_MB}",
                           f"-timeout={REPLAY_TIMEOUT_S}", *map(str, inputs)], capture_output=True, text=True,
                          check=False)  # fmt: skip


def _stat(text: str, name: str) -> int:
    m = re.search(rf"stat::{name}:\s+(\d+)", text)
    return int(m.group(1)) if m else 0


def _finding(text: str) -> str | None:
    broken = re.search(r"invariant broken: .*", text)
    if broken:
        return broken.group(0).strip()
    lines = text.splitlines()
    for i, line in enumerate(lines):  # atheris (on stdout, read after stderr): the exception's own line follows
        if "Uncaught Python exception" in line:
            return next((f"uncaught {ln.strip()}" for ln in lines[i + 1 :] if ln.strip()), line.strip())
    for line in lines:
        if "ERROR: AddressSanitizer" in line or "ERROR: libFuzzer" in line or "runtime error:" in line:
            return line.strip()
    return None


def fuzz(harness: str, seconds: float, work: Path, keep: Path | None = None,
         patch: Callable[[Path], None] | None = None, merge: bool = False,
         exe: Path | None = None) -> Result:  # fmt: skip
    """Build the harness in work (its sources given to `patch`; or run `exe`, built already), run its regression
    inputs, then fuzz it for `seconds` from its seed corpus; a failing input is copied to keep (if given); with
    `merge`, the inputs that reached new coverage are added to the committed corpus (libFuzzer's -merge=1)."""
    exe = exe or build(harness, work / "build", patch)
    scratch = work / "corpus"
    scratch.mkdir(parents=True, exist_ok=True)
    artifacts = work / "artifacts"
    artifacts.mkdir(exist_ok=True)
    seeds = CORPUS_DIR / harness
    cmd = [str(exe), f"-max_total_time={max(1, round(seconds))}", "-print_final_stats=1", "-timeout=10",
           f"-rss_limit_mb={RSS_LIMIT_MB}", f"-max_len={MAX_LEN.get(harness, 512)}",
           f"-artifact_prefix={artifacts}/",
           f"-dict={dictionary(work / f'{harness}.dict', harness)}", *OPTIONS.get(harness, ()),
           str(scratch)]  # fmt: skip
    cmd += [str(seeds)] if seeds.is_dir() else []
    cmd += [str(p) for p in [REGRESSION_DIR / harness] if p.is_dir()]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    text = proc.stderr + proc.stdout  # atheris prints an uncaught exception to stdout
    counters = re.search(r"INFO: Loaded \d+ modules\s+\((\d+) inline 8-bit counters\)", text)
    covered = re.findall(r"cov: (\d+)", text)
    if merge and proc.returncode == 0:
        merge_into(exe, harness, seeds, scratch)
    found = sorted(artifacts.iterdir())
    artifact = None
    if found and keep is not None:
        keep.mkdir(parents=True, exist_ok=True)
        artifact = str(shutil.copy(found[0], keep / found[0].name))
    finding = _finding(text) if (proc.returncode != 0 or found) else None
    if proc.returncode != 0 and finding is None:
        finding = next((ln for ln in text.splitlines() if "deadly signal" in ln or "==ERROR" in ln),
                       f"fuzz_{harness} exited {proc.returncode}")  # fmt: skip
    return Result(
        harness, seconds, _stat(text, "number_of_executed_units"), _stat(text, "average_exec_per_sec"),
        int(covered[-1]) if covered else 0, int(counters.group(1)) if counters else 0,
        sum(1 for _ in scratch.iterdir()), _stat(text, "peak_rss_mb"), finding, artifact,
    )  # fmt: skip


def merge_into(exe: Path, harness: str, seeds: Path, scratch: Path) -> int:
    """The inputs of `scratch` that cover what `seeds` does not, added to `seeds` (libFuzzer's -merge=1); how many."""
    seeds.mkdir(parents=True, exist_ok=True)
    before = sum(1 for _ in seeds.iterdir())
    subprocess.run([str(exe), "-merge=1", f"-max_len={MAX_LEN.get(harness, 512)}", str(seeds), str(scratch)],
                   capture_output=True, check=True)  # fmt: skip
    return sum(1 for _ in seeds.iterdir()) - before


def table(results: list[Result]) -> str:
    rows = ["| harness | seconds | executions | exec/s | edges covered | corpus | peak RSS | findings |",
            "| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]  # fmt: skip
    for r in results:
        share = (f"{r.edges} of {r.edges_total} ({100.0 * r.edges / r.edges_total:.0f} %)" if r.edges_total
                 else f"{r.edges} (of a total atheris does not print)")  # fmt: skip
        rows.append(f"| {r.harness} | {r.seconds:.0f} | {r.executions:,} | {r.per_second:,} | {share} | {r.corpus} "
                    f"| {r.peak_rss_mb} MB | {r.finding or 'none'} |")  # fmt: skip
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--harness", nargs="+", choices=HARNESSES, help="the harnesses (default every one)")
    ap.add_argument("--seconds", type=float, default=60.0, help="fuzzing time per harness (default 60)")
    ap.add_argument("--jobs", type=int, default=1, help="harnesses fuzzed at once (default 1)")
    ap.add_argument("--merge", action="store_true", help="add the inputs of new coverage to tests/fuzz/corpus")
    ap.add_argument("--json", type=Path, help="the results as JSON too")
    ap.add_argument("--seed-corpus", action="store_true", help="rewrite tests/fuzz/corpus from the bench's logs")
    args = ap.parse_args(argv)
    if args.seed_corpus:
        from bench.fuzz_corpus import write_corpus

        for harness, n in write_corpus(CORPUS_DIR, args.harness).items():
            print(f"{harness}: {n} seed inputs")
        return 0
    out = ROOT / "out" / "fuzz"

    def one(harness: str) -> Result:
        with tempfile.TemporaryDirectory(prefix=f"fuzz-{harness}-") as tmp:
            result = fuzz(harness, args.seconds, Path(tmp), keep=out / harness, merge=args.merge)
        print(table([result]).splitlines()[-1], flush=True)
        return result

    try:
        with ThreadPoolExecutor(args.jobs) as pool:  # each harness is a process of its own
            results = list(pool.map(one, args.harness or HARNESSES))
    except FuzzError as e:
        print(f"fuzz: {e}", file=sys.stderr)
        return 2
    print(table(results))
    if args.json:
        args.json.write_text(json.dumps([asdict(r) for r in results], indent=1))
    return 1 if any(r.finding for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
