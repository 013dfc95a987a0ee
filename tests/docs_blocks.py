"""The documentation's code blocks, as tests/test_docs.py runs and checks them.

A fenced block's language says what it is (docs/developers.md, "Documentation"):
- `console`: commands, each line `$ CMD` (a trailing backslash continues it; `# exit N` at its end: the status
  it must end with, else 0), followed by the lines its output must contain, in order (`...` skips any number);
  run by the tests, the page's blocks in order in one shell in a working directory that looks like a clone.
  `$ shuttle-hil vcan-guest [flags] -- CMD` lines run their CMD inside the vcan guest (the socketcan tests).
- `python`: run as a script in that directory (a block that defines `test_...` functions is run by pytest).
- `sh`, `bash`: commands shown for reference, too long for the suite (the whole cycle under QEMU, a mutation
  run): checked, not run: every program exists, and a `shuttle-hil` command's flags parse.
- anything else (`text`, `toml`, `ini`, `csv`, `json`, `c`, directives): data, not code.
"""

from __future__ import annotations

import re
import shlex
import shutil
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)  # the site's pages
BUILD_TIME = ROOT / "out" / "docs-build-time.txt"  # the site's build time (tests/test_docs.py), for the summary
BUILTINS = ("cd", "export", "kill", "wait", "set", "exit", "true", "false")  # the shell's, not on PATH
RUN = ("console", "python")
CHECKED = ("sh", "bash")
DATA = ("text", "toml", "ini", "csv", "json", "c", "eval-rst", "toctree", "automodule", "math")
FENCE = re.compile(r"^(?P<fence>`{3,})(?P<info>[^`]*)$")
EXIT = re.compile(r"\s+#\s*exit\s+(\d+)\s*$")
GUEST = re.compile(r"^shuttle-hil vcan-guest(?: [^-][^ ]*| --[a-z-]+(?:[ =]\d+)?)* -- (?P<cmd>.+)$")


@dataclass
class Block:
    page: Path
    line: int  # 1-based, of the opening fence
    lang: str
    text: str


@dataclass
class Command:
    text: str  # as shown after `$ `, backslash continuations joined
    status: int = 0
    expected: list[str] = field(default_factory=list)

    @property
    def guest_command(self) -> str | None:
        """The command that runs inside the vcan guest, if this is a `vcan-guest -- CMD` line."""
        match = GUEST.match(self.text)
        return match.group("cmd") if match else None


def blocks(page: Path) -> list[Block]:
    """Every fenced code block of a Markdown page (nested fences inside a longer fence are its text)."""
    out: list[Block] = []
    lines = page.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        match = FENCE.match(lines[i].strip())
        if not match:
            i += 1
            continue
        fence, info = match.group("fence"), match.group("info").strip()
        lang = info[1:-1] if info.startswith("{") and info.endswith("}") else info.split(" ")[0]
        end = next((j for j in range(i + 1, len(lines)) if lines[j].strip() == fence), None)
        if end is None:
            raise ValueError(f"{page}:{i + 1}: a code block that is never closed")
        text = textwrap.dedent("\n".join(lines[i + 1 : end]))  # a block inside a list item is indented
        out.append(Block(page, i + 1, lang or "text", text + "\n"))
        i = end + 1
    return out


def commands(block: Block) -> list[Command]:
    """A console block's commands with their expected status and output lines."""
    out: list[Command] = []
    lines = block.text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("$ "):
            text = line[2:]
            while text.endswith("\\") and i + 1 < len(lines):
                i += 1
                text = text[:-1].rstrip() + " " + lines[i].strip()
            status = EXIT.search(text)
            out.append(Command(EXIT.sub("", text), int(status.group(1)) if status else 0))
        elif out:
            out[-1].expected.append(line)
        elif line.strip():
            raise ValueError(f"{block.page}:{block.line}: a console block's first line is not a `$ ` command")
        i += 1
    return out


def output_misses(expected: list[str], output: str) -> str | None:
    """None if the output holds the expected lines in order (whitespace collapsed; `...` skips), else the
    first expected line it lacks."""
    got = [" ".join(line.split()) for line in output.splitlines()]
    at = 0
    for want in expected:
        want = " ".join(want.split())
        if not want or want == "...":
            continue
        found = next((k for k in range(at, len(got)) if want in got[k]), None)
        if found is None:
            return want
        at = found + 1
    return None


def installed(program: str, path: str) -> bool:
    """Whether a command line's program is a shell builtin or on path (a `/` in it: a script of the tree)."""
    return program in BUILTINS or shutil.which(program, path=path) is not None


def programs(command: str) -> list[list[str]]:
    """The argument lists of a shell line's simple commands (split at `&&`, `||`, `;`, `|`), environment
    assignments and redirections dropped, `.venv/bin/` taken off a program's path."""
    words = shlex.split(command, comments=True)
    out: list[list[str]] = [[]]
    skip = False
    for word in words:
        if word in ("&&", "||", ";", "|", "&"):
            out.append([])
        elif skip:
            skip = False
        elif word in (">", ">>", "<", "2>", "2>&1") or re.fullmatch(r"\d?[<>]+.*", word):
            skip = word in (">", ">>", "<", "2>")
        elif not out[-1] and re.fullmatch(r"[A-Z_][A-Z0-9_]*=.*", word):
            inner = word.split("$(", 1)  # NAME=$(CMD ...): CMD is a program too
            if len(inner) == 2:
                out[-1].append(inner[1])
        elif not out[-1] and word == "sudo":
            continue
        else:
            out[-1].append(word.removeprefix(".venv/bin/"))
    return [argv for argv in out if argv]
