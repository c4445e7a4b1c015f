"""The base kinds (tri / quad / hex), their regular cells and the checked size of a base."""

from __future__ import annotations


import numpy as np

from .. import _args, lattice
from ..errors import ConfigError
from ..mesh import PolyMesh


KINDS = lattice.KINDS


_SQ3 = np.sqrt(3.0)


#: regular face degree and interior vertex valence per kind
REGULAR = {"tri": (3, 6), "quad": (4, 4), "hex": (6, 3)}


#: largest base :func:`mesh_base` makes (remeshers need ~5 kB per face; 2M faces ~ 10 GB)
MAX_MESH_BASE_FACES = 2_000_000


#: face area of a regular cell with unit edge
_CELL_AREA = {"tri": _SQ3 / 4, "quad": 1.0, "hex": 1.5 * _SQ3}


#: what to do when a remeshing package is missing (both are core dependencies)
REMESH_HINT = (
    "it is a polypat dependency: reinstall polypat (pip install -e . or pip install polypat)"
)


def _check_curvature_kind(curvature: bool, kind: str) -> None:
    """Curvature alignment on a mesh is for quad bases (a ConfigError otherwise)."""
    if curvature and kind != "quad":
        raise ConfigError(
            "curvature alignment on a mesh makes quad bases (a 4-fold field can follow both "
            "principal directions); ask for kind 'quad'"
        )


def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise ConfigError(f"unknown base kind {kind!r}; choose one of {', '.join(KINDS)}")


# ------------------------------------------------------- triangle meshes
def _area(mesh: PolyMesh) -> float:
    return float(mesh.face_areas.sum())


def _size(edge_length, faces) -> tuple[float | None, int | None]:
    """The checked size arguments of a base: at most one of a positive edge length and a face count >= 1.

    Raises
    ------
    ConfigError
        Both given, or one that is no positive number (``faces``: no integer >= 1), naming it.
    """
    if edge_length is not None and faces is not None:
        raise ConfigError("give either edge_length or faces, not both")
    if edge_length is not None:
        edge_length = _args.number(edge_length, "edge_length", ConfigError, positive=True)
    if faces is not None:
        faces = _args.integer(faces, "faces", ConfigError, minimum=1)
    return edge_length, faces


def _target_length(mesh: PolyMesh, kind: str, edge_length, faces) -> float:
    edge_length, faces = _size(edge_length, faces)
    if edge_length is None:
        edge_length = float(np.sqrt(_area(mesh) / ((faces or 500) * _CELL_AREA[kind])))
    L = edge_length
    n_est = _area(mesh) / (L * L * _CELL_AREA[kind])
    if n_est > MAX_MESH_BASE_FACES:
        raise ConfigError(
            f"edge length {L:g} asks for about {n_est:,.0f} {kind} faces on this surface "
            f"(area {_area(mesh):g}); at most {MAX_MESH_BASE_FACES:,} are made: use a larger edge length"
        )
    extent = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0))) if mesh.n_vertices else 0.0
    if L > extent:
        raise ConfigError(
            f"edge length {L:g} exceeds the surface's extent ({extent:g}, its bounding box diagonal)"
        )
    return L
