"""The documentation site builds without a warning, its links resolve, it loads in a browser, it holds every verb,
flag, message and public function, and every command and example on its pages runs (tests/docs_blocks.py)."""

from __future__ import annotations

import html
import http.server
import json
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tests import docs_blocks
from tests.docs_blocks import BUILD_TIME, CHECKED, DATA, DOCS, PAGES, ROOT, RUN

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


def _sphinx(builder: str, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "sphinx", "-b", builder, "-W", "--keep-going", "-q", "-E", str(DOCS), str(out)],
        capture_output=True, text=True, timeout=600, check=False, cwd=ROOT,
    )  # fmt: skip


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    start = time.monotonic()
    done = _sphinx("html", out)
    took = time.monotonic() - start
    BUILD_TIME.parent.mkdir(exist_ok=True)
    BUILD_TIME.write_text(f"{took:.1f}\n")
    assert done.returncode == 0, f"sphinx-build -W failed:\n{done.stderr[-5000:]}"
    return out


pytestmark = pytest.mark.xdist_group("docs")


def _text(page: Path) -> str:
    return html.unescape(re.sub(r"<[^>]+>", " ", page.read_text(encoding="utf-8")))


def test_the_site_builds_with_warnings_as_errors(site):
    assert (site / "index.html").is_file()
    built = {p.relative_to(site).with_suffix("") for p in site.rglob("*.html")}
    for page in PAGES:  # every page is in the site (a page left out of every toctree is a warning, too)
        assert page.relative_to(DOCS).with_suffix("") in built, page


def test_every_link_inside_the_project_resolves(tmp_path):
    done = _sphinx("linkcheck", tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    report = (tmp_path / "output.json").read_text(encoding="utf-8").splitlines()
    broken = [r for r in map(json.loads, report) if r["status"] not in ("working", "ignored", "unchecked")]
    assert not broken, broken


def test_the_cli_page_has_every_verb_and_every_flag(site):
    import argparse

    from hil.cli.main import build_parser

    text = _text(site / "reference" / "cli.html")
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for verb, parser in sub.choices.items():
        assert f"shuttle-hil {verb}" in text, verb
        for action in parser._actions:
            for flag in action.option_strings:
                assert flag in text or flag in ("-h", "--help"), (verb, flag)  # sphinx-argparse leaves out -h


def test_the_dbc_page_has_every_message_and_signal_as_cantools_reads_the_dbc(site):
    import cantools

    text = _text(site / "reference" / "dbc.html")
    for message in cantools.database.load_file(ROOT / "dbc" / "shuttle.dbc").messages:
        assert f"ID 0x{message.frame_id:03X} ({message.frame_id}), {message.length} bytes" in text, message.name
        for signal in message.signals:
            assert signal.name in text and (signal.comment or "") in " ".join(text.split()), signal.name
            for name in (signal.choices or {}).values():
                assert str(name) in text, (signal.name, name)


def test_the_reference_pages_have_every_exit_code_column_key_and_public_function(site):
    from hil.batch.sweep import COLUMNS
    from hil.cli.main import EXIT_MEANINGS
    from plant import vehicle_file

    codes = _text(site / "reference" / "exit-codes.html")
    assert all(f" {code} " in codes and meaning.split(" (")[0] in codes for code, meaning in EXIT_MEANINGS.items())
    columns = _text(site / "reference" / "sweep-columns.html")
    assert all(name in columns for name in COLUMNS)
    schema = _text(site / "reference" / "vehicle-schema.html")
    for line in vehicle_file.schema_markdown().splitlines():
        key = re.match(r"\| `(\w+)` \|", line)
        if key:
            assert key.group(1) in schema, key.group(1)
    api = (site / "reference" / "api.html").read_text(encoding="utf-8")
    for name in ("hil.testing.bench.Bench", "hil.testing.bench.Bench.run", "hil.testing.bench.Bench.fault",
                 "hil.testing.pytest_plugin.hil_bench", "hil.faults.interface.FaultInjectingBus",
                 "plant.vehicle_file.load", "plant.vehicle_file.VehicleSpec"):  # fmt: skip
        assert f'id="{name}"' in api, name


CHECK_PAGE = """<!doctype html><html><body><pre id="result">running</pre><script>
const pages = %s;
const frame = document.createElement("iframe");
document.body.appendChild(frame);
function load(url) {
  return new Promise(done => { frame.onload = () => done(frame.contentDocument); frame.src = url; });
}
async function settle(doc) {
  await new Promise(r => setTimeout(r, 50));
  await Promise.all([...doc.images].map(i => i.complete ? 0 : new Promise(r => { i.onload = i.onerror = r; })));
}
(async () => {
  const seen = {};
  for (const page of pages) {
    const doc = await load(page); await settle(doc);
    seen[page] = { title: doc.title, main: !!doc.querySelector("article"),
      images: doc.images.length, loaded: [...doc.images].filter(i => i.complete && i.naturalWidth > 0).length };
  }
  const search = await load("search.html?q=gamma");
  let hits = 0;
  for (let i = 0; i < 200 && hits === 0; i++) {
    await new Promise(r => setTimeout(r, 100));
    hits = search.querySelectorAll("#search-results li, ul.search li").length; }
  document.getElementById("result").textContent = JSON.stringify({ pages: seen, search_hits: hits });
})();
</script></body></html>"""


@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (apt install chromium)")
def test_every_page_and_image_loads_in_headless_chromium_and_search_finds_gamma(site):
    pages = sorted(str(p.relative_to(site)) for p in site.rglob("*.html") if "_static" not in p.parts)
    requests: list[tuple[str, int]] = []

    class Handler(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, directory=str(site), **kwargs)

        def do_GET(self):
            if self.path == "/__check__.html":
                body = (CHECK_PAGE % json.dumps(pages)).encode()
                self.send_response(200)
                self.send_header("Content-Type", "text/html")
                self.end_headers()
                self.wfile.write(body)
                return
            super().do_GET()

        def log_request(self, code="-", size="-"):
            requests.append((self.path, int(code)))

        def log_message(self, format, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        done = subprocess.run(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=120000",
             "--dump-dom", f"http://127.0.0.1:{server.server_address[1]}/__check__.html"],
            capture_output=True, text=True, timeout=300, check=False,
        )  # fmt: skip
    finally:
        server.shutdown()
    found = re.search(r'<pre id="result">(\{.*?\})</pre>', done.stdout, re.DOTALL)
    assert found, done.stdout[-2000:] + done.stderr[-2000:]
    seen = json.loads(html.unescape(found.group(1)))
    assert sorted(seen["pages"]) == pages
    for page, got in seen["pages"].items():
        assert got["title"] and got["main"], page
        assert got["images"] == got["loaded"], page
    assert sum(got["images"] for got in seen["pages"].values()) >= 6  # the figures the pages show
    failed = sorted({(path, code) for path, code in requests if code >= 400 and path != "/favicon.ico"})
    assert not failed, failed  # every page, image, style sheet and script the browser asked for was there
    assert seen["search_hits"] > 0


def test_every_code_block_is_run_checked_or_data():
    for page in PAGES:
        for block in docs_blocks.blocks(page):
            assert block.lang in RUN + CHECKED + DATA, f"{page.relative_to(ROOT)}:{block.line}: {block.lang}"
