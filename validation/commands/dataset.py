"""``wagon-inverse dataset``: a sweep of forward runs as a dataset folder (resumable)."""
from __future__ import annotations

from pathlib import Path

from scenarios.errors import ScenarioError
from validation import interrupts, outputs


def register(sub) -> None:
    p = sub.add_parser(
        "dataset", help="compute a sweep of runs as a dataset for training/testing estimators",
        description="Run every point of a sweep through the truth model and the sensor model and "
                    "write one Parquet file per run (measured accelerations, true forces), "
                    "manifest.parquet and README.md into --out. Before starting it prints the "
                    "number of runs and estimates of time and disk, and refuses a sweep above "
                    "2000 runs or 24 h unless --yes, and one above the free disk space even then. "
                    "Run the same command "
                    "again to resume: only missing or damaged runs are computed (an interrupted "
                    "run is computed again, it is not a failure). Exit code 0 when every run is "
                    "done, 1 when some failed (they are listed in the manifest), 2 on a bad "
                    "sweep file or folder (nothing is computed), 130 when interrupted.")
    p.add_argument("sweep", metavar="SWEEP", help="sweep TOML file, or a shipped name (ml_small)")
    p.add_argument("--out", required=True, type=outputs.path_arg,
                   help="dataset folder: new, empty, or one this command wrote (resumed)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: one per core)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                   help="run on this Dask distributed scheduler (e.g. started with "
                        "`dask scheduler` and `dask worker tcp://HOST:8786 --nthreads 1` on each "
                        "machine); the workers need this toolkit installed and must see --out "
                        "under the same path; needs the dask extra: "
                        "pip install 'wagon-inverse[dask]'")
    p.add_argument("--retry-failed", action="store_true",
                   help="compute runs that failed in an earlier build again")
    p.add_argument("--keep-clean", action="store_true",
                   help="also keep the truth model's clean signals (runs/<id>.clean.parquet)")
    p.add_argument("--simulate", metavar="MODULE:FUNCTION", default="forward:simulate",
                   help="truth model: a function run -> Signals (default forward:simulate)")
    p.add_argument("--yes", action="store_true",
                   help="start a sweep above the size limits on runs and time (never one above "
                        "the free disk space)")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None,
                     help="always show the progress bar")
    bar.add_argument("--no-progress", dest="progress", action="store_false",
                     help="never show the progress bar (default: only on a terminal)")
    p.set_defaults(func=run)


def run(args) -> int:
    from validation import datasets

    name = f"dataset {Path(str(args.sweep)).stem}"
    _check_simulate(args.simulate)
    try:
        with interrupts.sigterm_stops():   # workers ended, manifest current
            summary = datasets.build(args.sweep, args.out, workers=args.workers,
                                     scheduler=args.scheduler, simulate=args.simulate,
                                     retry_failed=args.retry_failed, keep_clean=args.keep_clean,
                                     progress=args.progress, yes=args.yes,
                                     announce=lambda line: print(line, flush=True))
    except KeyboardInterrupt as exc:
        if getattr(exc, "summary", None) is not None:
            print(exc.summary.line(name), flush=True)
        raise
    print(summary.line(name))
    return 1 if summary.failed or summary.failed_earlier else 0


def _check_simulate(spec: str) -> None:
    """The truth model of ``--simulate`` must be importable here, before the folder exists:
    else every run would be recorded as failed for a typing error."""
    from validation.datasets.worker import DEFAULT_SIMULATE, resolve_simulate

    if spec == DEFAULT_SIMULATE:
        return
    module = spec.partition(":")[0]
    try:
        func = resolve_simulate(spec)
    except ValueError:
        raise ScenarioError(f"--simulate {spec!r}: give MODULE:FUNCTION") from None
    except ModuleNotFoundError as exc:
        raise ScenarioError(f"--simulate {spec}: no module named {exc.name!r} "
                            "(give MODULE:FUNCTION of an importable module)") from None
    except AttributeError:
        raise ScenarioError(f"--simulate {spec}: module {module!r} has no such "
                            "function") from None
    if not callable(func):
        raise ScenarioError(f"--simulate {spec}: not a function")
