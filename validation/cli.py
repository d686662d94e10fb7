"""The ``wagon-inverse`` command line.

Each subcommand lives in ``validation/commands/<name>.py`` with ``register(subparsers)`` that adds
its parser and sets ``func``. Every failure a user can cause ends the program with one line
naming the field or path, and a non-zero exit: 2 for a bad input or an unusable output (an error
of the toolkit's family, or of the file system such as a read-only folder or a full disk), 130
for an interrupt (Ctrl-C, SIGTERM). Nothing is half-written, because every file is written
atomically. Anything else is a bug: one line saying so and where to report it, with the
traceback under ``--debug`` or ``WAGON_INVERSE_DEBUG=1``.
"""
from __future__ import annotations

import argparse
import importlib
import logging
import math
import os
import re
import sys
import traceback
from pathlib import Path

from scenarios.errors import ScenarioError, WagonInverseError
from validation import interrupts
from validation.launcher import EXIT_INTERRUPTED
from validation.outputs import describe_os_error

COMMANDS = ("track", "simulate", "invert", "compare", "reproduce", "check", "dataset",
            "study", "robustness", "calibrate")

EXIT_ERROR = 2
EXIT_INTERNAL = 3


NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|nan)$", re.I)
"""A negative number in any notation Python's ``float`` reads (``-1e5``, ``-2.5E-3``, ``-inf``).
argparse reads ``-100`` and ``-0.5`` as an option's value but took ``-1e5`` for an option of
its own ("--c-eq: expected one argument"); no option of this command line looks like one."""


class Parser(argparse.ArgumentParser):
    """argparse's parser (and every subcommand's: argparse makes them of the same class), with
    :data:`NEGATIVE_NUMBER` as what it reads as a negative number."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER


GLOBAL_FLAGS = (
    (("-v", "--verbose"), dict(action="store_true", help="log progress details")),
    (("--debug",), dict(action="store_true",
                        help="show the traceback of an internal error (also "
                             "WAGON_INVERSE_DEBUG=1)")),
)
"""The flags of the command line as a whole, taken before the subcommand or after it
(``wagon-inverse invert run.parquet --out p.parquet --debug``: "unrecognized arguments"
before)."""


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="wagon-inverse",
        description="Wheel-rail contact forces of a three-piece-bogie freight wagon from "
                    "accelerations: truth model (Exudyn), inverse models, validation. "
                    "Units: SI inside; speeds in km/h (speed_kmh), forces in files in N. "
                    "Channel names and the run-file format: scenarios/channels.md in the "
                    "installed package.")
    for flags, kwargs in GLOBAL_FLAGS:
        parser.add_argument(*flags, **kwargs)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"validation.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"validation.commands.{name}":
                continue
            raise
        mod.register(sub)
    for command in sub.choices.values():
        # after the subcommand too; unset there unless given, so that one given before it stays
        group = command.add_argument_group("options of every command")
        for flags, kwargs in GLOBAL_FLAGS:
            group.add_argument(*flags, **{**kwargs, "default": argparse.SUPPRESS})
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_ERROR
    prefix = f"wagon-inverse {args.command}"
    # SIGTERM (a batch system's stop, ``timeout``, ``kill``) stops every command as Ctrl-C
    # does: its cleanup runs (a chunked invert's temporary output file was left behind)
    with interrupts.watch(), interrupts.sigterm_stops():
        try:
            check_arguments(args)
            return int(args.func(args) or 0)
        except KeyboardInterrupt:
            return _interrupted(prefix)
        except WagonInverseError as exc:
            if interrupts.requested():   # a solver's report of the Ctrl-C
                return _interrupted(prefix)
            print(f"{prefix}: error: {type(exc).__name__}: {exc}", file=sys.stderr)
            return EXIT_ERROR
        except OSError as exc:
            if interrupts.requested():
                return _interrupted(prefix)
            print(f"{prefix}: error: {describe_os_error(exc)}", file=sys.stderr)
            return EXIT_ERROR
        except Exception as exc:  # noqa: BLE001 - a bug: say so, do not hide it
            if interrupts.requested():
                return _interrupted(prefix)
            if args.debug or os.environ.get("WAGON_INVERSE_DEBUG"):
                traceback.print_exc()
            where = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            print(f"{prefix}: internal error: {type(exc).__name__}"
                  f"{': ' + where if where else ''} (a bug in wagon-inverse: please report it "
                  "with the command line; rerun with --debug for the traceback)",
                  file=sys.stderr)
            return EXIT_INTERNAL


def check_arguments(args: argparse.Namespace) -> None:
    """What holds for every subcommand's options, checked before any work: a number is finite
    (no ``inf`` or ``nan`` means anything here), a count of workers is at least 1, and a path
    given as ``~/...`` (quoted, so the shell left it) means the home folder, as in the shell."""
    for key, value in vars(args).items():
        flag = "--" + key.removeprefix("opt_").replace("_", "-")   # invert's method options
        if isinstance(value, float) and not math.isfinite(value):
            raise ScenarioError(f"{flag} = {value}: must be a finite number")
        if key == "workers" and isinstance(value, int) and value < 1:
            raise ScenarioError(f"{flag} = {value}: must be >= 1")
        if isinstance(value, Path) and str(value).startswith("~"):
            try:
                setattr(args, key, value.expanduser())
            except RuntimeError:
                raise ScenarioError(f"{flag} {value}: no such user's home folder") from None


def _interrupted(prefix: str) -> int:
    print(f"{prefix}: interrupted", file=sys.stderr)
    return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
