"""Line and branch coverage of the ECU's C from the test suite (gcov through gcovr).

    SHUTTLE_HIL_C_COVERAGE=out/c-coverage .venv/bin/python -m pytest -q    # the tests build their C there
    .venv/bin/python bench/c_coverage.py out/c-coverage --fail-under-line 100

Prints, per file (vcu.c, ecu.c, e2e_p01.c; the diagnostic port's ecu_uds.c, isotp.c, uds.c, uds_dtc.c, dtc.c),
the lines and branches taken, then every line not run and every branch not taken with its source line; exits 1
when the line coverage of any file is below --fail-under-line (what .ci/run holds) or its branch coverage below
--fail-under-branch. The counts are those of every process that loaded the libraries, written when each exits.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

FILES = ("vcu.c", "ecu.c", "e2e_p01.c", "ecu_uds.c", "isotp.c", "uds.c", "uds_dtc.c", "dtc.c", "aes128.c", "cmac.c",
         "secoc.c")  # fmt: skip


def _gcovr(root: Path) -> dict:
    gcovr = shutil.which("gcovr") or str(Path(sys.executable).with_name("gcovr"))
    pattern = r".*/(" + "|".join(name.replace(".", r"\.") for name in FILES) + ")$"
    run = subprocess.run(
        [gcovr, "--root", str(root), "--filter", pattern, "--json", "-", str(root)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    if run.returncode != 0:
        raise SystemExit(f"c_coverage: gcovr failed: {run.stderr.strip().splitlines()[-1:]}")
    return json.loads(run.stdout)


def summarise(root: Path) -> dict[str, dict]:
    """{file: {"lines": (run, all), "branches": (taken, all), "missed_lines": [...], "missed_branches": [...]}},
    the counts of every build under root (the wire and the ECU libraries both hold e2e_p01.c) added up."""
    merged: dict[str, dict[int, dict]] = {}
    for entry in _gcovr(root)["files"]:
        name = Path(entry["file"]).name
        lines = merged.setdefault(name, {})
        for line in entry["lines"]:
            if line.get("gcovr/noncode"):
                continue
            seen = lines.setdefault(line["line_number"], {"count": 0, "branches": {}})
            seen["count"] += line["count"]
            for i, branch in enumerate(line.get("branches", [])):
                seen["branches"][i] = seen["branches"].get(i, 0) + branch["count"]
    out = {}
    for name in FILES:
        lines = merged.get(name, {})
        branches = [(n, i, c) for n, line in lines.items() for i, c in line["branches"].items()]
        out[name] = {
            "lines": (sum(1 for line in lines.values() if line["count"] > 0), len(lines)),
            "branches": (sum(1 for _, _, c in branches if c > 0), len(branches)),
            "missed_lines": sorted(n for n, line in lines.items() if line["count"] == 0),
            "missed_branches": sorted((n, i) for n, i, c in branches if c == 0),
        }
    return out


def _pct(part: tuple[int, int]) -> float:
    return 100.0 * part[0] / part[1] if part[1] else 0.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("root", type=Path, help="the SHUTTLE_HIL_C_COVERAGE directory of a test run")
    ap.add_argument("--fail-under-line", type=float, default=0.0, metavar="PCT")
    ap.add_argument("--fail-under-branch", type=float, default=0.0, metavar="PCT")
    args = ap.parse_args(argv)
    if not any(args.root.glob("**/*.gcda")):
        print(f"c_coverage: no gcov counts under {args.root} (run the tests with SHUTTLE_HIL_C_COVERAGE)")
        return 2
    figures = summarise(args.root.resolve())
    failed = False
    print(f"{'file':<12} {'lines':>15} {'branches':>15}")
    for name, f in figures.items():
        print(f"{name:<12} {_pct(f['lines']):6.1f} % {f['lines'][0]:>3}/{f['lines'][1]:<3} "
              f"{_pct(f['branches']):6.1f} % {f['branches'][0]:>3}/{f['branches'][1]:<3}")  # fmt: skip
        failed |= _pct(f["lines"]) < args.fail_under_line or _pct(f["branches"]) < args.fail_under_branch
    for name, f in figures.items():
        source = next(args.root.glob(f"**/{name}")).read_text().splitlines()
        for n in f["missed_lines"]:
            print(f"{name}:{n}: line not run: {source[n - 1].strip()}")
        for n, i in f["missed_branches"]:
            print(f"{name}:{n}: branch {i} not taken: {source[n - 1].strip()}")
    if failed:
        print(f"c_coverage: below the floor (lines {args.fail_under_line:g} %, branches {args.fail_under_branch:g} %)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
