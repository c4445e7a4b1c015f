"""The signed-area identity of planar lifts (why 3-valent patterns cannot be convex on saddles).

Lift a periodic planar tiling onto ``z = q(p)`` (a quadratic with constant Hessian ``H``;
``H = 2 Q`` for polypat's ``z = p^T Q p``, ``diag(k1, k2)`` for the paper's
``2 z = k1 x^2 + k2 y^2``) so that every face f lies on a plane ``z = g_f . p + h_f``.
At a vertex the gradients ``g_f`` of its faces, taken counter-clockwise around it, form a
polygon (a triangle at a 3-valent vertex). Over one period the signed areas of these
polygons sum to ``det(H) det(A)`` (``A`` the lattice vectors): they tile the image of one
period under the gradient map ``p -> H p + const`` of the smooth paraboloid, which has
area ``det(H) det(A)``; translating the tiling by a lattice vector ``t`` moves every
gradient by ``H t``, so the period's polygons close up. The sum is topological: it holds
for any planes that move like this under the lattice. What an *exact* lift adds is the
shape of each polygon: neighbouring faces' planes agree along their common edge, so
``g_{f+1} - g_f`` is perpendicular to that edge.

At a 3-valent vertex the triangle's sides ``g_{f+1} - g_f`` are perpendicular to the
three edges, ``g_{f+1} - g_f = lambda_e J e`` with ``sum lambda_e e = 0``. If all three
corners are below 180 degrees the edges positively span the plane, the ``lambda_e``
share a sign and the triangle's signed area ``lambda_1 lambda_2 (e_1 x e_2) / 2`` is
positive (zero only if the vertex is flat). Hence for a 3-valent pattern (6.6.6, 4.8.8,
4.6.12, 3.12.12, any period):

* ``det H < 0`` (hyperbolic): the sum is negative, so some vertex has a reflex corner --
  no convex exact lift exists;
* ``det H = 0`` (cylindrical): the sum is zero, so every vertex is flat or some corner
  is at least 180 degrees -- no strictly convex exact lift exists.

At vertices of valence 4 or more the polygon can have either sign with convex corners
(the square grid lifts with convex quads on any paraboloid), so the identity forbids
nothing there.
"""

from __future__ import annotations

import numpy as np

__all__ = ["signed_area_identity", "convexity_verdict", "inscribed_angle_verdict"]


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def signed_area_identity(per, X: np.ndarray, A: np.ndarray, G: np.ndarray, H: np.ndarray) -> dict:
    """Per-vertex signed areas of the gradient polygons, their sum over one period, and the
    identity's right-hand side ``det(H) det(A)``.

    Parameters
    ----------
    per : PeriodicTiling
    X : (n, 2) plan positions of the vertex classes
    A : (2, 2) lattice vectors (columns)
    G : (F, 2) plane gradients of the representative faces (``z = G[f] . p + h_f``)
    H : (2, 2) Hessian of the height function

    Notes
    -----
    The corner of face f at class v with lattice offset o belongs to the translate of f by
    ``-A o``, whose plane gradient is ``g_f - H A o``; around a vertex the faces are walked
    counter-clockwise (corner -> twin of the previous corner's halfedge) and the polygon
    area is the shoelace sum over that cycle.

    Returns
    -------
    dict
        ``areas`` (n,), ``sum``, ``expected`` (= det H det A), ``relative_error``
        (|sum - expected| / max(|expected|, sum |areas|)).
    """
    f = per.corner_face
    # gradient of the translate that has this corner at the class representative X[v]
    g = G[f] - per.corner_offset @ (H @ A).T
    H_ = len(f)
    nxt, prv = per.next_corner, per.prev_corner
    v = per.corner_vertex
    # twin map on corners: halfedge c (v_c -> v_next) pairs with halfedge d (v_next -> v_c)
    dv = per.corner_offset[nxt] - per.corner_offset
    key = {
        (int(a), int(b), int(x), int(y)): c
        for c, (a, b, x, y) in enumerate(np.column_stack([v, v[nxt], dv]).tolist())
    }
    twin = np.array(
        [key[(int(v[nxt][c]), int(v[c]), int(-dv[c, 0]), int(-dv[c, 1]))] for c in range(H_)]
    )
    # counter-clockwise around v: from corner c (face f) the next face is the one across the
    # incoming edge prev(c) -> c, i.e. twin of prv(c) is a halfedge starting at v: its corner
    ccw = twin[prv]
    areas = np.zeros(per.n_vertices)
    seen = np.zeros(H_, bool)
    for c0 in range(H_):
        if seen[c0]:
            continue
        cyc = [c0]
        seen[c0] = True
        c = ccw[c0]
        while c != c0:
            cyc.append(c)
            seen[c] = True
            c = ccw[c]
        cyc = np.array(cyc)
        gc = g[cyc]
        areas[v[c0]] += 0.5 * _cross(gc, np.roll(gc, -1, axis=0)).sum()
    total = float(areas.sum())
    expected = float(np.linalg.det(H) * np.linalg.det(A))
    denom = max(abs(expected), float(np.abs(areas).sum()), 1e-300)
    return {
        "areas": areas,
        "sum": total,
        "expected": expected,
        "relative_error": abs(total - expected) / denom,
    }


def convexity_verdict(per, H: np.ndarray, tol: float = 1e-12) -> str | None:
    """Why no convex exact lift exists, or None if the identity does not forbid one.

    Only 3-valent patterns are decided: for ``det H < 0`` convex tiles are impossible, for
    ``det H = 0`` strictly convex ones are.
    """
    if not np.all(per.vertex_valence() == 3):
        return None
    d = float(np.linalg.det(H))
    scale = float(np.abs(np.linalg.eigvalsh(0.5 * (H + H.T))).max()) ** 2
    if d < -tol * scale:
        return (
            "the signed-area identity forbids it for k1 k2 < 0: at every vertex of this 3-valent "
            "pattern the gradients of its three face planes form a triangle that is positively "
            "oriented when all corners are convex, and over one period these signed areas sum to "
            "k1 k2 det(lattice) < 0, so some corner must be reflex"
        )
    if d <= tol * scale:
        return (
            "the signed-area identity forbids it for k1 k2 = 0: the gradient triangles of this "
            "3-valent pattern sum to k1 k2 det(lattice) = 0 over a period, so every vertex is flat "
            "or has a corner of 180 degrees or more"
        )
    return None


def inscribed_angle_verdict(per) -> str | None:
    """Why no embedded exact lift exists on any elliptic paraboloid, or None.

    An affine map of the plane turns an elliptic paraboloid into the rotational one, where a
    face lifts to a plane exactly when its vertices lie on a circle (the Appendix's Lemmas 1
    and 3); in an embedded tiling they lie on it in order, so the corner at vertex i is
    ``pi - (a_{i-1} + a_i) / 2`` with positive arcs ``a`` summing to ``2 pi`` per face. The
    linear program "positive arcs, 2 pi per face, corner angles summing to 2 pi at every
    vertex" must then be feasible; this function solves it (on one period) and returns the
    reason when it is not (e.g. the rhombille 3.6.3.6*: opposite corners of an inscribed quad
    sum to 180 degrees, which the 3- and 6-valent vertices cannot share out).
    """
    from scipy.optimize import linprog
    import scipy.sparse as sp

    Hc = len(per.corner_vertex)
    f = per.corner_face
    nxt, prv = per.next_corner, per.prev_corner
    # variable a_c: arc of the edge from corner c to its next corner; last variable t (margin)
    rows_f = sp.csr_matrix((np.ones(Hc), (f, np.arange(Hc))), shape=(per.n_faces, Hc + 1))
    # corner c's angle = pi - (a_prev(c) + a_c) / 2; per vertex: sum of angles = 2 pi
    v = per.corner_vertex
    r = np.concatenate([v, v])
    c = np.concatenate([prv, np.arange(Hc)])
    rows_v = sp.csr_matrix((np.full(2 * Hc, -0.5), (r, c)), shape=(per.n_vertices, Hc + 1))
    val = per.vertex_valence()
    A_eq = sp.vstack([rows_f, rows_v]).tocsr()
    b_eq = np.concatenate([np.full(per.n_faces, 2 * np.pi), 2 * np.pi - np.pi * val])
    # a_c >= t  <=>  t - a_c <= 0 ; maximize t (bounded by 2 pi)
    A_ub = sp.hstack([-sp.eye(Hc), np.ones((Hc, 1))]).tocsr()
    cost = np.zeros(Hc + 1)
    cost[-1] = -1.0
    res = linprog(
        cost,
        A_ub=A_ub,
        b_ub=np.zeros(Hc),
        A_eq=A_eq,
        b_eq=b_eq,
        bounds=[(0, 2 * np.pi)] * (Hc + 1),
        method="highs",
    )
    if res.status == 0 and -res.fun > 1e-9:
        return None
    del nxt
    return (
        "no embedded exact lift exists on an elliptic paraboloid: after the affine map that makes it "
        "rotational every tile must be inscribed in a circle, and the corner angles of inscribed tiles "
        "with this combinatorics cannot sum to 360 degrees at every vertex (the angle linear program "
        "is infeasible)"
    )
