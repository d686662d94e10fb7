"""The ``wagon-inverse`` entry point: the command line of :mod:`validation.cli`, with a Ctrl-C
that arrives while it is still starting (importing numpy, scipy, Exudyn: seconds on a loaded
machine) ending it as one during a command does, with "interrupted" and exit 130 instead of a
traceback."""
from __future__ import annotations

import sys

EXIT_INTERRUPTED = 130


def main(argv: list[str] | None = None) -> int:
    try:
        from validation.cli import main as cli_main

        return cli_main(argv)
    except KeyboardInterrupt:
        print("wagon-inverse: interrupted while starting; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED
