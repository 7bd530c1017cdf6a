"""The import rule of docs/architecture.md: every import in ``app/`` goes down the layers.

Read from the source with ``ast`` (nothing is imported), so an upward import anywhere,
even inside a function, fails here with the module and the line.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

APP = Path(__file__).resolve().parents[1] / "app"

#: Each layer and the layers it may import (besides itself). ``app`` is the public API.
ALLOWED: dict[str, set[str]] = {
    "engine": set(),
    "views": {"engine"},
    "kinematics": {"engine", "views"},
    "motion": {"engine", "views", "kinematics"},
    "formats": {"engine", "views", "kinematics"},
    "server": {"engine", "views", "kinematics", "motion", "formats"},
    "cli": {"engine", "views", "kinematics", "motion", "formats", "server"},
    "app": {"engine", "views", "kinematics", "motion", "formats"},
}
#: Self-collision (app/collision/) reads its geometry through formats; server and CLI use it.
ALLOWED["collision"] = {"engine", "views", "kinematics", "formats"}
ALLOWED["server"].add("collision")
ALLOWED["cli"].add("collision")


def layer_of(module: str) -> str:
    """``app.engine.pose`` → ``engine``; ``app`` (the package itself) → ``app``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "app"


def module_name(path: Path, root: Path) -> str:
    """``root/engine/pose.py`` → ``app.engine.pose``."""
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def app_imports(path: Path) -> list[tuple[int, str]]:
    """Every ``app...`` module imported by the file at ``path`` (line, module)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "app"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                raise AssertionError(f"{path}:{node.lineno}: relative import; write app.… in full")
            if node.module and node.module.split(".")[0] == "app":
                if node.module == "app":  # `from app import x`: x is a layer or a public name
                    found += [(node.lineno, f"app.{a.name}") for a in node.names]
                else:
                    found.append((node.lineno, node.module))
    return found


def upward_imports(root: Path = APP) -> list[str]:
    """Sentences for every import in ``root`` that breaks the rule."""
    bad = []
    for path in sorted(root.rglob("*.py")):
        here = layer_of(module_name(path, root))
        for line, target in app_imports(path):
            there = layer_of(target)
            if there not in ALLOWED:  # a public name of the package: `from app import TOL`
                there = "app"
            if there != here and there not in ALLOWED[here]:
                bad.append(f"{path.relative_to(root.parent)}:{line}: {here} imports {target}")
    return bad


def test_every_module_is_in_a_layer():
    loose = [p.name for p in APP.glob("*.py") if p.name != "__init__.py"]
    assert loose == [], f"modules outside a layer folder: {loose}"
    assert {p.name for p in APP.iterdir() if p.is_dir() and p.name != "__pycache__"} == set(
        ALLOWED
    ) - {"app"}


def test_imports_only_go_down():
    assert upward_imports() == []


@pytest.mark.parametrize(
    ("layer", "source", "ok"),
    [
        ("engine", "from app.kinematics.chain import Chain\n", False),
        ("engine", "def f():\n    import app.server.main\n", False),
        ("kinematics", "from app import TOL\n", False),
        ("motion", "from app.formats import load_assembly\n", False),
        ("motion", "from app.kinematics.jacobian import kinematics\n", True),
        ("server", "from app.engine.model import Assembly\n", True),
        ("views", "from app.engine import files\n", True),
    ],
)
def test_the_checker_catches_an_upward_import(tmp_path, layer, source, ok):
    root = tmp_path / "app"
    (root / layer).mkdir(parents=True)
    (root / layer / "mod.py").write_text(source)
    assert (upward_imports(root) == []) is ok
