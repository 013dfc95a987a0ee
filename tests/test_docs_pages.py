"""Every command and example on the documentation's pages runs and prints what the page shows; the commands shown
for reference exist and parse (the conventions: tests/docs_blocks.py)."""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from tests import docs_blocks
from tests.docs_blocks import DOCS, PAGES, ROOT, Block, Command

BIN = Path(sys.executable).parent
PATH = f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"  # the installation's programs first
IN_GUEST = os.environ.get("SHUTTLE_HIL_GUEST") == "1"
SENTINEL = "@@shuttle-hil-docs rc="
PAGE_TIMEOUT_S = 1500 if IN_GUEST else 600  # the guest's Python runs 10-30x slower


def _runnable(page: Path) -> list[Block]:
    return [b for b in docs_blocks.blocks(page) if b.lang in docs_blocks.RUN]


def _workdir(tmp_path: Path) -> Path:
    """A directory that looks like a clone: the tree's files and folders linked, but `out/`, `.venv`, `.git`."""
    for entry in ROOT.iterdir():
        if entry.name not in ("out", ".venv", ".git", ".pytest_cache", ".hypothesis", "mutants"):
            (tmp_path / entry.name).symlink_to(entry)
    return tmp_path


def _env(work: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CAN_", "PYTEST_"))}
    env["PATH"] = PATH
    # python-can's ~/.canrc is the page's own; the caches (loss maps, builds, numba's) stay the user's
    env.setdefault("XDG_CACHE_HOME", str(Path.home() / ".cache"))
    env["HOME"] = str(work)
    return env


def _missing_program(commands: list[str]) -> str | None:
    for command in commands:
        for argv in docs_blocks.programs(command):
            if "/" not in argv[0] and not docs_blocks.installed(argv[0], PATH):
                return argv[0]
    return None


def _script(steps: list[tuple[str, Command | None]]) -> str:
    lines = ["exec 2>&1"]
    for shell, _ in steps:
        lines += [shell, f'echo "{SENTINEL}$?"']
    return "\n".join(lines) + "\n"


def _run_steps(steps: list[tuple[str, Command | None]], work: Path, where: str) -> None:
    """The page's steps in one shell (a later command may use an earlier one's files), in its own process group,
    killed whole at the end (a command left in the background stops with it)."""
    process = subprocess.Popen(
        ["bash", "-c", _script(steps)], cwd=work, env=_env(work), stdout=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    try:
        output, _ = process.communicate(timeout=PAGE_TIMEOUT_S)
    finally:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        process.wait()
    parts = output.split(SENTINEL)
    for i, (shell, command) in enumerate(steps):
        assert i + 1 < len(parts), f"{where}: the page's shell ended before `{shell}`:\n{output[-3000:]}"
        said = parts[i] if i == 0 else parts[i].split("\n", 1)[1] if "\n" in parts[i] else ""
        status = int(parts[i + 1].split("\n", 1)[0])
        want = command.status if command is not None else 0
        assert status == want, f"{where}: `{shell}` exited {status}, not {want}:\n{said[-3000:]}"
        if command is not None:
            missing = docs_blocks.output_misses(command.expected, said)
            assert missing is None, f"{where}: `{shell}` did not print {missing!r}; it printed:\n{said[-3000:]}"


def _steps(page: Path, work: Path, guest: bool) -> list[tuple[str, Command | None]]:
    """The page's shell steps: its console commands (in the guest only the `vcan-guest -- CMD` ones, as CMD;
    on the host all but those) and its Python blocks, written to files and run."""
    steps: list[tuple[str, Command | None]] = []
    for n, block in enumerate(_runnable(page)):
        if block.lang == "python":
            if guest:
                continue
            name = f"test_docs_block_{n}.py" if "\ndef test_" in "\n" + block.text else f"docs_block_{n}.py"
            (work / name).write_text(block.text, encoding="utf-8")
            run = "python -m pytest -q -p no:cacheprovider" if name.startswith("test_") else "python"
            steps.append((f"{run} {name}", None))
            continue
        for command in docs_blocks.commands(block):
            inner = command.guest_command
            if guest and inner is not None:
                steps.append((inner, command))
            elif not guest and inner is None:
                steps.append((command.text, command))
    return steps


def _pages_with(guest: bool) -> list[Path]:
    out = []
    for page in PAGES:
        has = [c.guest_command is not None for b in _runnable(page) if b.lang == "console"
               for c in docs_blocks.commands(b)]  # fmt: skip
        python = any(b.lang == "python" for b in _runnable(page))
        if (guest and any(has)) or (not guest and (python or not all(has))):
            out.append(page)
    return out


@pytest.mark.parametrize("page", _pages_with(guest=False), ids=lambda p: str(p.relative_to(DOCS)))
def test_the_pages_commands_and_examples_run_and_print_what_it_shows(page, tmp_path):
    work = _workdir(tmp_path)
    steps = _steps(page, work, guest=False)
    missing = _missing_program([s for s, _ in steps])
    if missing:
        pytest.skip(f"{page.name} needs {missing}")
    _run_steps(steps, work, str(page.relative_to(ROOT)))


@pytest.mark.socketcan
@pytest.mark.parametrize("page", _pages_with(guest=True), ids=lambda p: str(p.relative_to(DOCS)))
def test_the_pages_vcan_guest_commands_run_in_the_guest(page, vcan0, tmp_path):
    work = _workdir(tmp_path)
    _run_steps(_steps(page, work, guest=True), work, str(page.relative_to(ROOT)))


def _reference_commands() -> list[tuple[str, str]]:
    out = []
    for page in [*PAGES, ROOT / "README.md"]:
        for block in docs_blocks.blocks(page):
            if block.lang in docs_blocks.CHECKED:
                for line in block.text.replace("\\\n", " ").splitlines():
                    if line.strip() and not line.lstrip().startswith("#"):
                        out.append((f"{page.relative_to(ROOT)}:{block.line}", line.strip()))
    return out


@pytest.mark.parametrize(("where", "line"), _reference_commands(), ids=[w for w, _ in _reference_commands()])
def test_a_command_shown_for_reference_names_programs_that_exist_and_flags_that_parse(where, line):
    from hil.cli.main import UsageError, build_parser

    installed = False  # programs after a `pip install` on the same line are what it installs (mutmut)
    for argv in docs_blocks.programs(line):
        program = argv[0]
        if program.startswith("$") or installed:
            continue  # $EDITOR
        installed = program == "pip" and "install" in argv
        if program in ("python", "python3") and len(argv) > 1:
            script = argv[1] if argv[1] != "-m" else argv[2].replace(".", "/") + ".py"
            if argv[1] == "-m" and not (ROOT / script).is_file():
                __import__(argv[2])  # a module of an installed package (can.logconvert)
            else:
                assert (ROOT / script).is_file(), f"{where}: {script} is not in the tree"
        elif program == "shuttle-hil":
            args = argv[1:]
            if args[:1] == ["vcan-guest"] and "--" in args:
                args = [*args[: args.index("--") + 1], "true"]
            try:
                build_parser().parse_args(args)
            except SystemExit as e:
                assert e.code == 0, f"{where}: `{shlex.join(argv)}` exits {e.code}"
            except UsageError as e:
                pytest.fail(f"{where}: `{shlex.join(argv)}` does not parse: {e}")
        elif "/" in program:
            assert (ROOT / program).exists(), f"{where}: {program} is not in the tree"
        else:
            assert docs_blocks.installed(program, PATH), f"{where}: {program} is not installed"
