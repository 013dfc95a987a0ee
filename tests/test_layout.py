"""The tree keeps its shape: imports run one way, modules stay small, and the layout page's table is the tree."""

from __future__ import annotations

import ast
import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("plant", "dbc", "firmware_model", "hil")
# what each part of hil/ may import from hil (cli -> report, faults -> bench, ecu), besides itself
HIL_MAY_IMPORT = {
    "bench": set(), "ecu": {"bench"}, "faults": {"bench", "ecu"}, "report": {"bench", "ecu"},
    "testing": {"bench", "ecu", "faults"},
}  # fmt: skip
MAX_LINES = 400


def _modules(*tops: str) -> list[Path]:
    return sorted(p for top in tops for p in (ROOT / top).rglob("*.py"))


def _imported(path: Path) -> set[str]:
    """Every module `path` imports, at any depth of its code; `from hil import x` counts as hil.x."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


@pytest.mark.parametrize("path", _modules(*(f"hil/{part}" for part in HIL_MAY_IMPORT)), ids=_rel)
def test_hil_module_imports_only_its_own_part_and_the_parts_below_it(path):
    part = path.relative_to(ROOT / "hil").parts[0]
    allowed = HIL_MAY_IMPORT[part] | {part}
    for name in _imported(path):
        bits = name.split(".")
        if bits[0] == "hil" and len(bits) > 1 and bits[1] in {"bench", "ecu", "faults", "report", "cli", "testing"}:
            assert bits[1] in allowed, f"{_rel(path)} (hil/{part}) imports {name}"


@pytest.mark.parametrize("path", _modules("plant", "dbc", "firmware_model"), ids=_rel)
def test_plant_dbc_and_firmware_import_nothing_from_hil(path):
    assert not {n for n in _imported(path) if n.split(".")[0] == "hil"}, f"{_rel(path)} imports hil"


def _generated() -> set[str]:
    """The generated modules: the ones ruff is told to leave alone (pyproject.toml)."""
    with (ROOT / "pyproject.toml").open("rb") as f:
        return set(tomllib.load(f)["tool"]["ruff"]["extend-exclude"])


def test_no_hand_written_module_is_over_400_lines():
    generated = _generated()
    assert generated, "pyproject.toml names the generated modules"
    long = {
        _rel(p): n
        for p in _modules(*PACKAGES, "tests", "bench")
        if _rel(p) not in generated and (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    assert not long, f"over {MAX_LINES} lines: {long}"


LAYOUT_PAGE = ROOT / "docs" / "design" / "layout.md"


def _layout_table_rows() -> list[str]:
    text = LAYOUT_PAGE.read_text(encoding="utf-8")
    start = text.index("| package | holds |")
    end = text.find("\n\n", start)
    return text[start : end if end >= 0 else len(text)].splitlines()[2:]


PATH = re.compile(r"[\w./-]+(\.py|\.dbc|\.sh|\.c|\.h|/)")  # a file or a folder; `vcu.c/.h` is two files


def _named(rows: list[str]) -> set[str]:
    """Each path the table names: `a/b.py` itself, or `b.py` in a row that names its folder `a/`."""
    named: set[str] = set()
    for row in rows:
        ticks = [t for t in re.findall(r"`([^`]+)`", row) if PATH.fullmatch(t) and "/." not in t]
        folders = [t for t in ticks if t.endswith("/")]
        for t in ticks:
            named.add(t)
            named.update(folder + t for folder in folders if "/" not in t)
    return named


def _needs_a_row(path: Path) -> bool:
    """Every module but an `__init__.py` that is only its docstring."""
    if path.name != "__init__.py":
        return True
    body = ast.parse(path.read_text(encoding="utf-8")).body
    return not (len(body) <= 1 and all(isinstance(n, ast.Expr) for n in body))


def test_the_layout_table_names_every_module_of_the_tree():
    named = _named(_layout_table_rows())
    missing = [_rel(p) for p in _modules(*PACKAGES) if _needs_a_row(p) and _rel(p) not in named]
    assert not missing, f"docs/design/layout.md's package table does not name {missing}"


def test_the_layout_table_names_only_what_is_in_the_tree():
    paths = {t for t in _named(_layout_table_rows()) if "/" in t}
    gone = sorted(t for t in paths if not (ROOT / t).exists())
    assert not gone, f"docs/design/layout.md's package table names paths that do not exist: {gone}"


def test_every_data_file_of_a_package_is_installed_with_it():
    """`pip install .` (not editable) ships what the code reads at run time: every file of a package's tree that
    is not Python is matched by `[tool.setuptools.package-data]` (the PIL target's sources were not, and
    `--controller pil` failed on an installed copy)."""
    with (ROOT / "pyproject.toml").open("rb") as f:
        patterns = tomllib.load(f)["tool"]["setuptools"]["package-data"]
    left_out = []
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*"):
            if path.is_dir() or path.suffix in (".py", ".pyc") or "__pycache__" in path.parts:
                continue
            owner = path.parent
            while owner.relative_to(ROOT).as_posix().replace("/", ".") not in patterns and owner != ROOT / package:
                owner = owner.parent
            globs = patterns.get(owner.relative_to(ROOT).as_posix().replace("/", "."), [])
            if not any(path.relative_to(owner).match(g) and len(path.relative_to(owner).parts) == len(Path(g).parts)
                       for g in globs):  # fmt: skip
                left_out.append(_rel(path))
    assert not left_out, f"not in [tool.setuptools.package-data]: {left_out}"
