"""`shuttle-hil report`: an HTML page whose pictures exist, from a short run; bad input is one line."""

from __future__ import annotations

import json
import re

from hil.cli.main import EXIT_BAD_INPUT, EXIT_OK, main

PNG = b"\x89PNG\r\n\x1a\n"


def test_report_writes_a_page_whose_every_picture_is_a_png_beside_it(tmp_path, capsys):
    faults = tmp_path / "faults.json"
    assert main(["faults", "--duration", "40", "--seeds", "1", "--faults", "bit_flip,stale", "--workers", "1",
                 "--json", "--quiet"]) == EXIT_OK  # fmt: skip
    faults.write_text(capsys.readouterr().out)
    out = tmp_path / "report"
    assert main(["report", "--out", str(out), "--duration", "30", "--realtime", "2", "--faults-json", str(faults),
                 "--pil", "5", "--quiet"]) == EXIT_OK  # fmt: skip
    page = (out / "index.html").read_text()
    pictures = re.findall(r'<img src="([^"]+)"', page)
    assert len(pictures) == 6  # Figs. 5, 11, 15, 16, the timing and the benefit against SOC
    for name in pictures:
        assert (out / name).read_bytes()[:8] == PNG
    assert "http" not in page  # self-contained: nothing from the network
    assert "Table 6" in page and "vdclink" in page
    assert "15 runs; km/kWh benefit over the uniform split" in page  # the SOC sweep: 5 SOCs x 3 strategies
    pil_rows = 5 if "instructions per step" in page else 0  # with QEMU and the cross compiler installed
    assert pil_rows or "Not measured: qemu-system-arm is not installed" in page or "arm-none-eabi-gcc" in page
    assert page.count("<tr>") == 1 + len(json.loads(faults.read_text())["results"]) + pil_rows


def test_report_refuses_a_campaign_file_that_is_not_one(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"rows": []}')
    assert main(["report", "--out", str(tmp_path / "r"), "--faults-json", str(bad)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot read the campaign JSON" in err
    assert main(["report", "--out", str(tmp_path / "r"), "--faults-json", str(tmp_path / "missing.json")]) == 2
    bad.write_text('{"cycle": "x", "baseline": {}, "results": [{"fault": "loss"}]}')
    assert main(["report", "--out", str(tmp_path / "r"), "--faults-json", str(bad)]) == EXIT_BAD_INPUT
    assert "result 0 has no 'target'" in capsys.readouterr().err
