"""The public API: thin and lazy (app.engine.lazy), the same names for type checkers and
at run time, and ``solve`` kept as a warning alias of ``pose`` for one release."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ["app", "app.engine", "app.views", "app.kinematics", "app.motion", "app.formats",
            "app.server"]
#: Heavy libraries the model must not pull in.
HEAVY = ("trimesh", "fastapi", "numba", "viser")


def loaded_after(statement: str) -> set[str]:
    """The top-level modules a fresh interpreter holds after ``statement``."""
    code = f"import sys\n{statement}\nprint(' '.join({{m.split('.')[0] for m in sys.modules}}))"
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                         text=True, check=True, env={"PYTHONPATH": str(REPO), "PATH": ""})
    return set(out.stdout.split())


def test_the_model_loads_no_heavy_library():
    loaded = loaded_after("import app.engine.model")
    assert "app" in loaded
    assert not loaded & set(HEAVY), f"import app.engine.model loaded {loaded & set(HEAVY)}"


def test_a_public_name_loads_its_module_when_first_used():
    assert "trimesh" not in loaded_after("import app.formats")
    assert "trimesh" in loaded_after("from app.formats import export_assembly")


def typed_names(package: str) -> set[str]:
    """The names the package's ``if TYPE_CHECKING:`` block imports (what mypy sees)."""
    path = REPO / Path(*package.split(".")) / "__init__.py"
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            for item in node.body:
                assert isinstance(item, ast.ImportFrom), f"{path}: only imports there"
                names |= {a.asname or a.name for a in item.names}
    return names


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_resolves_and_is_typed(package):
    module = importlib.import_module(package)
    assert len(set(module.__all__)) == len(module.__all__)
    assert set(module.__all__) == typed_names(package)
    for name in module.__all__:
        value = getattr(module, name)
        assert getattr(value, "__name__", name) == name, f"{package}.{name} is {value!r}"
    assert set(module.__all__) <= set(dir(module))
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        module.nothing_here  # noqa: B018


def test_solve_is_the_old_name_of_pose_and_warns():
    import app
    from app.engine.pose import pose, solve

    assert app.pose is pose
    puma = app.load_assembly(REPO / "robots" / "puma.json")
    q = np.full(len(puma.joint_names), 0.3)
    with pytest.warns(DeprecationWarning, match="solve is now pose"):
        old = solve(puma, q)
    np.testing.assert_array_equal(old.transforms, pose(puma, q).transforms)
