"""CSV tables whose header says each column's unit: ``NAME [UNIT]``.

Every CSV file the product writes (a planned motion, app.motion.plan; a reach
sweep's table, app.kinematics.reach_compare) names its columns this way, in SI
units (docs/conventions.md "Units and axes"); a column without a unit (a count,
a ratio, a joint's name) is its bare name. docs/format.md "CSV files" describes
the header for readers.
"""

from __future__ import annotations

from app.engine.model import Assembly


def joint_units(assembly: Assembly) -> tuple[str, ...]:
    """Each joint's value unit, in ``assembly.joint_names`` order: "m" for a
    prismatic joint, "rad" for a revolute one."""
    kinds = {lb.name: lb.joint for lb in assembly.limbs}
    return tuple("m" if kinds[n] == "prismatic" else "rad" for n in assembly.joint_names)


def csv_column(name: str, unit: str | None) -> str:
    """A column's header: ``NAME [UNIT]``, or ``NAME`` for a value without a unit."""
    return name if unit is None else f"{name} [{unit}]"


def csv_name_unit(header: str) -> tuple[str, str | None]:
    """(name, unit or None) of a :func:`csv_column` header. The unit is the last
    bracketed word after a space, so a name may hold spaces or brackets of its own."""
    if header.endswith("]") and " [" in header:
        name, unit = header[:-1].rsplit(" [", 1)
        return name, unit
    return header, None
