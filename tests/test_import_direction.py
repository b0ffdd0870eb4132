"""Imports flow one way (docs/CONTRACTS.md): tracking and simulate know nothing of restitution,
simulate nothing of tracking, and restitution's stage folders import only downward.

Every ``import`` in the source is read with :mod:`ast`, those inside functions (the lazily
loaded ones) included, so a violation cannot hide behind a deferred import.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("tracking", "simulate", "restitution")

#: restitution's layers, bottom first: a module may import its own layer and those below it.
#: ``restitution/__init__.py`` (the public names, loaded lazily) stands above them all.
LAYERS = (
    ("errors", "outputs", "tables"),
    ("drop",),
    ("batch",),
    ("condition",),
    ("report",),
    ("commands", "cli"),
)


def _modules(package: str) -> list[Path]:
    return sorted(p for p in (ROOT / package).rglob("*.py") if "__pycache__" not in p.parts)


def _dotted(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imported(path: Path, root: Path = ROOT) -> set[str]:
    """Dotted names of the project's modules (or names in them) that ``path`` (in the source
    tree ``root``) imports."""
    names: set[str] = set()
    dotted = _dotted(path, root)
    package = dotted if path.name == "__init__.py" else dotted.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            names.update(f"{base}.{alias.name}" for alias in node.names)
    return {n for n in names if n.split(".")[0] in PACKAGES}


def _layer(dotted: str) -> int | None:
    parts = dotted.split(".")
    if parts[0] != "restitution" or len(parts) < 2:
        return None
    for level, names in enumerate(LAYERS):
        if parts[1] in names:
            return level
    return None


@pytest.mark.parametrize("package, forbidden", [
    ("tracking", ("restitution",)),
    ("simulate", ("restitution", "tracking")),
])
def test_the_lower_packages_import_nothing_above_them(package: str, forbidden: tuple[str, ...]) -> None:
    bad = [f"{path.relative_to(ROOT)} imports {name}"
           for path in _modules(package) for name in sorted(_imported(path))
           if name.split(".")[0] in forbidden]
    assert not bad, "\n".join(bad)


def test_every_restitution_module_has_a_layer() -> None:
    # A new folder or top-level module must be placed in LAYERS, or the rule below is blind to it.
    unplaced = [str(p.relative_to(ROOT)) for p in _modules("restitution")
                if p != ROOT / "restitution" / "__init__.py" and _layer(_dotted(p)) is None]
    assert not unplaced, unplaced


def test_restitution_imports_only_downward() -> None:
    bad = []
    for path in _modules("restitution"):
        own = _layer(_dotted(path))
        if own is None:  # the package's __init__: the public names of every layer
            continue
        for name in sorted(_imported(path)):
            level = _layer(name)
            if level is not None and level > own:
                bad.append(f"{path.relative_to(ROOT)} (layer {LAYERS[own]}) imports {name} (layer {LAYERS[level]})")
    assert not bad, "\n".join(bad)


def test_the_checker_sees_an_upward_import(tmp_path: Path) -> None:
    # The parser finds imports inside functions and relative ones.
    module = tmp_path / "restitution" / "drop" / "probe.py"
    module.parent.mkdir(parents=True)
    module.write_text("def f():\n    from ..condition import stats\n    import restitution.report.page\n")
    found = _imported(module, tmp_path)
    assert found == {"restitution.condition.stats", "restitution.report.page"}
    assert {_layer(n) for n in found} == {3, 4}
