"""The CI gate: limits on numbers of ``metrics.json``, held in ``validation/thresholds.toml``.

A limit names a dotted path into the metrics (``*`` matches every key at that level; a key
that holds a dot is written in double quotes: ``rows."noise 0.1 m/s²".case1_wr``), and a
bound: ``abs_max`` (|value| <= bound), ``max`` or ``min``. ``speeds_kmh = [lo, hi]`` keeps only
the keys of a ``*`` that are speeds within the range. A path that matches nothing is a
violation too: a metric that disappears must not pass silently.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scenarios.errors import ScenarioError, WagonInverseError
from scenarios.tomlio import read_toml

DEFAULT_THRESHOLDS = Path(__file__).with_name("thresholds.toml")
_BOUNDS = ("abs_max", "max", "min")


class GateError(WagonInverseError, ValueError):
    """A metrics or thresholds file is unusable."""


@dataclass(frozen=True)
class Limit:
    metric: str
    bound: str
    value: float
    why: str = ""
    speeds_kmh: tuple[float, float] | None = None

    def holds(self, x: float) -> bool:
        if not isinstance(x, (int, float)) or math.isnan(x):
            return False
        if self.bound == "abs_max":
            return abs(x) <= self.value
        if self.bound == "max":
            return x <= self.value
        return x >= self.value

    def describe(self) -> str:
        op = {"abs_max": "|x| <=", "max": "x <=", "min": "x >="}[self.bound]
        return f"{op} {self.value:g}"


def load_thresholds(path: str | Path = DEFAULT_THRESHOLDS) -> list[Limit]:
    data = read_toml(path)
    unknown = set(data) - {"limit"}
    if unknown:
        raise ScenarioError(f"{path}: {sorted(unknown)[0]}: unknown key (use [[limit]] tables)")
    limits = []
    for i, item in enumerate(data.get("limit", [])):
        where = f"{path}: limit[{i}]"
        extra = set(item) - {"metric", "why", "speeds_kmh", *_BOUNDS}
        if extra:
            raise ScenarioError(f"{where}.{sorted(extra)[0]}: unknown key")
        if not isinstance(item.get("metric"), str):
            raise ScenarioError(f"{where}.metric: missing (a dotted path into metrics.json)")
        split_path(item["metric"], f"{where}.metric")
        bounds = [b for b in _BOUNDS if b in item]
        if len(bounds) != 1:
            raise ScenarioError(f"{where}: give exactly one of {_BOUNDS}")
        value = item[bounds[0]]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{where}.{bounds[0]} = {value!r}: must be a number")
        if not math.isfinite(value) or (bounds[0] == "abs_max" and value < 0):
            raise ScenarioError(f"{where}.{bounds[0]} = {value!r}: must be a finite number"
                                + (" >= 0 (|x| is never below 0: the limit could never hold)"
                                   if bounds[0] == "abs_max" else ""))
        sp = item.get("speeds_kmh")
        if sp is not None and (len(sp) != 2 or sp[0] > sp[1]):
            raise ScenarioError(f"{where}.speeds_kmh = {sp!r}: must be [low, high]")
        limits.append(Limit(item["metric"], bounds[0], float(value), item.get("why", ""),
                            tuple(sp) if sp else None))
    if not limits:
        raise ScenarioError(f"{path}: no [[limit]] defined")
    return limits


def split_path(metric: str, where: str = "metric") -> list[str]:
    """The keys of a dotted path, a double-quoted key taken whole (its dots are its own)."""
    parts, i, n = [], 0, len(metric)
    while True:
        if metric.startswith('"', i):
            end = metric.find('"', i + 1)
            if end < 0:
                raise ScenarioError(f"{where} = {metric!r}: a quoted key is not closed")
            parts.append(metric[i + 1:end])
            i = end + 1
            if i < n and metric[i] != ".":
                raise ScenarioError(f"{where} = {metric!r}: a quoted key must be followed by "
                                    "a dot or end the path")
        else:
            end = metric.find(".", i)
            end = n if end < 0 else end
            part = metric[i:end]
            if '"' in part:
                raise ScenarioError(f"{where} = {metric!r}: a quote inside a key (quote the "
                                    "whole key)")
            parts.append(part)
            i = end
        if i >= n:
            break
        i += 1                                       # the dot
    if any(p == "" for p in parts):
        raise ScenarioError(f"{where} = {metric!r}: an empty key")
    return parts


def _resolve(node: Any, parts: list[str], prefix: str, speeds) -> list[tuple[str, Any]]:
    if not parts:
        return [(prefix, node)]
    head, rest = parts[0], parts[1:]
    if not isinstance(node, dict):
        return []
    if head == "*":
        out = []
        for k, v in node.items():
            if speeds is not None:
                try:
                    if not speeds[0] <= float(k) <= speeds[1]:
                        continue
                except ValueError:
                    continue
            out += _resolve(v, rest, f"{prefix}.{k}" if prefix else k, speeds)
        return out
    if head not in node:
        return []
    return _resolve(node[head], rest, f"{prefix}.{head}" if prefix else head, speeds)


def check_applies(metrics: dict, limits: list[Limit], metrics_path, thresholds_path) -> None:
    """Refuse a thresholds file none of whose limits' metrics is in the metrics file: the
    thresholds of another kind of metrics (robustness against a reproduction's metrics.json),
    not limits crossed. A limit missing beside found ones stays a violation (:func:`check`)."""
    if limits and not any(_resolve(metrics, split_path(lim.metric), "", lim.speeds_kmh)
                          for lim in limits):
        raise GateError(f"{metrics_path}: no limit's metric of --thresholds {thresholds_path} "
                        f"is in the file (none of {len(limits)}, e.g. {limits[0].metric}): "
                        "the wrong thresholds file for this metrics file?")


def check(metrics: dict, limits: list[Limit]) -> list[str]:
    """Every violated limit, as a line naming the metric, its value and the bound."""
    bad = []
    for lim in limits:
        hits = _resolve(metrics, split_path(lim.metric), "", lim.speeds_kmh)
        if not hits:
            bad.append(f"{lim.metric}: missing from the metrics ({lim.describe()} required)")
            continue
        for name, x in hits:
            if not lim.holds(x):
                shown = f"{x:.4g}" if isinstance(x, (int, float)) else repr(x)
                bad.append(f"{name} = {shown}: violates {lim.describe()}"
                           + (f" ({lim.why})" if lim.why else ""))
    return bad


def read_metrics(path: str | Path) -> dict:
    path = Path(path)
    if not path.is_file():
        what = "is a folder, not a metrics file" if path.is_dir() else "no such file"
        raise GateError(f"{path}: {what}")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise GateError(f"{path}: not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise GateError(f"{path}: not a metrics file (a JSON object is expected)")
    if data.get("kind") == "compare" or ("channels" in data and "cases" not in data):
        raise GateError(f"{path}: is the output of 'compare --json' (one pair of files); check "
                        "reads the metrics.json that 'reproduce' writes")
    return data
