"""Write the small sample meshes in this folder (re-run to regenerate them exactly).

    python samples/meshes/make_samples.py

hex_patch.usda   a hexagon base mesh on a dome-shaped surface, with that surface
                 (a triangle mesh) as a second mesh "reference" in the same stage
quad_patch.obj   a quad base mesh on a saddle surface
tri_patch.ply    a triangle base mesh on a cylinder-like surface (ascii PLY)
reference.obj    the dome surface of hex_patch.usda on its own, as triangles
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import polypat

HERE = Path(__file__).resolve().parent


def dome(x, y):
    """Height of the dome surface (meters): a paraboloid cap, curvature radius ~6 m."""
    return 0.08 * (x**2 + y**2)


def saddle(x, y):
    return 0.06 * (x**2 - y**2)


def cylinder(x, y):
    return 0.12 * x**2


def hex_patch(rings: int = 3, size: float = 0.5) -> polypat.PolyMesh:
    """Hexagons (pointy-top, circumradius ``size``) within ``rings`` rings of a center cell, lifted onto the dome."""
    q, r = np.meshgrid(np.arange(-rings, rings + 1), np.arange(-rings, rings + 1))
    q, r = q.ravel(), r.ravel()
    keep = np.abs(q + r) <= rings  # axial coordinates of a hexagonal patch
    q, r = q[keep], r[keep]
    centers = np.c_[size * np.sqrt(3) * (q + r / 2), size * 1.5 * r]
    ang = np.deg2rad(30 + 60 * np.arange(6))
    corners = centers[:, None, :] + size * np.stack([np.cos(ang), np.sin(ang)], axis=1)[None]
    flat = corners.reshape(-1, 2)
    key = np.round(flat / (size * 1e-6)).astype(np.int64)
    uniq, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    xy = flat[first]
    V = np.c_[xy, dome(xy[:, 0], xy[:, 1])]
    faces = inverse.reshape(-1, 6)
    return polypat.PolyMesh(
        V, faces, name="hex_patch", metadata={"base_kind": "hex", "surface": "dome"}
    )


def grid(n: int, half: float, height, quads: bool, name: str) -> polypat.PolyMesh:
    t = np.linspace(-half, half, n + 1)
    X, Y = np.meshgrid(t, t)
    x, y = X.ravel(), Y.ravel()
    V = np.c_[x, y, height(x, y)]
    i = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).ravel()
    q = np.stack([i, i + 1, i + n + 2, i + n + 1], axis=1)
    F = q if quads else np.r_[q[:, [0, 1, 2]], q[:, [0, 2, 3]]]
    return polypat.PolyMesh(V, F, name=name)


def tri_patch(n: int = 8, size: float = 0.5) -> polypat.PolyMesh:
    """Equilateral triangles on the cylinder-like surface."""
    h = size * np.sqrt(3) / 2
    j, i = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    x = (i + 0.5 * (j % 2)) * size - n * size / 2
    y = j * h - n * h / 2
    V = np.c_[x.ravel(), y.ravel(), cylinder(x.ravel(), y.ravel())]
    idx = lambda jj, ii: jj * (n + 1) + ii  # noqa: E731
    faces = []
    for jj in range(n):
        for ii in range(n):
            a, b, c, d = idx(jj, ii), idx(jj, ii + 1), idx(jj + 1, ii), idx(jj + 1, ii + 1)
            faces += [[a, b, d], [a, d, c]] if jj % 2 else [[a, b, c], [b, d, c]]
    return polypat.PolyMesh(
        V, faces, name="tri_patch", metadata={"base_kind": "tri", "surface": "cylinder"}
    )


def main() -> None:
    hexes = hex_patch()
    reference = grid(24, 3.0, dome, quads=False, name="reference")
    reference.metadata.update(role="reference surface", surface="dome")
    polypat.save(HERE / "hex_patch.usda", [hexes, reference], meters_per_unit=1.0)
    polypat.save(HERE / "reference.obj", reference)
    quads = grid(8, 2.0, saddle, quads=True, name="quad_patch")
    polypat.save(HERE / "quad_patch.obj", quads)
    polypat.save(HERE / "tri_patch.ply", tri_patch(), binary=False)
    for name in ("hex_patch.usda", "reference.obj", "quad_patch.obj", "tri_patch.ply"):
        for mesh in polypat.load_all(HERE / name):
            mesh.validate().raise_if_invalid(HERE / name)
        print(f"wrote {name}")


if __name__ == "__main__":
    main()
