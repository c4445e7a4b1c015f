"""What a base reports: singularities, edge-length spread, self-intersections, coverage warnings."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..mesh import PolyMesh
from .kinds import REGULAR, _check_kind


# ---------------------------------------------------------------- reports
def singularities(mesh: PolyMesh, kind: str) -> dict[str, Any]:
    """Irregular faces and irregular interior vertices for a ``kind`` base.

    Returns
    -------
    dict
        ``faces`` (faces whose degree is not the kind's), ``vertices``
        (interior vertices whose valence is not the kind's), ``total`` and
        ``face_degrees`` / ``vertex_valences`` histograms of the irregular ones.
    """
    _check_kind(kind)
    fdeg, vval = REGULAR[kind]
    bad_f = mesh.face_counts != fdeg
    interior = ~mesh.boundary_vertex_mask
    used = mesh.vertex_face_count > 0
    bad_v = interior & used & (mesh.vertex_degree != vval)

    def hist(a):
        d, c = np.unique(a, return_counts=True)
        return {int(x): int(y) for x, y in zip(d, c)}

    return {
        "faces": int(bad_f.sum()),
        "vertices": int(bad_v.sum()),
        "total": int(bad_f.sum() + bad_v.sum()),
        "face_degrees": hist(mesh.face_counts[bad_f]),
        "vertex_valences": hist(mesh.vertex_degree[bad_v]),
    }


def base_report(mesh: PolyMesh, kind: str) -> dict[str, Any]:
    """Counts, edge-length statistics (mean, CV = std / mean, min, max), singularities and the faces
    not star-shaped about their barycenter (strongly non-convex: darts at a remeshed boundary's corners)."""
    from ..metrics import self_intersections

    el = mesh.edge_lengths
    mean = float(el.mean()) if len(el) else 0.0
    not_star = int(np.count_nonzero(self_intersections(mesh)[0])) if mesh.n_faces else 0
    return {
        "kind": kind,
        "vertices": mesh.n_vertices,
        "faces": mesh.n_faces,
        "edges": mesh.n_edges,
        "closed": bool(not mesh.boundary_edge_mask.any()),
        "euler_characteristic": mesh.euler_characteristic,
        "edge_length_mean": mean,
        "edge_length_cv": float(el.std() / mean) if mean > 0 else 0.0,
        "edge_length_min": float(el.min()) if len(el) else 0.0,
        "edge_length_max": float(el.max()) if len(el) else 0.0,
        "singularities": singularities(mesh, kind),
        "not_star_shaped_faces": not_star,
    }


def _uncovered_warning(uncovered: float, remedy: str = "") -> str:
    """The warning of a mesh base that leaves ``uncovered`` of its surface bare (``remedy``: what to try,
    a :class:`~polypat._spelling.Message` naming options)."""
    return (
        f"the base leaves {100 * uncovered:.0f} % of the surface's area uncovered (farther than half an edge "
        f"from it: its lattice ends inside the boundary; patterns keep less)"
    ) + remedy
