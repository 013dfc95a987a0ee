"""Mutation testing of the ECU's C (in the spirit of panda's safety mutation tests), run on demand.

    .venv/bin/python bench/mutate_c.py [--files vcu.c e2e_p01.c ecu.c] [--sample N --seed S] [--list]

Each mutant is one operator changed at one place of a source in firmware_model/c/ (a relational operator
shifted by its boundary or negated, + and - swapped, && and || swapped, an integer literal off by one), applied
to a copy of the repository (a git worktree of HEAD); the tests that hold the C (`TESTS`) run against it with
`-x`; a mutant is killed when they fail (a build error counts as killed by the compiler, reported apart) and
survives when they pass. Prints the score and every survivor with its line; survivors that are equivalent
(no input can tell them apart) are listed in the README with the reason.
"""

from __future__ import annotations

import argparse
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
C_DIR = Path("firmware_model/c")
FILES = ("vcu.c", "e2e_p01.c", "ecu.c")
# the quickest killers first (with -x the first failure ends the run); not the builds of other targets, nor the
# whole-cycle trace (its two-minute fixture would dominate every mutant's time; the seeded traffic covers the step)
TESTS = ("tests/test_e2e.py", "tests/test_vcu_oracle.py", "tests/test_ecu_c.py", "tests/test_vcu_c.py")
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
            [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-k", DESELECT, *TESTS],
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--files", nargs="+", default=list(FILES), choices=FILES)
    ap.add_argument("--sample", type=int, default=0, help="run N mutants drawn at random (0: all)")
    ap.add_argument("--seed", type=int, default=15)
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per mutant (a hang counts as killed)")
    ap.add_argument("--list", action="store_true", help="print the mutants and stop")
    args = ap.parse_args(argv)
    every = [m for f in args.files for m in mutants(f)]
    chosen = random.Random(args.seed).sample(every, args.sample) if 0 < args.sample < len(every) else every
    print(f"{len(every)} mutants in {', '.join(args.files)}; running {len(chosen)}")
    if args.list:
        for m in chosen:
            print(f"{m.file}:{m.line}:{m.column}: {m.operator}: {m.mutated.strip()}")
        return 0
    results: dict[str, list[Mutant]] = {"killed": [], "survived": [], "build": [], "timeout": []}
    with tempfile.TemporaryDirectory(prefix="shuttle-hil-mutants-") as tmp:
        worktree = Path(tmp) / "tree"
        subprocess.run(["git", "worktree", "add", "-q", "--detach", str(worktree), "HEAD"], cwd=ROOT, check=True)
        try:
            for i, m in enumerate(chosen, start=1):
                start = time.monotonic()
                verdict = run_one(worktree, m, args.timeout)
                results[verdict].append(m)
                print(f"[{i}/{len(chosen)}] {verdict:8} {time.monotonic() - start:5.0f} s  "
                      f"{m.file}:{m.line}: {m.operator}: {m.mutated.strip()}", flush=True)  # fmt: skip
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=ROOT, check=False)
            shutil.rmtree(worktree, ignore_errors=True)
    valid = len(results["killed"]) + len(results["survived"]) + len(results["timeout"])
    killed = len(results["killed"]) + len(results["timeout"])
    print(f"\nkilled {killed} of {valid} mutants that compile ({100.0 * killed / max(valid, 1):.1f} %); "
          f"{len(results['build'])} refused by the compiler")  # fmt: skip
    for m in results["survived"]:
        print(f"survived: {m.file}:{m.line}: {m.operator}: {m.original}  ->  {m.mutated.strip()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
