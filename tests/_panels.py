"""A small panel pattern for the panel-format tests (Rhino .3dm, glTF)."""

from __future__ import annotations

import numpy as np

import polypat
from polypat import lattice
from polypat.patterns import generate


def panel_pattern(mpu: float | None = 0.001, offset=(0.0, 0.0, 0.0)):
    """A (3,4,6,4) pattern with 1000-unit edges moved by ``offset``, its vertices up to 10 units off
    the plane (planarity varies around the renderer's 1e-2 mean-edge scale), with the panel IDs and
    types that ``polypat panels`` gives it, in ``mpu`` metres per unit (None: no units)."""
    p = generate(lattice.planar("hex", 3, 3, edge_length=1000.0), "3.4.6.4")
    V = p.vertices + np.asarray(offset, dtype=np.float64)
    V[:, 2] += np.random.default_rng(3).uniform(-10.0, 10.0, len(V))
    p = p.with_vertices(V)
    p.metadata["meters_per_unit"] = 0.001
    # the IDs and shape types polypat panels gives (the noise is within the 50 mm tolerance)
    r = polypat.panels(p, sheet=(1e5, 1e5), tolerance=50.0, max_flatness=1e9, nesting="rect")
    for key in ("polypat:panel_id", "polypat:panel_type"):
        p.face_data[key] = r.mesh.face_data[key]
    del p.metadata["meters_per_unit"]
    if mpu is not None:
        p.metadata["meters_per_unit"] = mpu
    return p
