"""The ``wagon-inverse`` command line.

Each subcommand lives in ``validation/commands/<name>.py`` with ``register(subparsers)`` that adds
its parser and sets ``func``. Errors of the toolkit's family end the program with a one-line
message and exit code 2; nothing is half-written, because every file is written atomically.
"""
from __future__ import annotations

import argparse
import importlib
import logging
import sys

from scenarios.errors import WagonInverseError

COMMANDS = ("track", "simulate", "invert", "compare", "reproduce", "check", "dataset",
            "robustness")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wagon-inverse",
        description="Wheel-rail contact forces of a three-piece-bogie freight wagon from "
                    "accelerations: truth model (Exudyn), inverse models, validation. "
                    "Units: SI inside; speeds in km/h (speed_kmh), forces in files in N.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"validation.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"validation.commands.{name}":
                continue
            raise
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        rc = args.func(args)
    except WagonInverseError as exc:
        print(f"wagon-inverse {args.command}: error: {type(exc).__name__}: {exc}",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"wagon-inverse {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(rc or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
