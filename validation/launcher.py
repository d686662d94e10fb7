"""The ``wagon-inverse`` entry point: the command line of :mod:`validation.cli`, with a Ctrl-C
that arrives while it is still starting (importing numpy, scipy, Exudyn: seconds on a loaded
machine) ending it as one during a command does, with "interrupted" and exit 130 instead of a
traceback."""
from __future__ import annotations

import os
import sys

from validation import interrupts

EXIT_INTERRUPTED = 130


def main(argv: list[str] | None = None) -> int:
    with interrupts.watch():        # the command's own guard runs inside it and records too
        try:
            from validation.cli import main as cli_main

            code = cli_main(argv)
        except KeyboardInterrupt:
            code = _interrupted()
        except Exception:
            # a compiled module whose initialisation the interrupt broke raises its own
            # error instead (scipy: "ImportError: initialization failed")
            if not interrupts.requested():
                raise
            code = _interrupted()
    if code == EXIT_INTERRUPTED and argv is None:
        # CPython ends with SIGINT (exit -2), whatever the program returns, once a
        # KeyboardInterrupt has left code it ran through its C API (some modules' imports do);
        # the interrupt is handled here, so leave with the documented 130
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


def _interrupted() -> int:
    print("wagon-inverse: interrupted while starting; nothing was written", file=sys.stderr)
    return EXIT_INTERRUPTED
