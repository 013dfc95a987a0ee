"""firmware_model is the ECU: integers only, and nothing from the plant, the HIL or cantools."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

FIRMWARE = Path(__file__).resolve().parents[1] / "firmware_model"
FORBIDDEN_IMPORTS = {"plant", "hil", "dbc", "cantools", "numpy", "can", "math", "fractions", "decimal"}


@pytest.mark.parametrize("path", sorted(FIRMWARE.glob("*.py")), ids=lambda p: p.name)
def test_firmware_module_imports_nothing_from_the_plant_hil_or_cantools(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""]
        else:
            continue
        for name in names:
            assert name.split(".")[0] not in FORBIDDEN_IMPORTS, f"{path.name} imports {name}"


@pytest.mark.parametrize("path", sorted(FIRMWARE.glob("*.py")), ids=lambda p: p.name)
def test_firmware_module_has_no_float_literal_or_float_call(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        assert not (isinstance(node, ast.Constant) and isinstance(node.value, float)), f"{path.name}: float literal"
        assert not (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "float"), f"{path.name}: float()"
        assert not isinstance(node, ast.Div), f"{path.name}: true division (use // with C semantics)"
