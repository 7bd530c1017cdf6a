"""Public names of a package, imported when first used (PEP 562).

A package's ``__init__`` lists its public names in ``__all__``, maps each
module to the names it defines and hands the map to :func:`exports`, which gives back the package's
``__getattr__`` and ``__dir__``: ``import app.engine.model`` then loads the
engine alone, and ``from app import load_assembly`` loads the formats only
then (docs/architecture.md, "The public API"). The same names are imported
under ``TYPE_CHECKING`` in the ``__init__``, for type checkers.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Iterable, Mapping


def exports(
    package: str, modules: Mapping[str, Iterable[str]]
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package``, whose public names are those of
    ``modules`` (module -> the names it defines); a name is imported on first use, then
    kept on the package."""
    names = {name: module for module, defined in modules.items() for name in defined}

    def __getattr__(name: str) -> object:
        module = names.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted({*vars(sys.modules[package]), *names})

    return __getattr__, __dir__
