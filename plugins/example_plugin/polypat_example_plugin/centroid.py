"""Centroid subdivision (Conway's kis): each k-gon becomes k triangles around its centroid."""

from __future__ import annotations

import numpy as np

from polypat import PolyMesh

# provenance codes of polypat.provenance.SOURCE_KINDS ("vertex", "edge", "face", "corner", "flag")
_VERTEX, _FACE, _CORNER = 0, 2, 3


class CentroidSubdivision:
    """The ``example-centroid-subdivision`` pattern operator.

    Parameters
    ----------
    height : float
        Offset of the new centroid vertices along the face normal, in units of
        the mesh's mean edge length (0: in the face's vertex average).
    """

    def __init__(self, height: float = 0.0):
        self.height = float(height)

    def apply(self, base: PolyMesh, **options) -> PolyMesh:
        """The subdivided mesh, with every vertex and face tagged by its source in ``base``."""
        height = float(options.get("height", self.height))
        n, m = base.n_vertices, base.n_faces
        centers = base.face_centroids + height * base.mean_edge_length * base.face_normals
        V = np.vstack([base.vertices, centers])
        # corner c of face f -> triangle (v_c, v_next(c), centroid_f), orientation kept
        tris = np.stack([base.face_indices, base.halfedge_target, n + base.corner_face], axis=1)
        kinds = {3: "tri", 4: "quad", 6: "hex"}
        degrees = set(np.unique(base.face_counts).tolist())
        base_kind = kinds[degrees.pop()] if len(degrees) == 1 and degrees <= set(kinds) else "mixed"
        return PolyMesh(
            V,
            tris,
            vertex_data={
                "polypat:source_kind": np.r_[np.full(n, _VERTEX), np.full(m, _FACE)].astype(
                    np.int8
                ),
                "polypat:source_index": np.r_[np.arange(n), np.arange(m)].astype(np.int64),
            },
            face_data={
                "polypat:source_kind": np.full(base.n_corners, _CORNER, dtype=np.int8),
                "polypat:source_index": np.arange(base.n_corners, dtype=np.int64),
                "polypat:tile_type": np.full(base.n_corners, "corner-triangle"),
            },
            name=f"{base.name or 'base'}_kis",
            metadata={
                "pattern": {"tri": "3.12.12*", "quad": "4.8.8*", "hex": "3.3.3.3.3.3"}.get(
                    base_kind, "kis"
                ),
                "operator": "example-centroid-subdivision",
                "base_kind": base_kind,
            },
        )
