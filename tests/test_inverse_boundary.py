"""The package boundaries: no module of inverse/ may import forward/ (no inverse crime);
scenarios/ imports none of the others; forward/ and inverse/ never import validation/."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
INVERSE = ROOT / "inverse"

BANNED = {
    "inverse": ("forward", "validation"),
    "forward": ("inverse", "validation"),
    "scenarios": ("forward", "inverse", "validation"),
}
"""package -> the packages it may not import (validation, the one place they meet, may import
all)."""


def forward_imports(source: str, module_parts: tuple[str, ...]) -> list[str]:
    """Names of the imports in ``source`` that reach the ``forward`` package."""
    return imports_of(source, module_parts, ("forward",))


def imports_of(source: str, module_parts: tuple[str, ...], banned) -> list[str]:
    """Names of the imports in ``source`` that reach one of the ``banned`` packages (absolute,
    or relative imports that climb out of the module's package into one)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.split(".")[0] in banned]
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                base = node.module or ""
            else:
                # resolve a relative import against the module's package (inverse/...)
                package = list(module_parts[:-1])
                package = package[:len(package) - (node.level - 1)]
                base = ".".join(package + ([node.module] if node.module else []))
            targets = [base] + [f"{base}.{a.name}" if base else a.name for a in node.names]
            found += [t for t in targets if t.split(".")[0] in banned][:1]
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(
                node.func, "id", "")) in ("import_module", "__import__"):
            if node.args and isinstance(node.args[0], ast.Constant) and \
                    str(node.args[0].value).split(".")[0] in banned:
                found.append(str(node.args[0].value))
    return found


def test_inverse_has_modules():
    assert len(list(INVERSE.rglob("*.py"))) >= 5


@pytest.mark.parametrize("path", sorted(INVERSE.rglob("*.py")), ids=lambda p: p.name)
def test_inverse_module_never_imports_forward(path):
    rel = path.relative_to(INVERSE.parent).with_suffix("")
    assert forward_imports(path.read_text(), rel.parts) == []


@pytest.mark.parametrize("source", [
    "import forward",
    "import forward.model as m",
    "from forward import simulate",
    "from forward.exudyn_model import build",
    "from .. import forward",
    "from ..forward import simulate",
    "import importlib\nimportlib.import_module('forward')",
    "def f():\n    from forward import simulate\n",
])
def test_the_checker_catches_forward_imports(source):
    assert forward_imports(source, ("inverse", "api"))


@pytest.mark.parametrize("source", [
    "import numpy", "from scenarios.signals import Signals", "from . import bogie",
    "from .integration import zhai_step", "from ..scenarios import wagon",
])
def test_the_checker_allows_other_imports(source):
    assert forward_imports(source, ("inverse", "api")) == []


@pytest.mark.parametrize("path", sorted(p for pkg in BANNED for p in (ROOT / pkg).rglob("*.py")),
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_package_imports_only_what_it_may(path):
    rel = path.relative_to(ROOT).with_suffix("")
    assert imports_of(path.read_text(), rel.parts, BANNED[rel.parts[0]]) == []


@pytest.mark.parametrize("package, source", [
    ("scenarios", "from validation import metrics"), ("scenarios", "import inverse"),
    ("scenarios", "from ..forward import simulate"), ("forward", "import validation.cli"),
    ("inverse", "from validation.pipeline import run_job"),
])
def test_the_checker_catches_every_banned_direction(package, source):
    assert imports_of(source, (package, "x"), BANNED[package])
