"""The folders tell what depends on what: each sub-package imports only from the layers below it."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "bt_learner_ros"

# sub-package -> the sub-packages it may import from (besides itself); see bt_learner_ros/__init__.py
ALLOWED: dict[str, set[str]] = {
    "errors": set(),
    "data": {"errors"},
    "bt": {"errors", "data"},
    "learning": {"errors", "data", "bt"},
    "perception": {"errors", "data"},
    "simulation": {"errors", "data", "bt"},
    "evaluation": {"errors", "data", "bt", "learning", "perception", "simulation"},
    "commands": {"errors", "data", "bt", "learning", "perception", "simulation", "evaluation"},
    "cli": {"errors", "commands"},
    "nodes": {"errors", "data", "bt", "learning", "perception", "simulation", "evaluation"},
    "demo": {"errors", "data", "bt", "learning", "simulation", "evaluation", "nodes"},
}


def _layer(path: Path) -> str:
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    return parts[0]


def _imported_layers(path: Path) -> set[str]:
    """The bt_learner_ros sub-packages a module imports, at the top or inside functions."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] if node.module != "bt_learner_ros" else [f"bt_learner_ros.{a.name}"
                                                                          for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] == "bt_learner_ros" and len(parts) > 1:
                found.add(parts[1])
    return found


def test_every_module_imports_only_from_its_own_and_lower_layers() -> None:
    modules = [p for p in PACKAGE.rglob("*.py") if p.name != "__init__.py" or p.parent != PACKAGE]
    assert len(modules) > 40
    wrong = []
    for path in modules:
        layer = _layer(path)
        assert layer in ALLOWED, f"{path.relative_to(PACKAGE)}: sub-package {layer!r} has no place in ALLOWED"
        for imported in _imported_layers(path) - {layer} - ALLOWED[layer]:
            wrong.append(f"{path.relative_to(PACKAGE)} imports bt_learner_ros.{imported}")
    assert not wrong, "\n".join(wrong)


def test_the_check_sees_lazy_imports_too(tmp_path: Path) -> None:
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from bt_learner_ros.nodes.params import declare\n"
                      "import bt_learner_ros.learning.config\nfrom bt_learner_ros import errors\n")
    assert _imported_layers(module) == {"nodes", "learning", "errors"}
