"""The command as python-can's tools spell it: bus flags, python-can's configuration and environment honoured
field by field (flags win), --version, -v and --debug, every default in --help, the log files named."""

from __future__ import annotations

import argparse
import json
import re

import can
import pytest

from dbc import BITRATE
from hil.bench.bus_config import BusConfig
from hil.cli.main import EXIT_BAD_INPUT, EXIT_OK, build_parser, main, version

SHORT = ["--duration", "1", "--strategy", "uniform"]


@pytest.fixture(autouse=True)
def _no_can_config(monkeypatch, tmp_path):
    """No python-can configuration but what a test gives: an empty home, no CAN_* variables."""
    monkeypatch.setenv("HOME", str(tmp_path))
    for name in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_BITRATE", "CAN_CONFIG"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(can, "rc", {})


def _compare_json(capsys, *argv: str) -> dict:
    assert main(["compare", *SHORT, "--json", *argv]) == EXIT_OK
    return json.loads(capsys.readouterr().out)["timing"]["uniform"]


def test_without_configuration_the_bench_uses_the_virtual_bus_at_the_dbcs_bit_rate(capsys):
    timing = _compare_json(capsys)
    assert (timing["interface"], timing["bitrate"], timing["fd"]) == ("virtual", BITRATE, False)


def test_python_cans_environment_fills_the_bit_rate_and_a_flag_overrides_it(capsys, monkeypatch):
    monkeypatch.setenv("CAN_BITRATE", "250000")
    assert _compare_json(capsys)["bitrate"] == 250000
    assert _compare_json(capsys, "-b", "125000")["bitrate"] == 125000


def test_a_flag_wins_over_python_cans_environment_and_over_bus_kwargs(capsys, monkeypatch):
    """The named flags first: an interface in the environment that would not even open is not looked at, and
    a bit rate in --bus-kwargs does not replace -b (python-can's own tools let --bus-kwargs win; here the flag
    that names the field does)."""
    monkeypatch.setenv("CAN_INTERFACE", "no-such-bus")
    assert _compare_json(capsys, "-i", "virtual")["interface"] == "virtual"
    cfg = BusConfig("virtual", "a", 1000, kwargs={"bitrate": 5}).resolved()
    assert cfg.bitrate == 1000 and "bitrate" not in cfg.kwargs


def test_python_cans_config_file_fills_every_field_it_names(capsys, tmp_path):
    (tmp_path / ".canrc").write_text("[default]\ninterface = virtual\nchannel = from-canrc\nbitrate = 333333\n")
    timing = _compare_json(capsys)
    assert (timing["interface"], timing["channel"], timing["bitrate"]) == ("virtual", "from-canrc", 333333)
    assert _compare_json(capsys, "--channel", "from-flag")["channel"] == "from-flag"


def test_fd_and_bus_kwargs_reach_python_can(monkeypatch):
    opened = {}

    def bus(**kwargs):
        opened.update(kwargs)
        raise can.CanError("stop here")

    monkeypatch.setattr(can, "Bus", bus)
    args = build_parser().parse_args(
        ["compare", "-i", "virtual", "-c", "x", "--fd", "--data-bitrate", "2000000", "--bus-kwargs",
         "receive_own_messages=True", "serial=1234"]
    )  # fmt: skip
    from hil.cli import options

    with pytest.raises(Exception, match="cannot open the CAN bus"):
        options.bus_config(args).resolved().open()
    assert opened == {
        "interface": "virtual", "channel": "x", "bitrate": BITRATE, "fd": True, "data_bitrate": 2000000,
        "receive_own_messages": True, "serial": 1234,
    }  # fmt: skip


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["-i", "no-such-bus"], "argument -i/--interface: invalid choice: 'no-such-bus'"),
        (["-b", "fast"], "--bitrate must be a whole number, got 'fast'"),
        (["-b", "0"], "--bitrate must be at least 1"),
        (["--bus-kwargs", "=3"], "Unable to parse bus keyword argument '=3'"),
        (["--filter", "zz"], "--filter must be ID:MASK or ID~MASK in hex, got 'zz'"),
        (["--timing", "f_clock=8000000"], "Invalid --timing argument"),
    ],
)
def test_a_wrong_bus_flag_is_one_line_with_exit_2(capsys, argv, needle):
    assert main(["compare", *SHORT, *argv]) == EXIT_BAD_INPUT
    captured = capsys.readouterr()
    assert captured.out == "" and len(captured.err.strip().splitlines()) == 1 and needle in captured.err, captured


def test_a_bad_python_can_configuration_is_one_line(capsys, monkeypatch):
    monkeypatch.setenv("CAN_INTERFACE", "no-such-bus")
    assert main(["compare", *SHORT]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Unknown interface type" in err, err


@pytest.mark.parametrize("rate", ["abc", "0", "-5", "1.5"])
def test_a_bit_rate_from_the_environment_or_a_file_that_is_no_whole_number_is_one_line(capsys, monkeypatch, tmp_path,
                                                                                       rate):  # fmt: skip
    monkeypatch.setenv("CAN_BITRATE", rate)  # accepted, and printed as "bitrate": "abc" (issue 32)
    assert main(["compare", *SHORT]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "must be a whole number of bit/s above 0, got '" in err, err
    monkeypatch.delenv("CAN_BITRATE")
    (tmp_path / ".canrc").write_text(f"[default]\nbitrate = {rate}\n")
    assert main(["compare", *SHORT]) == EXIT_BAD_INPUT and "whole number of bit/s" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("interface = virtual\n", "File contains no section headers"),
        ("[default]\ninterface\n", "line 2 is not KEY = VALUE"),
        ("[default]\ninterface = virtual\n[default]\n", "section 'default' already exists"),
        (b"\xa9\x00\xff[default]", "not a text file (UTF-8)"),
    ],
)
def test_a_config_file_python_can_cannot_read_is_one_line_naming_it(capsys, tmp_path, text, needle):
    rc = tmp_path / ".canrc"
    rc.write_bytes(text if isinstance(text, bytes) else text.encode())
    for flags in ([], ["-i", "virtual"]):  # read even when the flags name the interface: python-can reads it
        assert main(["compare", *SHORT, *flags]) == EXIT_BAD_INPUT
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and f"configuration file {rc}" in err and needle in err, err


def test_log_filters_keep_only_the_named_frames_and_do_not_change_the_run(capsys, tmp_path):
    whole, only = tmp_path / "all.log", tmp_path / "only.log"
    a = _compare_json(capsys, "--log", str(whole))
    b = _compare_json(capsys, "--log", str(only), "--filter", "100:7FF", "7F0~7FF")
    ids = {line.split()[2].split("#")[0] for line in only.read_text().splitlines()}
    assert ids == {f"{i:03X}" for i in _ids(whole)} - {"7F0"} and "100" in ids
    assert b["log"]["frames"] < a["log"]["frames"] and b["frames_sent"] == a["frames_sent"]


def _ids(path) -> set[int]:
    return {int(line.split()[2].split("#")[0], 16) for line in path.read_text().splitlines()}


def test_several_strategies_write_one_log_each_named_on_stderr_and_in_json(capsys, tmp_path):
    log = tmp_path / "run.asc.gz"
    assert main(["compare", "--duration", "1", "--log", str(log)]) == EXIT_OK
    err = capsys.readouterr().err
    for strategy in ("uniform", "vnorm", "vdclink"):
        path = tmp_path / f"run-{strategy}.asc.gz"
        assert path.exists() and f"bus log {path} (" in err
    assert main(["compare", "--duration", "1", "--log", str(log), "--json"]) == EXIT_OK
    timing = json.loads(capsys.readouterr().out)["timing"]
    assert {s: t["log"]["path"] for s, t in timing.items()} == {
        s: str(tmp_path / f"run-{s}.asc.gz") for s in ("uniform", "vnorm", "vdclink")
    }


def test_version_is_the_installed_distributions(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == f"shuttle-hil {version()}"
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", version())


def test_verbose_logs_the_bus_and_the_log_on_stderr_and_debug_also_python_cans(capsys, tmp_path):
    assert main(["compare", *SHORT, "--quiet", "-v", "--log", str(tmp_path / "a.log")]) == EXIT_OK
    err = capsys.readouterr().err
    assert "shuttle-hil: INFO: hil.bench.run: both nodes on virtual channel" in err
    assert "shuttle-hil: INFO: hil.bench.run: bus log" in err
    assert "DEBUG" not in err
    assert main(["compare", *SHORT, "--quiet", "--debug"]) == EXIT_OK
    assert "DEBUG: hil.bench.bus_config: opening can.Bus(interface='virtual'" in capsys.readouterr().err


def test_every_option_of_every_verb_has_help_and_shows_its_default():
    parser = build_parser()
    verbs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    for name, verb in verbs.items():
        formatter = verb._get_formatter()
        for action in verb._actions:
            if not action.option_strings or action.help == argparse.SUPPRESS:
                continue
            assert action.help, f"{name} {action.option_strings[0]}: no help"
            text = formatter._expand_help(action)
            if action.default not in (None, False, argparse.SUPPRESS) and action.dest != "help":
                assert "default" in text, f"{name} {action.option_strings[0]}: help hides its default"


def test_a_bus_config_resolves_given_fields_first():
    cfg = BusConfig("virtual", "a", 1000, kwargs={"receive_own_messages": False}).resolved()
    assert (cfg.interface, cfg.channel, cfg.bitrate, cfg.kwargs) == (
        "virtual",
        "a",
        1000,
        {"receive_own_messages": False},
    )
