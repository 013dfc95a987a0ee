"""The fuzz harnesses (tests/fuzz/, run by bench/fuzz.py) in CI: the ECU C's each built with libFuzzer, ASan and
UBSan, the Python ones (the plant's receive path, the log readers) run by atheris; each one's committed corpus and
regression inputs run clean, a short fuzzing budget finding nothing; and each harness's invariants shown to catch
a bug planted in the code it fuzzes."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from bench import fuzz

HARNESSES = [pytest.param(h, marks=pytest.mark.skipif(fuzz.available(h) is not None, reason=fuzz.available(h) or ""))
             for h in fuzz.HARNESSES]  # fmt: skip

BUDGET_S = 20.0  # of fuzzing per harness in CI; bench/fuzz.py runs them for hours
PLANT_BUDGET_S = 120.0  # the most a planted bug may take to be found (it stops at the finding)

_UNPACK_FL = "const uint8_t *src_p,\n    size_t size)\n{\n    uint16_t trq_cmd_setpoint;\n\n    "  # cantools' code
_TAKEN = "its last command taken says"  # plant_rx's finding: a torque its command does not call for
# a bug per harness (the plant's receive path: three), in the code it fuzzes: (harness, file, the text, the bug, what
# the finding says); the Python harnesses' files are paths under their copy of the packages
PLANTED = [
    ("ecu", "vcu.c", "int32_t value = min_i32(targets[w], previous + rate);", "int32_t value = targets[w];", ""),
    ("wire", "shuttle_wire.c", _UNPACK_FL + "if (size < 4u) {", _UNPACK_FL + "if (size < 1u) {", ""),  # reads past
    ("e2e", "e2e_p01.c", "(delta <= rx->max_delta)", "(delta <= (rx->max_delta + 1U))", ""),
    ("xcp", "xcp_cal.c", "if ((v < lim->min) || (v > lim->max)) {", "if (v < lim->min) {", ""),
    ("isotp", "isotp.c", "!= (uint32_t)t->rx_sn) {", "== 16U) {", ""),
    ("secoc", "secoc.c", "&frame[SECOC_MAC_OFFSET], SECOC_MAC_BYTES)", "&frame[SECOC_MAC_OFFSET], 1U)", ""),
    ("plant_rx", "firmware_model/wire_rx.py", "if data[0] != crc(data):", "if False:",  # the CRC not checked
     "its E2E check fails (autosar-e2e)"),
    ("plant_rx", "hil/bench/plant_port.py", "self.enabled[wheel] = enable == 1 and mode != CMD_OFF",
     "self.enabled[wheel] = mode != CMD_OFF", _TAKEN),  # Enable ignored: found by sealed inputs only
    ("plant_rx", "hil/bench/plant_port.py", "timed_out = self.age[w] > COMMAND_TIMEOUT_STEPS", "timed_out = False",
     _TAKEN),  # the command timeout gone: as well
    ("logs", "hil/bench/log_read.py", "    except Exception as exc:  # a third-party", "    except OSError as exc:  #",
     "uncaught "),
]


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Callable[[str], Path]:
    """Each harness built once for this module's tests (as it is committed)."""
    cache: dict[str, Path] = {}

    def get(harness: str) -> Path:
        if harness not in cache:
            cache[harness] = fuzz.build(harness, tmp_path_factory.mktemp(f"fuzz-{harness}"))
        return cache[harness]

    return get


@pytest.mark.parametrize("harness", HARNESSES)
def test_fuzzing_each_harness_from_its_corpus_finds_no_crash_and_breaks_no_invariant(harness, built, tmp_path):
    result = fuzz.fuzz(harness, BUDGET_S, tmp_path, exe=built(harness))
    assert result.finding is None, (result.finding, result.artifact)
    assert result.executions > 100 and 0 < result.edges
    assert harness in fuzz.PY_HARNESSES or result.edges <= result.edges_total  # atheris's total is not known


@pytest.mark.parametrize("harness", HARNESSES)
def test_every_committed_seed_and_regression_input_runs_clean(harness, built):
    exe = built(harness)
    inputs = sorted((fuzz.CORPUS_DIR / harness).iterdir()) + fuzz.regressions(harness)
    assert inputs, f"tests/fuzz/corpus/{harness} is empty: python -m bench.fuzz --seed-corpus"
    run = fuzz.replay(exe, inputs)
    assert run.returncode == 0, run.stderr[-2000:]


@pytest.mark.parametrize(
    ("harness", "name", "text", "bug", "found_as"),
    [pytest.param(*p, marks=h.marks, id=f"{p[0]}-{p[1].rsplit('/', 1)[-1]}-{i}")
     for i, p in enumerate(PLANTED) for h in HARNESSES if h.values[0] == p[0]],
)  # fmt: skip
def test_a_bug_planted_in_the_code_a_harness_fuzzes_is_found(harness, name, text, bug, found_as, tmp_path):
    def plant(sources: Path) -> None:
        source = sources / name
        code = source.read_text()
        assert text in code, f"{name} no longer has {text!r}: plant another bug"
        source.write_text(code.replace(text, bug, 1))

    result = fuzz.fuzz(harness, PLANT_BUDGET_S, tmp_path, patch=plant)
    assert result.finding is not None, f"{harness}: {result.executions} executions found no trace of {bug!r}"
    assert found_as in result.finding, result.finding  # the bug, not a broken copy of the code


@pytest.mark.parametrize("harness", [h for h in HARNESSES if h.values[0] == "logs"])
def test_merging_adds_the_inputs_of_new_coverage_to_a_python_harnesss_corpus(harness, built, tmp_path):
    """libFuzzer's -merge=1 runs the program again by its argv[0]: atheris's harness script, which cannot be run
    by itself, so every merge of a Python harness added nothing (the logs hour's corpus was lost so)."""
    seeds, scratch = tmp_path / "seeds", tmp_path / "scratch"
    seeds.mkdir()
    scratch.mkdir()
    (seeds / "candump").write_bytes(b"\x04(1.000000) can0 123#1122\n")  # SUFFIXES[4]: .log
    (scratch / "asc").write_bytes(b"\x00date Mon Jan 1 00:00:00.000 am 2024\nbase hex timestamps absolute\n")
    assert fuzz.merge_into(built(harness), harness, seeds, scratch) == 1
