"""Mutation testing of the ECU's C (in the spirit of panda's safety mutation tests), run on demand.

    .venv/bin/python bench/mutate_c.py [--files vcu.c e2e_p01.c ecu.c] [--sample N --seed S] [--jobs 2]
                                       [--results out/mutants-c.jsonl] [--list]

Each mutant is one operator changed at one place of a source in firmware_model/c/ (a relational operator
shifted by its boundary or negated, + and - swapped, && and || swapped, an integer literal off by one), applied
to a copy of the repository (a git worktree of HEAD, one per job); the tests that hold that file (`TESTS`) run
against it with `-x`; a mutant is killed when they fail (a build error counts as killed by the compiler,
reported apart) and survives when they pass. Prints the score and every survivor with its line; survivors that
are equivalent (no input can tell them apart) are listed in the README with the reason.

With --results, each verdict is appended to that file as one JSON line as it comes, keyed by the mutant and the
hash of the source it was made from; a later run with the same file skips what is there (a long run resumes
where it was stopped) and counts it in the score; --retry-survivors runs the survivors again (new tests), and
the last verdict of a mutant in the file is the one that counts.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import queue
import random
import re
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
C_DIR = Path("firmware_model/c")
FILES = ("vcu.c", "e2e_p01.c", "ecu.c")
# per file, the tests that load it, the quickest killers first (with -x the first failure ends the run); not the
# builds of other targets, nor the whole-cycle trace (its two-minute fixture would dominate every mutant's time;
# the seeded traffic covers the step)
_VCU_TESTS = ("tests/test_vcu_oracle.py", "tests/test_ecu_c.py", "tests/test_vcu_c.py")
TESTS = {
    "vcu.c": _VCU_TESTS,
    "ecu.c": _VCU_TESTS,
    "e2e_p01.c": ("tests/test_e2e.py", "tests/test_ecu_c.py"),
}
DESELECT = (
    "not sanitizer and not cross_compiles and not misra and not fits_the_buffer and not overflow"
    " and not whole_manhattan"
)
# (name, pattern, replacement): each match of the pattern is one mutant
OPERATORS = (
    ("<= to <", re.compile(r"<="), "<"),
    ("< to <=", re.compile(r"(?<![<-])<(?![<=])"), "<="),
    (">= to >", re.compile(r">="), ">"),
    ("> to >=", re.compile(r"(?<![>-])>(?![>=])"), ">="),
    ("== to !=", re.compile(r"=="), "!="),
    ("!= to ==", re.compile(r"!="), "=="),
    ("&& to ||", re.compile(r"&&"), "||"),
    ("|| to &&", re.compile(r"\|\|"), "&&"),
    ("+ to -", re.compile(r"(?<=\s)\+(?=\s)"), "-"),
    ("- to +", re.compile(r"(?<=\s)-(?=\s)"), "+"),
    ("literal + 1", re.compile(r"(?<![\w.])(\d+)(U?)(?![\w.])"), None),
)


@dataclass(frozen=True)
class Mutant:
    file: str
    line: int  # 1-based
    column: int
    operator: str
    original: str
    mutated: str

    def apply(self, text: str) -> str:
        lines = text.split("\n")
        lines[self.line - 1] = self.mutated
        return "\n".join(lines)


def _code_lines(text: str):
    """(line number, line) of the code a mutant may touch: not comments, preprocessor lines or includes."""
    in_comment = continued = False
    for n, line in enumerate(text.split("\n"), start=1):
        stripped = line.strip()
        if continued or stripped.startswith("#"):  # a directive, and its continuation lines
            continued = stripped.endswith("\\")
            continue
        if in_comment:
            in_comment = "*/" not in stripped
            continue
        if stripped.startswith("/*"):
            in_comment = "*/" not in stripped
            continue
        if not stripped or stripped.startswith(("//", "*")):
            continue
        yield n, line


def mutants(file: str) -> list[Mutant]:
    text = (ROOT / C_DIR / file).read_text()
    out = []
    for n, line in _code_lines(text):
        code = line.split("/*")[0]
        for name, pattern, replacement in OPERATORS:
            for m in pattern.finditer(code):
                if replacement is None:
                    new = f"{int(m.group(1)) + 1}{m.group(2)}"
                else:
                    new = replacement
                mutated = line[: m.start()] + new + line[m.end() :]
                out.append(Mutant(file, n, m.start() + 1, name, line.strip(), mutated))
    return out


def run_one(worktree: Path, mutant: Mutant, timeout_s: float) -> str:
    """'killed', 'survived', 'build' (the compiler refused it) or 'timeout'."""
    source = worktree / C_DIR / mutant.file
    original = source.read_text()
    source.write_text(mutant.apply(original))
    try:
        run = subprocess.run(
            [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
             "-k", DESELECT, *TESTS[mutant.file]],
            cwd=worktree, env={"PYTHONPATH": str(worktree), "PATH": "/usr/bin:/bin", "HOME": str(Path.home())},
            capture_output=True, text=True, timeout=timeout_s, check=False,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        return "timeout"
    finally:
        source.write_text(original)
    if run.returncode == 0:
        return "survived"
    return "build" if "BuildError" in run.stdout else "killed"


def _key(m: Mutant, digests: dict[str, str]) -> str:
    return f"{m.file}:{m.line}:{m.column}:{m.operator}:{digests[m.file]}"


def _done(results: Path | None) -> dict[str, str]:
    """key -> verdict of the mutants a results file already holds (the last verdict of each). A line that is not
    a verdict (a run cut off as it wrote) is skipped with a warning: its mutant runs again."""
    if results is None or not results.exists():
        return {}
    done = {}
    for n, line in enumerate(results.read_text().splitlines(), start=1):
        try:
            row = json.loads(line)
            done[row["key"]] = row["verdict"]
        except (ValueError, KeyError, TypeError):
            if line.strip():
                print(f"mutate_c: {results}:{n} is not a verdict; skipped", file=sys.stderr)
    return done


def _worktrees(n: int, tmp: Path) -> list[Path]:
    trees = [tmp / f"tree{i}" for i in range(n)]
    for tree in trees:
        subprocess.run(["git", "worktree", "add", "-q", "--detach", str(tree), "HEAD"], cwd=ROOT, check=True)
    return trees


def _run_all(todo: list[Mutant], jobs: int, timeout_s: float, record) -> None:
    """Runs the mutants on `jobs` worktrees side by side; record(mutant, verdict, seconds) as each ends."""
    with tempfile.TemporaryDirectory(prefix="shuttle-hil-mutants-") as tmp:
        trees = _worktrees(min(jobs, max(len(todo), 1)), Path(tmp))
        free: queue.Queue[Path] = queue.Queue()
        for tree in trees:
            free.put(tree)

        def one(m: Mutant) -> None:
            tree = free.get()
            try:
                start = time.monotonic()
                verdict = run_one(tree, m, timeout_s)
                record(m, verdict, time.monotonic() - start)
            finally:
                free.put(tree)

        pool = ThreadPoolExecutor(max_workers=len(trees))
        try:
            for future in [pool.submit(one, m) for m in todo]:
                future.result()
        finally:
            pool.shutdown(cancel_futures=True)  # Ctrl-C: what has not started never starts
            for tree in trees:
                subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, check=False)


def _line_range(text: str) -> tuple[int, int]:
    first, sep, last = text.partition(":")
    if not (sep and first.isdigit() and last.isdigit() and int(first) <= int(last)):
        raise argparse.ArgumentTypeError(f"--lines must be A:B with A <= B, got '{text}'")
    return int(first), int(last)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--files", nargs="+", default=list(FILES), choices=FILES)
    ap.add_argument("--sample", type=int, default=0, help="run N mutants drawn at random (0: all)")
    ap.add_argument("--seed", type=int, default=15)
    ap.add_argument("--jobs", type=int, default=1, help="mutants run side by side, each in its own worktree")
    ap.add_argument("--results", type=Path, help="JSON lines of verdicts: appended to, and resumed from")
    ap.add_argument("--retry-survivors", action="store_true",
                    help="run again the survivors the results file holds (after new tests)")  # fmt: skip
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per mutant (a hang counts as killed)")
    ap.add_argument("--list", action="store_true", help="print the mutants and stop")
    ap.add_argument("--lines", type=_line_range, help="only the mutants on lines A..B (A:B) of the chosen files")
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error("--jobs must be at least 1")
    if args.results is not None and args.results.exists() and not args.results.is_file():
        ap.error(f"--results {args.results} is not a file")
    every = [m for f in args.files for m in mutants(f)]
    if args.lines is not None:
        every = [m for m in every if args.lines[0] <= m.line <= args.lines[1]]
    chosen = random.Random(args.seed).sample(every, args.sample) if 0 < args.sample < len(every) else every
    digests = {f: hashlib.sha256((ROOT / C_DIR / f).read_bytes()).hexdigest()[:12] for f in args.files}
    done = _done(args.results)
    if args.retry_survivors:
        done = {key: verdict for key, verdict in done.items() if verdict != "survived"}
    todo = [m for m in chosen if _key(m, digests) not in done]
    print(f"{len(every)} mutants in {', '.join(args.files)}; {len(chosen)} chosen, {len(chosen) - len(todo)} "
          f"already in {args.results}; running {len(todo)} on {args.jobs} job(s)")  # fmt: skip
    if args.list:
        for m in chosen:
            print(f"{m.file}:{m.line}:{m.column}: {m.operator}: {m.mutated.strip()}")
        return 0
    verdicts = {_key(m, digests): done[_key(m, digests)] for m in chosen if _key(m, digests) in done}
    lock = threading.Lock()

    def record(m: Mutant, verdict: str, seconds: float) -> None:
        with lock:
            verdicts[_key(m, digests)] = verdict
            print(f"[{len(verdicts)}/{len(chosen)}] {verdict:8} {seconds:5.0f} s  "
                  f"{m.file}:{m.line}: {m.operator}: {m.mutated.strip()}", flush=True)  # fmt: skip
            if args.results is not None:
                args.results.parent.mkdir(parents=True, exist_ok=True)
                with args.results.open("a") as f:
                    f.write(json.dumps({"key": _key(m, digests), "verdict": verdict, "seconds": round(seconds, 1),
                                        "mutated": m.mutated.strip()}) + "\n")  # fmt: skip

    _run_all(todo, args.jobs, args.timeout, record)
    by = {
        v: [m for m in chosen if verdicts.get(_key(m, digests)) == v]
        for v in ("killed", "survived", "build", "timeout")
    }
    valid = len(by["killed"]) + len(by["survived"]) + len(by["timeout"])
    killed = len(by["killed"]) + len(by["timeout"])
    print(f"\nkilled {killed} of {valid} mutants that compile ({100.0 * killed / max(valid, 1):.1f} %); "
          f"{len(by['build'])} refused by the compiler")  # fmt: skip
    for m in by["survived"]:
        print(f"survived: {m.file}:{m.line}:{m.column}: {m.operator}: {m.original}  ->  {m.mutated.strip()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
