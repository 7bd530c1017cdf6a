"""The parts-and-hinges core (book 9.5, transforms of 9.2): the bottom layer.

Model (shapes, limbs, assemblies), posing, rotations and transforms, files,
edits, tolerances and errors, and a limb's drive (its motor and gearbox, book
9.1, which the file stores). It imports no other layer of ``app``; see
docs/architecture.md.
"""
