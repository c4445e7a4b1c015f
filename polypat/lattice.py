"""Regular lattices: planar patches and periodic tori of triangles, quads and hexagons.

These are the exact, known-answer inputs of polypat: a regular planar lattice
has unit edges and congruent regular tiles, so any pattern operator with the
right ratios must give exactly regular tiles on it; a periodic lattice on a
torus is closed, so operator counts follow closed forms.

Examples
--------
>>> from polypat import lattice
>>> hexes = lattice.planar("hex", 4, 3)
>>> hexes.degree_histogram()
{6: 12}
>>> torus = lattice.torus("quad", 8, 6)
>>> torus.euler_characteristic
0
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .errors import PolypatError
from .mesh import PolyMesh

__all__ = ["KINDS", "planar", "torus", "lift", "kind_of"]

KINDS = ("tri", "quad", "hex")
_SQ3 = np.sqrt(3.0)


def _check(kind: str, nx: int, ny: int) -> None:
    if kind not in KINDS:
        raise PolypatError(f"unknown lattice kind {kind!r}; choose one of {', '.join(KINDS)}")
    if int(nx) < 1 or int(ny) < 1:
        raise PolypatError(f"lattice size must be at least 1 x 1, got {nx} x {ny}")


def _quad(nx: int, ny: int, periodic: bool):
    cols = nx if periodic else nx + 1
    rows = ny if periodic else ny + 1
    j, i = np.mgrid[0:rows, 0:cols]
    P = np.stack([i.ravel(), j.ravel(), np.zeros(i.size)], axis=1).astype(float)
    fi, fj = np.mgrid[0:nx, 0:ny]
    fi, fj = fi.T.ravel(), fj.T.ravel()

    def vid(a, b):
        return (b % rows) * cols + (a % cols)

    F = np.stack([vid(fi, fj), vid(fi + 1, fj), vid(fi + 1, fj + 1), vid(fi, fj + 1)], axis=1)
    return P, F, (float(nx), float(ny))


def _tri(nx: int, ny: int, periodic: bool):
    h = _SQ3 / 2
    cols = nx if periodic else nx + 1
    rows = ny if periodic else ny + 1
    j, i = np.mgrid[0:rows, 0:cols]
    P = np.stack([i.ravel() + 0.5 * (j.ravel() % 2), j.ravel() * h, np.zeros(i.size)], axis=1)

    def vid(a, b):
        return (b % rows) * cols + (a % cols)

    faces = []
    for jj in range(ny):
        ii = np.arange(nx)
        a, b = vid(ii, jj), vid(ii + 1, jj)
        c, d = vid(ii, jj + 1), vid(ii + 1, jj + 1)
        if jj % 2 == 0:
            faces += [np.stack([a, b, c], 1), np.stack([b, d, c], 1)]
        else:
            faces += [np.stack([a, d, c], 1), np.stack([a, b, d], 1)]
    F = np.concatenate(faces)
    return P, F, (float(nx), ny * h)


def _hex(nx: int, ny: int, periodic: bool):
    # pointy-top hexagons with unit edge; row j is shifted by half a cell on odd rows
    j, i = np.mgrid[0:ny, 0:nx]
    cx = (i * _SQ3 + (j % 2) * _SQ3 / 2).ravel()
    cy = (j * 1.5).ravel()
    ang = np.deg2rad(30.0 + 60.0 * np.arange(6))  # counter-clockwise corners
    X = cx[:, None] + np.cos(ang)[None, :]
    Y = cy[:, None] + np.sin(ang)[None, :]
    period = (nx * _SQ3, ny * 1.5)
    if periodic:
        X = np.mod(X + 1e-9, period[0]) - 1e-9
        Y = np.mod(Y + 1e-9, period[1]) - 1e-9
    key = np.round(np.stack([X.ravel(), Y.ravel()], 1) * 1e6).astype(np.int64)
    uniq, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)  # keep vertices in order of first appearance
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    F = rank[inv.ravel()].reshape(-1, 6)
    P = np.stack([X.ravel()[first[order]], Y.ravel()[first[order]], np.zeros(len(order))], 1)
    return P, F, period


_BUILDERS = {"tri": _tri, "quad": _quad, "hex": _hex}


def planar(
    kind: str, nx: int, ny: int, *, edge_length: float = 1.0, center: bool = True
) -> PolyMesh:
    """A regular planar patch in the plane z = 0, counter-clockwise faces (normal +z).

    Parameters
    ----------
    kind : {'tri', 'quad', 'hex'}
    nx, ny : int
        Cells per row and number of rows (for 'tri': triangle pairs per row).
    edge_length : float
        Length of every edge.
    center : bool
        Translate the patch so its vertex centroid is at the origin.

    Returns
    -------
    PolyMesh
        ``metadata['lattice']`` records kind and size.
    """
    _check(kind, nx, ny)
    P, F, _ = _BUILDERS[kind](int(nx), int(ny), False)
    P = P * edge_length
    if center:
        P[:, :2] -= P[:, :2].mean(axis=0)
    return PolyMesh(
        P,
        F,
        name=f"{kind}_lattice",
        metadata={"lattice": {"kind": kind, "nx": int(nx), "ny": int(ny)}},
    )


def torus(
    kind: str, nu: int, nv: int, *, R: float | None = None, r: float | None = None
) -> PolyMesh:
    """A periodic lattice wrapped onto a torus of revolution (closed, genus 1).

    The flat periodic lattice (unit edges) is mapped by
    ``X(u, v) = ((R + r cos v) cos u, (R + r cos v) sin u, r sin v)``.

    Parameters
    ----------
    kind : {'tri', 'quad', 'hex'}
    nu, nv : int
        Cells around the big and the small circle. 'tri' and 'hex' need an even
        ``nv`` (rows alternate their offset). Each must be at least 3.
    R, r : float, optional
        Radii; by default chosen so the cells are roughly isotropic
        (circumferences equal to the flat lattice's periods).
    """
    _check(kind, nu, nv)
    if nu < 3 or nv < 3:
        raise PolypatError("a torus lattice needs at least 3 cells in each direction")
    if kind in ("tri", "hex") and nv % 2:
        raise PolypatError(f"a periodic {kind} lattice needs an even number of rows, got {nv}")
    P, F, (Lx, Ly) = _BUILDERS[kind](int(nu), int(nv), True)
    R = Lx / (2 * np.pi) if R is None else float(R)
    r = Ly / (2 * np.pi) if r is None else float(r)
    if r >= R:
        R = 2.5 * r
    u = 2 * np.pi * P[:, 0] / Lx
    v = 2 * np.pi * P[:, 1] / Ly
    X = np.stack(
        [(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u), r * np.sin(v)], 1
    )
    return PolyMesh(
        X,
        F,
        name=f"{kind}_torus",
        vertex_data={"polypat:uv": np.stack([u, v], 1)},
        metadata={"lattice": {"kind": kind, "nu": int(nu), "nv": int(nv), "R": R, "r": r}},
    )


def lift(mesh: PolyMesh, height: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> PolyMesh:
    """Set ``z = height(x, y)`` for every vertex (a planar lattice onto a height field).

    Examples
    --------
    >>> dome = lift(planar("hex", 6, 6), lambda x, y: 0.05 * (x**2 + y**2))
    """
    V = mesh.vertices.copy()
    V[:, 2] = np.asarray(height(V[:, 0], V[:, 1]), dtype=float)
    return mesh.with_vertices(V)


def kind_of(mesh: PolyMesh) -> str | None:
    """'tri', 'quad' or 'hex' if (nearly) all faces have that degree, else None.

    A hex-dominant mesh (mostly hexagons, some 5- and 7-gons at singularities)
    counts as 'hex'; likewise quad- and tri-dominant meshes.
    """
    hist = mesh.degree_histogram()
    if not hist:
        return None
    deg, cnt = max(hist.items(), key=lambda t: t[1])
    if cnt < 0.5 * mesh.n_faces:
        return None
    return {3: "tri", 4: "quad", 6: "hex"}.get(deg)
