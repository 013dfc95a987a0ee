"""A batch's journal: each task's result appended to a JSON Lines file as it finishes (`--out FILE`), so that a
batch stopped midway (a lost Dask scheduler, a kill, Ctrl-C) keeps what it finished, and read back (`--resume
FILE`) so that a rerun runs only the rest.

Line 1 is the header, `{"journal": KIND, "batch": {...}}`: what decides the batch's tasks and their results
(its cycle, vehicle, controller, bus, the code that computes them: `code_version`, and every task's label in
order). Each further line is one finished task,
`{"index": I, "label": "...", "result": {...}}`, handed to the operating system as it is written. Resuming, the
header must be this batch's (else one line says what differs); a torn last line (a writer killed mid-line) is left
out and written again; a task's line whose label is not the batch's I-th is a damaged journal.
"""

from __future__ import annotations

import json
from collections.abc import Collection, Mapping, Sequence
from functools import cache
from pathlib import Path
from typing import IO, Any

from plant.cache import files_digest
from plant.user_files import RefusedFileError, read_regular

MAX_BYTES = 256 * 1024 * 1024  # a journal larger than this is not one the bench wrote
PACKAGES = ("dbc", "firmware_model", "hil", "plant")  # the code a result depends on (its data files too)


class JournalError(ValueError):
    """A journal that cannot be resumed from; the message says which file and why."""


def _normal(value: Any) -> Any:
    """As JSON reads it back (tuples are lists), so that a header compares equal to the one read."""
    return json.loads(json.dumps(value))


@cache
def code_version() -> str:
    """The package's version and a digest of every file of its packages: a journal written by other code (an
    upgrade, an edit) is not resumed, since its results need not equal this code's."""
    from importlib import metadata

    root = Path(__file__).resolve().parents[2]
    paths = [path for package in PACKAGES for path in sorted((root / package).rglob("*"))
             if path.is_file() and "__pycache__" not in path.parts]  # fmt: skip
    try:
        version = metadata.version("shuttle-hil")
    except metadata.PackageNotFoundError:  # run from a source tree that is not installed
        version = "source"
    return f"{version}+{files_digest(paths, root)[:16]}"


class Journal:
    """The journal of one batch at `path`: new (`resume` False: any file there is replaced) or resumed."""

    def __init__(self, path: Path, kind: str, batch: Mapping[str, Any], labels: Sequence[str], resume: bool,
                 keys: Collection[str] = ()) -> None:  # fmt: skip
        """`keys`: what each result holds (a resumed one without them is a damaged journal)."""
        self.path = path
        self.header = {"journal": kind, "batch": _normal({**batch, "code": code_version(), "tasks": list(labels)})}
        self.done: dict[int, Any] = _read(path, self.header, list(labels), set(keys)) if resume else {}
        if not resume and path.is_file() and path.stat().st_size > 0:  # a rerun that forgot --resume
            raise JournalError(f"{path} holds a journal already: --resume {path} goes on with it (or remove it)")
        self._file: IO[str] = _open(path, resume)
        if not resume:
            self._line(self.header)

    def add(self, index: int, label: str, result: Any) -> None:
        """One finished task, on disk before the next."""
        self._line({"index": index, "label": label, "result": result})
        self.done[index] = _normal(result)

    def _line(self, doc: Mapping[str, Any]) -> None:
        try:
            self._file.write(json.dumps(doc, separators=(",", ":")) + "\n")
            self._file.flush()
        except OSError as exc:  # a full disk: the batch stops, what is on disk stays resumable
            raise JournalError(f"{self.path}: cannot write the journal: {exc.strerror}") from None

    def close(self) -> None:
        self._file.close()


def _open(path: Path, resume: bool) -> IO[str]:
    try:
        if resume:
            _drop_torn_line(path)
        return path.open("a" if resume else "w", encoding="utf-8")
    except OSError as exc:
        raise JournalError(f"{path}: cannot write the journal: {exc.strerror}") from None


def _drop_torn_line(path: Path) -> None:
    """A last line without its newline (its writer killed mid-line) cut off, to be written again."""
    with path.open("rb+") as f:
        data = f.read()
        if data and not data.endswith(b"\n"):
            f.truncate(data.rfind(b"\n") + 1)


def _read(path: Path, header: dict[str, Any], labels: list[str], keys: set[str]) -> dict[int, Any]:
    """The results a journal holds, by task index; a file that is not this batch's journal is one line."""
    try:
        data = read_regular(path, MAX_BYTES, "a journal")
    except RefusedFileError as exc:
        raise JournalError(f"--resume {path}: {exc}") from None
    except OSError as exc:
        raise JournalError(f"--resume {path}: {exc.strerror}") from None
    whole = data.split(b"\n")[:-1]  # what follows the last newline is a torn line: written again
    if not whole:
        raise JournalError(f"--resume {path}: empty (no header line)")
    first = _parse(path, 1, whole[0])
    if first.get("journal") != header["journal"]:
        raise JournalError(f"--resume {path}: not a {header['journal']} journal")
    if not isinstance(first.get("batch"), dict):
        raise JournalError(f"--resume {path}:1: a header without its batch")
    if first["batch"] != header["batch"]:
        theirs, ours = first["batch"], header["batch"]
        differs = sorted(k for k in {*theirs, *ours} if theirs.get(k) != ours.get(k))
        code = f": written by {theirs.get('code', 'older code')}, this is {ours['code']}" if "code" in differs else ""
        raise JournalError(f"--resume {path}: another batch's journal (not this command's {', '.join(differs)}"
                           f"{code})")  # fmt: skip
    done: dict[int, Any] = {}
    for line_no, raw in enumerate(whole[1:], start=2):
        entry = _parse(path, line_no, raw)
        index = entry.get("index")
        if not isinstance(index, int) or not 0 <= index < len(labels) or entry.get("label") != labels[index]:
            raise JournalError(f"--resume {path}:{line_no}: not a task of this batch")
        if not isinstance(entry.get("result"), dict):
            raise JournalError(f"--resume {path}:{line_no}: a task without its result (an object)")
        missing = sorted(keys - set(entry["result"]))
        if missing:
            raise JournalError(f"--resume {path}:{line_no}: a result without its '{missing[0]}'")
        done.setdefault(index, entry["result"])
    return done


def _parse(path: Path, line_no: int, raw: bytes) -> dict[str, Any]:
    try:
        doc = json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise JournalError(f"--resume {path}:{line_no}: not a JSON line ({exc})") from None
    if not isinstance(doc, dict):
        raise JournalError(f"--resume {path}:{line_no}: not a JSON object")
    return doc
