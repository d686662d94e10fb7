"""Synthetic datasets: sweeps of forward runs (measured accelerations + true forces), resumable,
reproducible, on one machine or a Dask cluster.

>>> from validation import datasets
>>> datasets.build("ml_small", "data/ml_small", workers=2)      # doctest: +SKIP
>>> train = datasets.load("data/ml_small", split="train")       # doctest: +SKIP
>>> w = datasets.windows("data/ml_small", split="test", length=64)  # doctest: +SKIP

``build`` writes one Parquet file per run, ``manifest.parquet`` and a ``README.md`` describing
both; ``load`` and ``windows`` read them back with a reproducible split by run.
"""
from .building import BuildSummary, DatasetError, build, preflight, read_log
from .loading import (DEFAULT_FRACTIONS, DEFAULT_INPUTS, DEFAULT_TARGETS, SPLITS, Windows, load,
                      read_manifest, split_of, windows)
from .worker import Job, compute_run

__all__ = ["build", "BuildSummary", "DatasetError", "preflight", "read_log", "load",
           "read_manifest", "split_of", "windows", "Windows", "SPLITS", "DEFAULT_FRACTIONS",
           "DEFAULT_INPUTS", "DEFAULT_TARGETS", "Job", "compute_run"]
