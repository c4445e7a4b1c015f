"""A small panel pattern for the panel-format tests (Rhino .3dm, glTF)."""

from __future__ import annotations

import numpy as np

from polypat import lattice
from polypat.patterns import generate


def panel_pattern(mpu: float | None = 0.001, offset=(0.0, 0.0, 0.0)):
    """A (3,4,6,4) pattern with 1000-unit edges moved by ``offset``, its vertices up to 10 units off
    the plane (planarity varies around the renderer's 1e-2 mean-edge scale), with panel IDs and
    types set as ``polypat panels`` sets them, in ``mpu`` metres per unit (None: no units)."""
    p = generate(lattice.planar("hex", 3, 3, edge_length=1000.0), "3.4.6.4")
    V = p.vertices + np.asarray(offset, dtype=np.float64)
    V[:, 2] += np.random.default_rng(3).uniform(-10.0, 10.0, len(V))
    p = p.with_vertices(V)
    tiles = p.face_data["polypat:tile_type"]
    p.face_data["polypat:panel_id"] = np.array([f"{t[0].upper()}-{i:02d}" for i, t in enumerate(tiles)], dtype=object)
    p.face_data["polypat:panel_type"] = np.unique(tiles, return_inverse=True)[1].astype(np.int64)
    if mpu is not None:
        p.metadata["meters_per_unit"] = mpu
    return p
