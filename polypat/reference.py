"""Closest-point queries on a triangulated reference surface.

:class:`ReferenceSurface` answers "where is the point of the reference surface
closest to each of these points, and what is the surface normal there?" -- the
query the optimizer's closeness terms ask every iteration, and that pattern
generation, rendering and the symmetry terms (``n*`` at an axis point) ask too.

Stable API (other modules rely on it)::

    ref = ReferenceSurface(mesh)          # PolyMesh (triangulated if needed), trimesh.Trimesh or (V, F)
    hit = ref.closest(points)             # exact (libigl AABB tree)
    hit.points, hit.normals, hit.faces, hit.distances
    hit2 = ref.closest(moved_points, hint=hit)   # warm start: fast path, exact fallback

How the warm start works (three tiers, all results in float64):

1. **Previous face.** Project each point orthogonally onto the plane of its
   previous foot face (``hint.faces``). If the projection lies inside that
   triangle it is the closest point of that triangle; accepted.
2. **Embree ray.** For the others, cast rays both ways along the previous
   foot-point normal (embreex, float32) to find the triangle below the point,
   then project exactly (float64) onto that triangle; accepted if the projection
   lies inside it and the triangle shares a vertex with the previous face's
   neighbourhood (a foot point that jumped far is not trusted).
3. **AABB.** Everything else (no hint, ray misses, jumps, projections that
   land on an edge or vertex) goes to the exact libigl AABB tree, built once.

Embree only *selects* a triangle; the foot point itself is always computed in
float64, so the fast path is exact whenever it is accepted and the accepted
triangle holds the globally closest point. Where a point projects into two
neighbouring triangles (the concave side of a crease) the fast path keeps the
previous one, a local minimum that can be a hair farther than the global one
(:meth:`ReferenceSurface.validate_fast_path` measures how much; the test suite bounds it).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ._spelling import Option, message
from .errors import MeshError
from .mesh import PolyMesh
from .planes import mean_edge

__all__ = ["ReferenceSurface", "ClosestPoints"]


@dataclass
class ClosestPoints:
    """Result of :meth:`ReferenceSurface.closest`.

    Attributes
    ----------
    points : (n, 3) float64
        Foot points on the reference surface.
    normals : (n, 3) float64
        Unit surface normals at the foot points: vertex normals interpolated
        with the foot point's barycentric coordinates (a smooth tangent-plane
        field), or the face normals if the surface was built with
        ``smooth_normals=False``.
    faces : (n,) int64
        Reference triangle holding each foot point.
    distances : (n,) float64
        Unsigned distance from each query point to its foot point.
    barycentric : (n, 3) float64
        Barycentric coordinates of the foot point in its triangle.
    face_normals : (n, 3) float64
        Unit normal of the foot triangle.
    exact : (n,) bool
        True where the foot point came from the exact AABB query (tier 3).
    stats : dict
        Counts per tier (``previous_face``, ``ray``, ``aabb``).
    """

    points: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    distances: np.ndarray
    barycentric: np.ndarray
    face_normals: np.ndarray
    exact: np.ndarray
    stats: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.faces)

    def copy(self) -> "ClosestPoints":
        """A deep copy (arrays and stats)."""
        return ClosestPoints(**{f.name: (getattr(self, f.name).copy()) for f in fields(self)})


_RECENT = 4  # all-exact query results kept for repeated queries of the same points
#: size ratios (reference bounding-box diagonal / the pattern's) refused (mm against m: 1000) and
#: warned about (cm against m: 100)
SIZE_REFUSE, SIZE_WARN = 300.0, 30.0


class ReferenceSurface:
    """A triangle mesh with exact and warm-started closest-point queries.

    Parameters
    ----------
    surface : PolyMesh, trimesh.Trimesh or tuple (V, F)
        The reference surface. Polygon meshes are fan-triangulated.
    smooth_normals : bool
        Report interpolated vertex normals (default) instead of face normals.

    Raises
    ------
    MeshError
        Empty surface, non-finite vertices or degenerate (zero-area) triangles only.
    """

    def __init__(self, surface, *, smooth_normals: bool = True):
        V, F = _as_vf(surface)
        if len(F) == 0 or len(V) == 0:
            raise MeshError("reference surface has no triangles")
        if not np.all(np.isfinite(V)):
            raise MeshError("reference surface has non-finite vertex coordinates")
        self.V = np.ascontiguousarray(V, dtype=np.float64)
        self.F = np.ascontiguousarray(F, dtype=np.int64)
        self.smooth_normals = bool(smooth_normals)
        A, B, C = self.V[self.F[:, 0]], self.V[self.F[:, 1]], self.V[self.F[:, 2]]
        cr = np.cross(B - A, C - A)
        area2 = np.linalg.norm(cr, axis=1)
        if not np.any(area2 > 0):
            raise MeshError("reference surface has only degenerate triangles")
        self.face_normals = np.divide(
            cr, area2[:, None], out=np.zeros_like(cr), where=area2[:, None] > 0
        )
        vn = np.zeros_like(self.V)
        for k in range(3):
            np.add.at(vn, self.F[:, k], cr)  # area-weighted
        nrm = np.linalg.norm(vn, axis=1)
        self.vertex_normals = np.divide(
            vn, nrm[:, None], out=np.zeros_like(vn), where=nrm[:, None] > 0
        )
        self._tri_edges = (B - A, C - A)
        # precomputed barycentric solve: for p - A = s (B-A) + t (C-A) in the plane
        e0, e1 = self._tri_edges
        self._d00 = np.einsum("ij,ij->i", e0, e0)
        self._d01 = np.einsum("ij,ij->i", e0, e1)
        self._d11 = np.einsum("ij,ij->i", e1, e1)
        den = self._d00 * self._d11 - self._d01**2
        self._inv_den = np.divide(1.0, den, out=np.zeros_like(den), where=den > 0)
        self._aabb = None
        self._embree = None
        self._recent = []  # (points, result) of the last few all-exact queries, newest last
        ext = np.ptp(self.V, axis=0)
        self.scale = float(np.linalg.norm(ext)) or 1.0

    # ------------------------------------------------------------ structures
    @property
    def n_triangles(self) -> int:
        return int(len(self.F))

    @property
    def aabb(self):
        """The libigl AABB tree (built on first use, then reused)."""
        if self._aabb is None:
            import igl  # lazy: libigl: start-up cost

            tree = igl.AABB()
            tree.init(self.V, self.F)
            self._aabb = tree
        return self._aabb

    @property
    def embree(self):
        """The embreex scene (float32, vertices shifted to the bounding-box origin)."""
        if self._embree is None:
            from embreex import rtcore_scene  # lazy: embreex: start-up cost
            from embreex.mesh_construction import TriangleMesh  # lazy: embreex: start-up cost

            self._origin = self.V.min(axis=0)
            scene = rtcore_scene.EmbreeScene()
            TriangleMesh(
                scene=scene,
                vertices=(self.V - self._origin).astype(np.float32),
                indices=self.F.astype(np.int32),
            )
            self._embree = scene
        return self._embree

    # ---------------------------------------------------------------- queries
    def closest(
        self, points, *, hint: ClosestPoints | None = None, exact: bool = False
    ) -> ClosestPoints:
        """Closest points on the reference surface.

        Parameters
        ----------
        points : (n, 3) array_like
            Query points.
        hint : ClosestPoints, optional
            The previous result for (roughly) the same points, e.g. the last
            optimizer iteration. Enables the fast path (see the module docstring).
        exact : bool
            Force the exact AABB query for all points.

        Returns
        -------
        ClosestPoints
        """
        P = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        n = len(P)
        all_exact = exact or hint is None or len(hint) != n
        if all_exact:
            # the same points again (the pattern check, the closeness term's first update and the
            # initial metrics all query the input vertices): the same answer, as a copy
            for Q, res in self._recent:
                if Q.shape == P.shape and np.array_equal(Q, P):
                    return res.copy()
        faces = np.full(n, -1, dtype=np.int64)
        bary = np.zeros((n, 3))
        foot = np.zeros((n, 3))
        stats = {"previous_face": 0, "ray": 0, "aabb": 0}
        if hint is not None and not exact and len(hint) == n:
            # tier 1: previous face
            cand = hint.faces
            q, b, ok = self._project_onto(P, cand)
            faces[ok], bary[ok], foot[ok] = cand[ok], b[ok], q[ok]
            stats["previous_face"] = int(ok.sum())
            todo = np.flatnonzero(~ok)
            if todo.size:
                got = self._ray_tier(P[todo], hint.normals[todo], hint.faces[todo])
                g_ok = got[0] >= 0
                sel = todo[g_ok]
                faces[sel], bary[sel], foot[sel] = got[0][g_ok], got[1][g_ok], got[2][g_ok]
                stats["ray"] = int(g_ok.sum())
        rest = np.flatnonzero(faces < 0)
        exact_mask = np.zeros(n, dtype=bool)
        if rest.size:
            _, fi, C = self.aabb.squared_distance(self.V, self.F, P[rest])
            fi = np.asarray(fi, dtype=np.int64)
            faces[rest] = fi
            foot[rest] = C
            bary[rest] = self._barycentric(C, fi)
            exact_mask[rest] = True
            stats["aabb"] = int(rest.size)
        result = self._result(P, foot, faces, bary, exact_mask, stats)
        if all_exact:
            self._recent = self._recent[-(_RECENT - 1) :] + [(P.copy(), result.copy())]
        return result

    def check_near(
        self, points, scale: float, what: str = "the pattern", limit: float = 5.0, origin=None
    ) -> float:
        """Median distance of ``points`` to the surface in units of ``scale``; raises
        :class:`~polypat.errors.MeshError` when it exceeds ``limit`` (the points and the
        surface are in different places or units, and fitting one to the other would only
        collapse the points onto the surface). The message says so when the points would fit
        turned between Y-up and Z-up about ``origin`` (the files' origin; default 0)."""
        P = np.asarray(points, dtype=float).reshape(-1, 3)
        if not len(P) or not scale > 0:
            return 0.0
        d = float(np.median(self.closest(P, exact=True).distances)) / float(scale)
        if d > limit:
            raise MeshError(
                f"{what} lies {d:.3g} mean edge lengths (median) from the reference surface; "
                "are both in the same place and the same units?"
                + self.up_axis_hint(P, scale, limit, origin)
            )
        return d

    def up_axis_hint(self, points, scale: float, limit: float = 5.0, origin=None) -> str:
        """A sentence for a "not near" message when ``points`` turned 90 degrees about the x axis
        through ``origin`` (default 0; Y-up <-> Z-up) lie within ``limit`` mean edges (``scale``)
        of the surface, else ``""``."""
        o = np.zeros(3) if origin is None else np.asarray(origin, dtype=float).reshape(3)
        P = np.asarray(points, dtype=float).reshape(-1, 3) - o
        turns = {
            ("reference", "pattern"): np.stack([P[:, 0], P[:, 2], -P[:, 1]], axis=1),
            ("pattern", "reference"): np.stack([P[:, 0], -P[:, 2], P[:, 1]], axis=1),
        }
        for (y_up, z_up), Q in turns.items():
            if float(np.median(self.closest(Q + o, exact=True).distances)) / float(scale) <= limit:
                return (
                    f" They fit turned 90 degrees about x: the {y_up} looks Y-up and the {z_up} Z-up "
                    "(USD stages and glTF say their up axis, OBJ, PLY, OFF, STL carry none and are read "
                    f"as Z-up): give the {y_up} as a Y-up USD stage, or "
                    + message(
                        "{} if the files without one are Y-up",
                        Option("up_axis='y' (polypat.load)", "--up-axis y (input.up_axis)"),
                    )
                )
        return ""

    def closeness(self, mesh: PolyMesh, vertices: np.ndarray | None = None) -> np.ndarray:
        """Each vertex's distance to the surface (exact closest points) over ``mesh``'s mean edge
        length at ``vertices`` (default its own positions; the bare distance without edges)."""
        V = mesh.vertices if vertices is None else np.asarray(vertices, dtype=float)
        mel = mean_edge(mesh, V)
        return self.closest(V, exact=True).distances / (mel if mel > 0 else 1.0)

    def size_ratio(self, points) -> float:
        """The reference's bounding-box diagonal over that of ``points`` (inf for a single point)."""
        P = np.asarray(points, dtype=float).reshape(-1, 3)
        d = float(np.linalg.norm(np.ptp(P, axis=0))) if len(P) else 0.0
        return self.scale / d if d > 0 else float("inf")

    def check_size(
        self,
        points,
        what: str = "the pattern",
        refuse: float = SIZE_REFUSE,
        warn: float = SIZE_WARN,
    ) -> str | None:
        """Refuse (:class:`~polypat.errors.MeshError`) a reference ``refuse`` times the size of
        ``points`` or more -- a pattern near the nearly flat middle of a surface in other units
        passes :meth:`check_near` and is flattened onto it; return a warning from ``warn`` times."""
        r = self.size_ratio(points)
        if r >= refuse:
            raise MeshError(
                f"the reference surface is {r:.3g} times the size of {what}; "
                "are both in the same units?"
            )
        if r >= warn:
            return f"the reference surface is {r:.3g} times the size of {what}: is that intended (units)?"
        return None

    def normals_at(self, faces, barycentric) -> np.ndarray:
        """Unit normals at points given by triangle ids and barycentric coordinates."""
        faces = np.asarray(faces, dtype=np.int64)
        if not self.smooth_normals:
            return self.face_normals[faces].copy()
        vn = self.vertex_normals[self.F[faces]]  # (n, 3 corners, 3)
        nrm = np.einsum("nk,nkj->nj", barycentric, vn)
        ln = np.linalg.norm(nrm, axis=1)
        bad = ln < 1e-12
        if not bad.any():  # the usual case: no masked copies
            nrm /= ln[:, None]
            return nrm
        nrm[~bad] /= ln[~bad, None]
        nrm[bad] = self.face_normals[faces[bad]]
        return nrm

    def validate_fast_path(self, points, hint: ClosestPoints) -> dict:
        """Compare the warm-started query with the exact one on the same points.

        Returns
        -------
        dict
            ``max_point_error`` (largest foot point difference), ``max_distance_excess``
            (how much farther the fast foot point is than the exact one; 0 if the fast path
            found the true closest point), the tier counts and ``n``.
        """
        fast = self.closest(points, hint=hint)
        ex = self.closest(points, exact=True)
        err = np.linalg.norm(fast.points - ex.points, axis=1)
        excess = fast.distances - ex.distances
        return {
            "n": int(len(err)),
            "max_point_error": float(err.max(initial=0.0)),
            "max_distance_excess": float(max(excess.max(initial=0.0), 0.0)),
            **fast.stats,
        }

    # --------------------------------------------------------------- helpers
    def _barycentric(self, Q, faces):
        A = self.V[self.F[faces, 0]]
        e0, e1 = self._tri_edges[0][faces], self._tri_edges[1][faces]
        d = Q - A
        d20 = np.einsum("ij,ij->i", d, e0)
        d21 = np.einsum("ij,ij->i", d, e1)
        inv = self._inv_den[faces]
        s = (self._d11[faces] * d20 - self._d01[faces] * d21) * inv
        t = (self._d00[faces] * d21 - self._d01[faces] * d20) * inv
        return np.stack([1.0 - s - t, s, t], axis=1)

    def _project_onto(self, P, faces, tol: float = 0.0):
        """Orthogonal projection of P onto the planes of ``faces``; inside flags (float64)."""
        A = self.V[self.F[faces, 0]]
        nf = self.face_normals[faces]
        h = np.einsum("ij,ij->i", P - A, nf)
        Q = P - h[:, None] * nf
        b = self._barycentric(Q, faces)
        ok = np.all(b >= -tol, axis=1) & (self._inv_den[faces] > 0)
        return Q, b, ok

    def _ray_tier(self, P, dirs, prev_faces):
        n = len(P)
        out_f = np.full(n, -1, dtype=np.int64)
        out_b = np.zeros((n, 3))
        out_q = np.zeros((n, 3))
        d = np.asarray(dirs, dtype=np.float64)
        ln = np.linalg.norm(d, axis=1)
        good = ln > 0
        if not np.any(good):
            return out_f, out_b, out_q
        d = d / np.where(ln > 0, ln, 1.0)[:, None]
        scene = self.embree
        org = (P - self._origin).astype(np.float32)
        hit_f = scene.run(org, d.astype(np.float32))
        hit_b = scene.run(org, (-d).astype(np.float32))
        hit_f = np.asarray(hit_f, dtype=np.int64)
        hit_b = np.asarray(hit_b, dtype=np.int64)
        best = np.full(n, -1, dtype=np.int64)
        best_d = np.full(n, np.inf)
        for hits in (hit_f, hit_b):
            m = (hits >= 0) & good
            if not np.any(m):
                continue
            idx = np.flatnonzero(m)
            q, b, ok = self._project_onto(P[idx], hits[idx])
            dist = np.linalg.norm(P[idx] - q, axis=1)
            better = ok & (dist < best_d[idx])
            sel = idx[better]
            best[sel] = hits[idx][better]
            best_d[sel] = dist[better]
            out_b[sel] = b[better]
            out_q[sel] = q[better]
        # a foot point that jumped away from the previous face's neighbourhood is not trusted
        has = np.flatnonzero(best >= 0)
        if has.size:
            a, b = self.F[prev_faces[has]], self.F[best[has]]
            near = (a[:, :, None] == b[:, None, :]).any(axis=(1, 2))  # share a vertex
            has_ok = has[near]
            out_f[has_ok] = best[has_ok]
        return out_f, out_b, out_q

    def _result(self, P, foot, faces, bary, exact_mask, stats) -> ClosestPoints:
        bary = np.clip(bary, 0.0, 1.0)
        bary /= np.maximum(bary.sum(axis=1, keepdims=True), 1e-300)
        return ClosestPoints(
            points=foot,
            normals=self.normals_at(faces, bary),
            faces=faces,
            distances=np.linalg.norm(P - foot, axis=1),
            barycentric=bary,
            face_normals=self.face_normals[faces],  # (indexing copies)
            exact=exact_mask,
            stats=stats,
        )


def _as_vf(surface):
    """(V, F) arrays from a PolyMesh, a trimesh.Trimesh, a ReferenceSurface or a (V, F) pair."""
    if isinstance(surface, ReferenceSurface):
        return surface.V, surface.F
    if isinstance(surface, tuple) and len(surface) == 2:
        try:
            V, F = np.asarray(surface[0], dtype=np.float64), np.asarray(surface[1], dtype=np.int64)
        except (TypeError, ValueError) as exc:
            raise MeshError(
                f"a reference surface given as (V, F) needs a float array V (n, 3) and an int "
                f"array F (m, 3): {exc}"
            ) from None
        if F.ndim != 2 or F.shape[1] != 3:
            raise MeshError(f"reference faces must have shape (m, 3), got {F.shape}")
        if V.ndim != 2 or V.shape[1] != 3:
            raise MeshError(f"reference vertices must have shape (n, 3), got {V.shape}")
        return V, F

    if isinstance(surface, PolyMesh):
        if surface.is_uniform and surface.n_faces and surface.face_counts[0] == 3:
            F = surface.face_indices.reshape(-1, 3)
        else:
            F, _ = surface.triangulate()
        return surface.vertices, F
    if hasattr(surface, "vertices") and hasattr(surface, "faces"):  # trimesh.Trimesh
        return np.asarray(surface.vertices, dtype=np.float64), np.asarray(
            surface.faces, dtype=np.int64
        )
    raise MeshError(f"cannot use a {type(surface).__name__} as a reference surface")
