"""What the frozen parameter sets (:class:`scenarios.wagon.WagonParameters`,
``forward.detail.ModelDetail``) share: a checked ``replace`` and a plain ``to_dict``."""
from __future__ import annotations

import dataclasses
from typing import Any

from .errors import ScenarioError


class ParameterSet:
    """Mixin for a frozen dataclass of parameters; ``PREFIX`` names it in errors."""

    PREFIX = "parameters"

    def replace(self, **changes: Any):
        """A copy with some fields changed (validated again); an unknown name is an error."""
        names = {f.name for f in dataclasses.fields(self)}
        for k in changes:
            if k not in names:
                raise ScenarioError(f"{self.PREFIX}.{k}: unknown parameter; known: "
                                    f"{sorted(names)}")
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The fields as plain values (tuples as lists, nested dataclasses as dicts)."""
        return {k: list(v) if isinstance(v, tuple) else v
                for k, v in dataclasses.asdict(self).items()}
