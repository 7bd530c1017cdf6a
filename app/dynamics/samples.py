"""Samples of motion (q, q̇, q̈) read from JSON or .npz, for ``robot-builder dynamics``.

Three forms (docs/dynamics.md, "The command"):

- a list of ``{"q": {NAME: v}, "qd": {...}, "qdd": {...}}`` (NAME a limb or its
  ``joint_name``; a missing q is the limb's value, a missing rate 0);
- arrays ``{"names": [...], "q": [[...]], "qd": [[...]], "qdd": [[...]]}``, each
  (n, len(names)) (qd, qdd optional; joints not named keep their value and rest);
- an ``.npz`` with the same arrays ``names``, ``q``, ``qd``, ``qdd``.

Bad samples (an unknown or mimic name, a wrong shape, a non-finite number) are
refused with a sentence.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.dynamics.tree import Array
from app.engine.errors import ModelError
from app.engine.model import Assembly

#: Most samples one command reads.
MAX_SAMPLES = 10_000_000
_RATES = ("q", "qd", "qdd")


@dataclass(frozen=True)
class Samples:
    """q, q̇, q̈ (n, J) in the assembly's joint-vector order (``names``)."""

    names: tuple[str, ...]
    q: Array
    qd: Array
    qdd: Array


def _column(assembly: Assembly, name: object, where: str) -> int:
    if not isinstance(name, str):
        raise ModelError(f"{where}: a joint name must be a string, not {name!r}")
    limb = assembly.limb(assembly.limb_name(name))
    if limb.mimic is not None and limb.moves:
        raise ModelError(f"{where}: limb '{limb.name}' follows limb '{limb.mimic.limb}' "
                         "(mimic); give its leader's value instead")
    if not limb.movable:
        raise ModelError(f"{where}: limb '{limb.name}' has no joint that moves")
    return assembly.joint_names.index(limb.name)


def _finite(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ModelError(f"{where} must be a number, not {value!r}")
    x = float(value)
    if not np.isfinite(x):
        raise ModelError(f"{where} is not a finite number")
    return x


def from_list(assembly: Assembly, items: Sequence[object]) -> Samples:
    """The list form: one object per sample."""
    n, J = len(items), len(assembly.joint_names)
    _count(n)
    out = {k: np.zeros((n, J)) for k in _RATES}
    out["q"][:] = assembly.joint_values()
    for s, item in enumerate(items):
        where = f"sample {s}"
        if not isinstance(item, Mapping):
            raise ModelError(f'{where} must be an object {{"q": {{NAME: value}}, "qd": ..., '
                             '"qdd": ...}')
        unknown = sorted(set(item) - set(_RATES))
        if unknown:
            raise ModelError(f"{where}: unknown field '{unknown[0]}' (use q, qd and qdd)")
        for key in _RATES:
            values = item.get(key, {})
            if not isinstance(values, Mapping):
                raise ModelError(f"{where}: {key} must map joint names to numbers")
            for name, value in values.items():
                col = _column(assembly, name, f"{where} {key}")
                out[key][s, col] = _finite(value, f"{where} {key} '{name}'")
    return Samples(assembly.joint_names, out["q"], out["qd"], out["qdd"])


def from_arrays(assembly: Assembly, data: Mapping[str, object]) -> Samples:
    """The arrays form (a JSON object or an .npz's arrays)."""
    unknown = sorted(set(data) - {"names", *_RATES})
    if unknown:
        raise ModelError(f"unknown field '{unknown[0]}' (use names, q, qd and qdd)")
    if "names" not in data or "q" not in data:
        raise ModelError("the samples need 'names' and 'q' (and may give 'qd' and 'qdd')")
    raw_names = np.asarray(data["names"]).reshape(-1).tolist()
    cols = [_column(assembly, name, "names") for name in raw_names]
    if len(set(cols)) != len(cols):
        raise ModelError("names lists a joint twice")
    arrays = {}
    for key in _RATES:
        if key not in data:
            continue
        try:
            a = np.asarray(data[key], dtype=np.float64)
        except (TypeError, ValueError):
            raise ModelError(f"{key} must be a list of rows of numbers") from None
        if a.ndim != 2 or a.shape[1] != len(cols):
            raise ModelError(f"{key} must have shape (samples, {len(cols)}) to match names, "
                             f"not {a.shape}")
        if not np.all(np.isfinite(a)):
            row, col = np.argwhere(~np.isfinite(a))[0]
            raise ModelError(f"{key} row {row} '{raw_names[col]}' is not a finite number")
        arrays[key] = a
    n = len(arrays["q"])
    _count(n)
    out = {k: np.zeros((n, len(assembly.joint_names))) for k in _RATES}
    out["q"][:] = assembly.joint_values()
    for key, a in arrays.items():
        if len(a) != n:
            raise ModelError(f"{key} has {len(a)} samples and q has {n}")
        out[key][:, cols] = a
    return Samples(assembly.joint_names, out["q"], out["qd"], out["qdd"])


def _count(n: int) -> None:
    if n > MAX_SAMPLES:
        raise ModelError(f"{n} samples is over the limit of {MAX_SAMPLES}")


def from_json(assembly: Assembly, data: object) -> Samples:
    """Either JSON form."""
    if isinstance(data, list):
        return from_list(assembly, data)
    if isinstance(data, Mapping):
        return from_arrays(assembly, data)
    raise ModelError('the samples must be a list of {"q": ..., "qd": ..., "qdd": ...} or an '
                     'object {"names": [...], "q": [[...]], ...}')


def from_npz(assembly: Assembly, path: Path | str) -> Samples:
    """The .npz form (arrays names, q, qd, qdd; no pickled objects are read)."""
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except FileNotFoundError:
        raise ModelError(f"no such file '{path}'") from None
    except (OSError, ValueError) as e:
        raise ModelError(f"'{path}' is not a readable .npz of arrays ({e})") from None
    return from_arrays(assembly, data)
