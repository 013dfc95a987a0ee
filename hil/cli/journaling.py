"""A batch verb's journal flags (`faults --out`, `sweep --journal`; both `--resume`): each result appended to a
JSON Lines file as it finishes (`hil.batch.journal`), and a batch that stopped midway gone on with."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from hil.batch.journal import Journal
from hil.bench import signals
from hil.cli import options
from hil.cli.main import PROG, UsageError


def add(p: argparse.ArgumentParser, flag: str, noun: str) -> None:
    """`flag FILE` (the journal written) and `--resume FILE` (one gone on with); `noun`: what a task is."""
    p.add_argument(
        flag, type=Path, metavar="FILE", dest="journal",
        help=f"each {noun}'s result appended to FILE (JSON Lines) as it finishes: a batch stopped midway (a lost "
        "scheduler, a kill) keeps them",
    )  # fmt: skip
    p.add_argument(
        "--resume", type=Path, metavar="FILE",
        help=f"go on with the batch whose {flag} FILE this is: run only the {noun}s it lacks, appending them",
    )  # fmt: skip


def check(args: argparse.Namespace, flag: str) -> None:
    """The journal flags before any work (and before a cluster is reached): not both; a journal to write in a
    directory that takes it."""
    if args.journal is not None and args.resume is not None:
        raise UsageError(f"{PROG}: --resume FILE goes on writing FILE: give it without {flag}")
    if args.journal is not None:
        options.output_file(flag, args.journal)


def open_journal(
    args: argparse.Namespace, kind: str, batch: Mapping[str, Any], labels: Sequence[str], keys: Collection[str]
) -> Journal | None:
    """The journal that the flags name (`check`ed), or None; `keys`: what each result holds. Opened once the
    executor is, so that a cluster that cannot be reached leaves no journal behind."""
    path = args.resume or args.journal
    return None if path is None else Journal(path, kind, batch, labels, resume=args.resume is not None, keys=keys)


@contextmanager
def kept(journal: Journal | None, total: int, noun: str) -> Iterator[Callable[[int, str, Any], None] | None]:
    """Around the batch: yields what records a result (None without a journal); a batch stopped midway (a lost
    scheduler, a task that failed twice, Ctrl-C or SIGTERM) says what the journal kept and how to go on; the
    journal is closed whatever happens."""
    from hil.batch.executor import ClusterError, TaskFailedError

    try:
        yield None if journal is None else journal.add
    except (ClusterError, TaskFailedError) as exc:
        if journal is None:
            raise
        raise type(exc)(f"{exc}; {_how_to_go_on(journal, total, noun)}") from None
    except BaseException as exc:
        if journal is not None and (isinstance(exc, KeyboardInterrupt) or signals.interrupted(exc)
                                    or signals.terminated()):  # a SIGTERM whose exception was lost
            print(f"{PROG}: {_how_to_go_on(journal, total, noun)}", file=sys.stderr)
        raise
    finally:
        if journal is not None:
            journal.close()


def _how_to_go_on(journal: Journal, total: int, noun: str) -> str:
    return f"{len(journal.done)} of {total} {noun}s kept in {journal.path}: --resume {journal.path} runs the rest"
