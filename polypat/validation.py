"""Mesh validation and safe repair.

:func:`validate` returns a :class:`ValidationReport` listing every
:class:`Finding` with the offending element indices. Errors make a mesh unusable
for polypat (bad indices, non-manifold, non-finite); warnings are worth knowing
(unused vertices, zero-area faces) and :func:`repair` fixes the safe ones.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components

from .errors import MeshError

if TYPE_CHECKING:
    from .mesh import PolyMesh

__all__ = [
    "Finding",
    "ValidationReport",
    "validate",
    "repair",
    "drop_degenerate",
    "weld",
    "FINDING_CODES",
]

#: code -> (severity, description)
FINDING_CODES = {
    "empty": ("error", "mesh has no faces"),
    "index-out-of-range": ("error", "face refers to a vertex index that does not exist"),
    "degenerate-face": ("error", "face has fewer than 3 corners"),
    "repeated-vertex": ("error", "face visits the same vertex twice"),
    "duplicate-face": ("error", "face with the same vertices as an earlier face"),
    "non-finite": ("error", "vertex coordinate is NaN or infinite"),
    "non-manifold-edge": ("error", "edge shared by more than two faces"),
    "non-manifold-vertex": ("error", "vertex whose faces do not form a single fan"),
    "inconsistent-orientation": ("error", "two faces traverse a shared edge in the same direction"),
    "zero-area-face": ("warning", "face with (near) zero area"),
    "unused-vertex": ("warning", "vertex referenced by no face"),
    "coincident-vertex": (
        "warning",
        "vertex at exactly the position of an earlier one (not welded: "
        "the faces there do not share it; repair welds it)",
    ),
}


@dataclass(frozen=True)
class Finding:
    """One kind of problem and where it occurs."""

    code: str
    severity: str
    message: str
    indices: np.ndarray = field(repr=False)
    element: str = "face"

    @property
    def count(self) -> int:
        return int(len(self.indices))

    def summary(self, max_indices: int = 5) -> str:
        idx = ", ".join(str(int(i)) for i in self.indices[:max_indices])
        more = f", ... ({self.count} in all)" if self.count > max_indices else ""
        return f"{self.message} ({self.element} {idx}{more})" if self.count else self.message

    def to_dict(self, max_indices: int = 100) -> dict:
        return {
            "code": self.code,
            "severity": self.severity,
            "message": self.message,
            "element": self.element,
            "count": self.count,
            "indices": [int(i) for i in self.indices[:max_indices]],
        }


@dataclass
class ValidationReport:
    """Result of :func:`validate`."""

    findings: list[Finding]

    @property
    def errors(self) -> list[Finding]:
        return [f for f in self.findings if f.severity == "error"]

    @property
    def warnings(self) -> list[Finding]:
        return [f for f in self.findings if f.severity == "warning"]

    @property
    def ok(self) -> bool:
        """True if there are no errors (warnings allowed)."""
        return not self.errors

    def codes(self) -> set[str]:
        return {f.code for f in self.findings}

    def __getitem__(self, code: str) -> Finding:
        for f in self.findings:
            if f.code == code:
                return f
        raise KeyError(code)

    def __contains__(self, code: str) -> bool:
        return code in self.codes()

    def summary(self, max_findings: int = 3) -> str:
        """One line naming the first problems."""
        items = self.errors or self.warnings
        if not items:
            return "valid"
        text = "; ".join(f.summary() for f in items[:max_findings])
        if len(items) > max_findings:
            text += f"; and {len(items) - max_findings} more"
        return text

    def raise_if_invalid(self, path=None) -> None:
        """Raise :class:`~polypat.errors.MeshError` naming the first problems."""
        if not self.ok:
            raise MeshError("invalid mesh: " + self.summary(), path=path)

    def to_dict(self) -> dict:
        return {"ok": self.ok, "findings": [f.to_dict() for f in self.findings]}


def _finding(code: str, indices, element: str = "face") -> Finding:
    sev, msg = FINDING_CODES[code]
    return Finding(code, sev, msg, np.asarray(indices, dtype=np.int64).ravel(), element)


def _is_polymesh(mesh: object) -> bool:
    """Whether ``mesh`` is a :class:`~polypat.mesh.PolyMesh` (or a subclass), without importing
    :mod:`polypat.mesh`, which imports this module."""
    return any(
        c.__module__ == "polypat.mesh" and c.__name__ == "PolyMesh" for c in type(mesh).__mro__
    )


def validate(mesh: PolyMesh, *, area_tol: float = 1e-12) -> ValidationReport:
    """Check ``mesh`` for every problem in :data:`FINDING_CODES`.

    Parameters
    ----------
    mesh : PolyMesh
    area_tol : float
        Faces with area below ``area_tol * mean_edge_length**2`` are zero-area.

    Returns
    -------
    ValidationReport

    Raises
    ------
    MeshError
        ``mesh`` is no :class:`~polypat.mesh.PolyMesh`.
    """
    if not _is_polymesh(mesh):
        raise MeshError(f"validate needs a PolyMesh, got {type(mesh).__name__}")
    findings: list[Finding] = []
    n = mesh.n_vertices
    if mesh.n_faces == 0:
        findings.append(_finding("empty", [], "mesh"))
    V = mesh.vertices
    bad_v = np.flatnonzero(~np.all(np.isfinite(V), axis=1))
    if bad_v.size:
        findings.append(_finding("non-finite", bad_v, "vertex"))
    flat = mesh.face_indices
    cf = mesh.corner_face
    oob = (flat < 0) | (flat >= n)
    if oob.any():
        findings.append(_finding("index-out-of-range", np.unique(cf[oob])))
        # topology below needs valid indices: stop here
        return ValidationReport(findings)
    small = np.flatnonzero(mesh.face_counts < 3)
    if small.size:
        findings.append(_finding("degenerate-face", small))
    # repeated vertex within a face: sort (face, vertex) keys and look for equal neighbours
    key = cf * max(n, 1) + flat
    order = np.argsort(key, kind="stable")
    dup = np.flatnonzero(np.diff(key[order]) == 0)
    if dup.size:
        findings.append(_finding("repeated-vertex", np.unique(cf[order[dup]])))
    if small.size or dup.size:
        return ValidationReport(findings)  # edge topology is meaningless for such faces

    dup_f = _duplicate_faces(mesh)
    if dup_f.size:
        findings.append(_finding("duplicate-face", dup_f))
    efc = mesh.edge_face_count
    nm_e = np.flatnonzero(efc > 2)
    if nm_e.size:
        findings.append(_finding("non-manifold-edge", nm_e, "edge"))

    # orientation: the two halfedges of a manifold edge must run in opposite directions
    eh = mesh.edge_halfedges
    two = np.flatnonzero(efc == 2)
    if two.size:
        h0, h1 = eh[two, 0], eh[two, 1]
        same = mesh.halfedge_origin[h0] == mesh.halfedge_origin[h1]
        if same.any():
            findings.append(_finding("inconsistent-orientation", two[same], "edge"))

    # non-manifold vertices: corners at a vertex linked through shared edges form one fan
    H = mesh.n_corners
    if H:
        he = mesh.halfedge_edge
        e_in = he[mesh.prev_corner]
        E = mesh.n_edges
        # node ids: corners 0..H-1 and (vertex, edge) incidences H + e*2 + side
        edges = mesh.edges
        side_out = (edges[he, 1] == flat).astype(np.int64)
        side_in = (edges[e_in, 1] == flat).astype(np.int64)
        rows = np.r_[np.arange(H), np.arange(H)]
        cols = np.r_[H + he * 2 + side_out, H + e_in * 2 + side_in]
        G = sp.coo_matrix((np.ones(2 * H), (rows, cols)), shape=(H + 2 * E, H + 2 * E))
        _, lab = connected_components(G, directed=False)
        pair = np.unique(flat * (H + 2 * E) + lab[:H])
        fans = np.bincount(pair // (H + 2 * E), minlength=n)
        nm_v = np.flatnonzero(fans > 1)
        if nm_v.size:
            findings.append(_finding("non-manifold-vertex", nm_v, "vertex"))

    if mesh.n_faces and bad_v.size == 0:
        scale = mesh.mean_edge_length
        za = np.flatnonzero(mesh.face_areas <= area_tol * max(scale, np.finfo(float).tiny) ** 2)
        if za.size:
            findings.append(_finding("zero-area-face", za))
    unused = np.flatnonzero(mesh.vertex_face_count == 0)
    if unused.size:
        findings.append(_finding("unused-vertex", unused, "vertex"))
    if bad_v.size == 0:
        again = np.flatnonzero(_first_at_position(V) != np.arange(n))
        if again.size:
            findings.append(_finding("coincident-vertex", again, "vertex"))
    return ValidationReport(findings)


def _first_at_position(V: np.ndarray) -> np.ndarray:
    """For every vertex, the first vertex at exactly its position (itself if none is earlier)."""
    if not len(V):
        return np.zeros(0, dtype=np.int64)
    _, first, inverse = np.unique(V, axis=0, return_index=True, return_inverse=True)
    return first[inverse.reshape(-1)]


def weld(mesh):
    """Merge the vertices at exactly the same position (a "triangle soup" export, where every
    face lists its own copies of its corners).

    Returns
    -------
    mesh : PolyMesh
        ``mesh`` itself when no two vertices coincide, else a copy in which every face refers to
        the first vertex at each position (vertex order and attributes of the kept vertices
        unchanged). Faces that then repeat a vertex are left to :func:`drop_degenerate`.
    merged : int
        The vertices merged away.
    """
    V, flat = mesh.vertices, mesh.face_indices
    if (
        not len(V)
        or not np.all(np.isfinite(V))
        or (flat.size and (flat.min() < 0 or flat.max() >= len(V)))
    ):
        return mesh, 0
    first = _first_at_position(V)
    keep = first == np.arange(len(V))
    if keep.all():
        return mesh, 0
    new_index = np.cumsum(keep) - 1
    out = mesh.copy(
        vertices=V[keep],
        face_indices=new_index[first[flat]],
        vertex_data={k: v[keep] for k, v in mesh.vertex_data.items()},
    )
    return out, int(np.count_nonzero(~keep))


def _duplicate_faces(mesh) -> np.ndarray:
    """Faces whose vertex set equals that of an earlier face (any rotation or orientation)."""
    out = []
    for k in np.unique(mesh.face_counts):
        faces = np.flatnonzero(mesh.face_counts == k)
        if len(faces) < 2:
            continue
        rows = np.sort(mesh.face_indices[mesh.face_offsets[faces][:, None] + np.arange(k)], axis=1)
        _, first = np.unique(rows, axis=0, return_index=True)
        keep = np.zeros(len(faces), dtype=bool)
        keep[first] = True
        out.append(faces[~keep])
    return np.sort(np.concatenate(out)) if out else np.zeros(0, dtype=np.int64)


def drop_degenerate(mesh):
    """Remove what carries no surface: repeated corners and duplicate faces.

    A corner equal to the next one in its face (``[a, b, b, c]``, a common
    export artefact) is removed; faces then left with fewer than 3 corners
    (``[a, b, a]``, ``[a, a, a]``, or with fewer from the start) and faces with the same vertex set as an
    earlier face (duplicates, in either orientation) are dropped. A vertex
    repeated with others between (a figure-eight polygon) is left as it is.

    Parameters
    ----------
    mesh : PolyMesh
        With valid vertex indices.

    Returns
    -------
    mesh : PolyMesh
        ``mesh`` itself when nothing was removed, else a copy (vertex indices
        unchanged; face and corner attributes follow their faces and corners).
    dropped : dict
        ``{"repeated_corners": n, "collapsed_faces": n, "duplicate_faces": n}``: the corners
        removed from faces that stay, the faces dropped for fewer than 3 corners, the
        duplicates dropped.
    """
    flat, cf = mesh.face_indices, mesh.corner_face
    keep_c = flat != flat[mesh.next_corner]
    counts = np.bincount(cf[keep_c], minlength=mesh.n_faces)
    keep_f = counts >= 3
    keep_c &= keep_f[cf]
    out = mesh if keep_c.all() else _keep(mesh, keep_f, keep_c, counts[keep_f])
    dup = _duplicate_faces(out)
    if dup.size:
        keep = np.ones(out.n_faces, dtype=bool)
        keep[dup] = False
        out = _keep(out, keep, keep[out.corner_face], out.face_counts[keep])
    collapsed = int(np.count_nonzero(~keep_f))
    repeated = int(np.count_nonzero((flat == flat[mesh.next_corner]) & keep_f[cf]))  # in faces kept
    return out, {
        "repeated_corners": repeated,
        "collapsed_faces": collapsed,
        "duplicate_faces": int(dup.size),
    }


def _keep(mesh, faces: np.ndarray, corners: np.ndarray, counts: np.ndarray):
    """``mesh`` with the selected faces and corners (boolean masks; ``counts``: the new degrees)."""
    return mesh.copy(
        face_counts=counts,
        face_indices=mesh.face_indices[corners],
        face_data={k: v[faces] for k, v in mesh.face_data.items()},
        corner_data={k: v[corners] for k, v in mesh.corner_data.items()},
    )


def _orientation_flips(mesh) -> np.ndarray:
    """Per face: True if it must be flipped so each component is consistently oriented.

    A spanning forest of the face-adjacency graph (breadth-first from each
    component's first face) fixes every face's orientation relative to its root;
    the parity to the root is found by pointer jumping (vectorized, O(m log m)).
    Each component then keeps the orientation most of its faces already have.
    """
    efc = mesh.edge_face_count
    two = np.flatnonzero(efc == 2)
    eh = mesh.edge_halfedges[two]
    f0 = mesh.corner_face[eh[:, 0]]
    f1 = mesh.corner_face[eh[:, 1]]
    same = (mesh.halfedge_origin[eh[:, 0]] == mesh.halfedge_origin[eh[:, 1]]).astype(np.int64)
    m = mesh.n_faces
    # one relation per face pair (two faces may share several edges)
    _, first = np.unique(np.minimum(f0, f1) * m + np.maximum(f0, f1), return_index=True)
    f0, f1, same = f0[first], f1[first], same[first]
    rel = sp.coo_matrix(
        (np.r_[same, same] + 1, (np.r_[f0, f1], np.r_[f1, f0])), shape=(m, m)
    ).tocsr()
    n_comp, label = connected_components(rel, directed=False)
    roots = np.zeros(n_comp, dtype=np.int64)
    roots[label[::-1]] = np.arange(m)[::-1]  # first face of each component
    # one breadth-first search for all components: a virtual node m linked to every root
    aug = sp.coo_matrix(
        (
            np.r_[rel.tocoo().data, np.ones(2 * n_comp)],
            (
                np.r_[rel.tocoo().row, np.full(n_comp, m), roots],
                np.r_[rel.tocoo().col, roots, np.full(n_comp, m)],
            ),
        ),
        shape=(m + 1, m + 1),
    ).tocsr()
    _, pred = breadth_first_order(aug, m, directed=False, return_predecessors=True)
    parent = pred[:m].astype(np.int64)
    parent[roots] = roots
    kids = np.flatnonzero(parent != np.arange(m))
    parity = np.zeros(m, dtype=bool)
    parity[kids] = np.asarray(rel[parent[kids], kids]).ravel() == 2  # 2: same direction -> flip
    anc = parent.copy()
    while np.any(anc[anc] != anc):  # pointer jumping: parity relative to the root
        parity = parity ^ parity[anc]  # the root's own parity is False
        anc = anc[anc]
    # keep the majority orientation of each component
    flips = np.bincount(label, weights=parity.astype(float), minlength=n_comp)
    sizes = np.bincount(label, minlength=n_comp)
    invert = flips > sizes / 2
    return parity ^ invert[label]


def repair(
    mesh: PolyMesh,
    *,
    remove_unused: bool = True,
    orient: bool = True,
    degenerate: bool = True,
    weld_vertices: bool = True,
):
    """Return a repaired copy of ``mesh``.

    Only safe repairs are made: welding vertices at exactly the same position
    (``weld_vertices``, see :func:`weld`), removing repeated corners, collapsed and
    duplicate faces (``degenerate``, see :func:`drop_degenerate`), removing unused
    vertices and re-orienting faces so that each connected component is
    consistently oriented (the first face of each component keeps its
    orientation). Non-manifold meshes cannot be re-oriented and raise
    :class:`~polypat.errors.MeshError`.
    """
    if weld_vertices:
        mesh, _ = weld(mesh)
    if degenerate and not np.any((mesh.face_indices < 0) | (mesh.face_indices >= mesh.n_vertices)):
        mesh, _ = drop_degenerate(mesh)
    report = validate(mesh)
    fatal = [f for f in report.errors if f.code != "inconsistent-orientation"]
    if fatal:
        raise MeshError("cannot repair: " + "; ".join(f.summary() for f in fatal))
    out = mesh
    if orient and "inconsistent-orientation" in report:
        flip = _orientation_flips(out)
        out = out.flipped(np.flatnonzero(flip))
        if "inconsistent-orientation" in validate(out):
            raise MeshError("cannot orient consistently: the surface is non-orientable")
    if remove_unused and "unused-vertex" in report:
        used = np.zeros(out.n_vertices, dtype=bool)
        used[out.face_indices] = True
        remap = np.cumsum(used) - 1
        out = out.copy(
            vertices=out.vertices[used],
            face_indices=remap[out.face_indices],
            vertex_data={k: v[used] for k, v in out.vertex_data.items()},
        )
    return out
