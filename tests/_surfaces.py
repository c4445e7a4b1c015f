"""Small height-field reference surfaces and lifted lattices for the optimizer tests."""

from __future__ import annotations

import numpy as np

from polypat import lattice

HEIGHTS = {
    # rotational paraboloid: lifted regular lattices are exactly planar (paper, section 3)
    "rotational": lambda x, y, R: 0.2 * (x * x + y * y) / R,
    # positively curved (anisotropic elliptic), negatively curved (hyperbolic), mixed
    "positive": lambda x, y, R: 0.2 * (x * x + 0.4 * y * y) / R,
    "negative": lambda x, y, R: 0.2 * (x * x - y * y) / R,
    "mixed": lambda x, y, R: 0.15 * (x**3 / R - 3 * x * y * y / R + x * x + y * y) / R,
}


def height_grid(f, extent: float, n: int = 80):
    """(V, F) triangulated height field z = f(x, y) over [-extent, extent]^2."""
    t = np.linspace(-extent, extent, n)
    X, Y = np.meshgrid(t, t)
    V = np.c_[X.ravel(), Y.ravel(), f(X.ravel(), Y.ravel())]
    i = np.arange(n - 1)
    I, J = np.meshgrid(i, i)
    a = (J * n + I).ravel()
    F = np.r_[np.c_[a, a + 1, a + n + 1], np.c_[a, a + n + 1, a + n]]
    return V, F


def lifted(mesh, surface: str, *, grid: int = 80, rotate: float = 0.0):
    """``mesh`` (planar, z = 0, optionally rotated by ``rotate`` radians about z) lifted onto
    the named height field, and the reference (V, F)."""
    if rotate:
        c, s = np.cos(rotate), np.sin(rotate)
        V = mesh.vertices @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1.0]])
        mesh = mesh.with_vertices(V)
    R = float(np.abs(mesh.vertices[:, :2]).max())
    g = HEIGHTS[surface]
    f = lambda x, y: g(x, y, R)  # noqa: E731
    return lattice.lift(mesh, f), height_grid(f, 1.3 * R, grid)


def expand(mesh, t: float | None = None):
    """A tiny local 'expand' (cantellation): faces shrink, edges become quads, interior vertices triangles.

    On the regular hexagonal lattice with ``t = sqrt(3) / (1 + sqrt(3))`` this is the
    (3, 4, 6, 4) pattern with unit-ratio edges. Boundary edges and vertices get no new faces.
    (Stand-in for the pattern plugins in these tests.)
    """
    from polypat import PolyMesh

    if t is None:
        t = np.sqrt(3.0) / (1.0 + np.sqrt(3.0))
    c = mesh.face_centroids[mesh.corner_face]
    P = c + t * (mesh.corner_points - c)
    off = mesh.face_offsets
    faces = [np.arange(off[f], off[f + 1]) for f in range(mesh.n_faces)]
    nxt, tw = mesh.next_corner, mesh.twin
    for h in range(mesh.n_corners):
        g = tw[h]
        if g > h:
            faces.append(np.array([nxt[h], h, nxt[g], g]))
    pred = {h: nxt[tw[h]] for h in range(mesh.n_corners) if tw[h] >= 0}
    seen = set()
    for h0 in range(mesh.n_corners):
        if h0 in seen or mesh.boundary_vertex_mask[mesh.face_indices[h0]]:
            continue
        ring, h = [], h0
        while h not in seen:
            seen.add(h)
            ring.append(h)
            h = pred[h]
        faces.append(np.array(ring[::-1]))
    used = np.unique(np.concatenate(faces))
    remap = np.full(len(P), -1)
    remap[used] = np.arange(len(used))
    return PolyMesh(P[used], [remap[f] for f in faces], name="3.4.6.4")
