"""The base mesh as the operators see it: halfedge arrays, vertex fans, edge ends.

Conventions (base faces counter-clockwise seen from the front):

- corner / halfedge ``c`` of face ``f = cf[c]`` runs ``v = orig[c]`` -> ``w = tgt[c]``;
  ``nxt[c]`` / ``prv[c]`` are the next / previous corners of the face, ``twin[c]`` the
  opposite halfedge (-1 on the boundary), ``ce[c]`` its edge.
- vertex fans: the outgoing halfedges of each vertex in counter-clockwise order
  (:func:`polypat.patterns.vertex_fans`).
- edge ends: ``2 * e + j`` is the end of edge ``e`` at vertex ``edges[e, j]``
  (``end_o[c]`` / ``end_t[c]`` are the ends of ``c``'s edge at its origin / target).
  Operators that put points on edges near their ends (truncate, gyro) index them so.
  Their provenance tag is a flag (:data:`end_flag`): ``2 * c`` for the halfedge ``c``
  leaving that end along the edge, or, on a boundary edge that has no such halfedge,
  ``2 * nxt[c] + 1`` for the halfedge ``c`` arriving at it.
"""

from __future__ import annotations

import copy
from functools import cached_property

import numpy as np

from polypat.errors import MeshError, PatternError
from polypat.mesh import PolyMesh
from polypat.patterns import vertex_fans


class Topology:
    """Connectivity and geometry arrays of a base mesh (validated on construction).

    Raises
    ------
    PatternError
        The base mesh is invalid (non-manifold, inconsistently oriented, degenerate faces).
    """

    def __init__(self, base: PolyMesh):
        report = base.validate()
        if not report.ok:
            raise PatternError(f"the base mesh is not usable: {report.summary()}")
        self.mesh = base
        self.V = base.vertices
        self.nV, self.nF, self.nE, self.H = (
            base.n_vertices,
            base.n_faces,
            base.n_edges,
            base.n_corners,
        )
        self.orig = base.halfedge_origin
        self.tgt = base.halfedge_target
        self.nxt = base.next_corner
        self.prv = base.prev_corner
        self.twin = base.twin
        self.cf = base.corner_face
        self.ce = base.halfedge_edge
        self.edges = base.edges
        self.fdeg = base.face_counts
        self.cdeg = self.fdeg[self.cf]
        self.e_interior = base.edge_face_count == 2
        try:
            fans = vertex_fans(base)
        except MeshError as exc:
            raise PatternError(f"the base mesh is not usable: {exc.reason}") from exc
        self.fan = fans["fan"]
        self.fan_off = fans["offsets"]
        self.fan_step = fans["step"]
        self.v_boundary = fans["boundary"]
        self.v_incoming = fans["incoming"]
        self.v_nfaces = np.diff(self.fan_off)
        self.v_used = self.v_nfaces > 0
        self.v_interior = self.v_used & ~self.v_boundary
        low = np.flatnonzero(self.v_interior & (self.v_nfaces < 3))
        if len(low):  # a doublet (two faces sharing two consecutive edges): a 2-corner tile
            raise PatternError(
                f"the base mesh has {len(low)} interior vertices with fewer than 3 faces (first: "
                f"vertex {int(low[0])}); pattern tiles need >= 3 (polypat base dissolves them)"
            )
        e0 = self.edges[self.ce, 0]
        self.end_o = 2 * self.ce + (self.orig != e0)
        self.end_t = 2 * self.ce + (self.tgt != e0)

    def with_points(self, P: np.ndarray) -> "Topology":
        """The same base with other vertex positions (an attribute space, e.g. uv).

        Geometry is recomputed from ``P``; decisions taken on the real geometry (which
        boundary corners are convex) are kept, so the result has the same connectivity.
        """
        self.v_angle_sum  # computed on the real geometry before copying
        t = copy.copy(self)
        for key in ("centroids", "midpoints", "face_normals", "edge_normals"):
            t.__dict__.pop(key, None)
        t.mesh = self.mesh.with_vertices(P)
        t.V = t.mesh.vertices
        return t

    # ------------------------------------------------------------- counts
    @property
    def n_interior_edges(self) -> int:
        return int(self.e_interior.sum())

    @property
    def n_interior_vertices(self) -> int:
        return int(self.v_interior.sum())

    @cached_property
    def n_components(self) -> int:
        return self.mesh.n_components

    # ------------------------------------------------------------- geometry
    @cached_property
    def centroids(self) -> np.ndarray:
        return self.mesh.face_centroids

    @cached_property
    def midpoints(self) -> np.ndarray:
        return 0.5 * (self.V[self.edges[:, 0]] + self.V[self.edges[:, 1]])

    @cached_property
    def face_normals(self) -> np.ndarray:
        return self.mesh.face_normals

    @cached_property
    def edge_normals(self) -> np.ndarray:
        """(E, 3) unit mean normal of the (one or two) faces of each edge."""
        acc = np.zeros((self.nE, 3))
        np.add.at(acc, self.ce, self.face_normals[self.cf])
        nrm = np.linalg.norm(acc, axis=1, keepdims=True)
        return np.divide(acc, nrm, out=np.zeros_like(acc), where=nrm > 0)

    @cached_property
    def v_angle_sum(self) -> np.ndarray:
        """(n,) sum of the base faces' corner angles at each vertex (2 pi inside a flat mesh)."""
        a = self.V[self.orig[self.prv]] - self.V[self.orig]
        b = self.V[self.tgt] - self.V[self.orig]
        ang = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), (a * b).sum(axis=1))
        return np.bincount(self.orig, weights=ang, minlength=self.nV)

    @cached_property
    def end_flag(self) -> np.ndarray:
        """(2E,) provenance flag of each edge end (see the module docstring)."""
        tag = np.full(2 * self.nE, -1, dtype=np.int64)
        tag[self.end_o] = 2 * np.arange(self.H, dtype=np.int64)
        missing = tag[self.end_t] < 0
        tag[self.end_t[missing]] = 2 * self.nxt[missing] + 1
        return tag

    def edge_mean(self, per_face: np.ndarray) -> np.ndarray:
        """Per-edge mean of a per-face quantity over the edge's faces."""
        per_face = np.asarray(per_face, dtype=float)
        shape = (self.nE,) + per_face.shape[1:]
        acc = np.zeros(shape)
        np.add.at(acc, self.ce, per_face[self.cf])
        cnt = np.bincount(self.ce, minlength=self.nE).reshape((-1,) + (1,) * (per_face.ndim - 1))
        return acc / cnt
