"""Provenance tags: where every pattern vertex and face came from.

Pattern operators tag their output so that strip decompositions and symmetry
pairs can be derived from the base mesh's structure. The tags live in the
mesh's attribute dicts under fixed keys (and therefore round-trip through USD
as primvars):

``vertex_data["polypat:source_kind"]``, ``face_data["polypat:source_kind"]``
    int8 code of the base element kind, see :data:`SOURCE_KINDS`.
``vertex_data["polypat:source_index"]``, ``face_data["polypat:source_index"]``
    int64 index of that element in the base mesh:

    ========  ===========================================================
    vertex    base vertex index
    edge      index into ``base.edges``
    face      base face index
    corner    base corner (= halfedge) index, a position in ``base.face_indices``
    flag      ``2 * corner + side``: the flag (face, edge, vertex) at that
              corner, side 0 towards the next corner's edge, 1 towards the
              previous corner's edge
    ========  ===========================================================

``face_data["polypat:tile_type"]``
    str, the tile type (e.g. ``"face-hexagon"``, ``"edge-quad"``,
    ``"vertex-triangle"``), see :func:`tile_type_name`. Written to USD as a
    ``UsdGeom.Subset`` family ``polypat:tileType`` as well. Partial tiles along
    an open boundary that a pattern operator closed through the base boundary
    (``boundary='close'``) carry the prefix :data:`BOUNDARY_TILE_PREFIX`
    (``"boundary-vertex-quad"``), so they never mix with the regular interior tiles.

Points on a base edge near one of its ends (truncate, gyro) are tagged as the
flag ``2 * c`` of the halfedge ``c`` leaving that end along the edge, or, on a
boundary edge without such a halfedge, ``2 * next(c) + 1`` for the halfedge
``c`` arriving there: either way the flag's vertex and edge are that end.

``metadata["pattern"]``, ``metadata["operator"]``, ``metadata["base_kind"]``
    the pattern name (``"3.4.6.4"``), the operator (``"expand"``) and the
    base mesh kind (``"hex"``).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "SOURCE_KINDS",
    "KIND_CODE",
    "SOURCE_KIND",
    "SOURCE_INDEX",
    "TILE_TYPE",
    "STRIP",
    "SYMMETRY",
    "tag",
    "source",
    "tile_type_name",
    "POLYGON_NAMES",
    "BOUNDARY_TILE_PREFIX",
]

#: base element kinds, in code order
SOURCE_KINDS = ("vertex", "edge", "face", "corner", "flag")
#: kind name -> int8 code
KIND_CODE = {k: i for i, k in enumerate(SOURCE_KINDS)}

SOURCE_KIND = "polypat:source_kind"
SOURCE_INDEX = "polypat:source_index"
TILE_TYPE = "polypat:tile_type"
#: per-face strip id (-1: in no strip), written by strip decompositions
STRIP = "polypat:strip"
#: face attribute: each panel's ID (``polypat panels``), as on site, e.g. ``B03-12``
PANEL_ID = "polypat:panel_id"
#: face attribute: each panel's shape type (int32; congruent panels share one)
PANEL_TYPE = "polypat:panel_type"
#: per-face symmetry kind assigned to the face's center (str, "" for none)
SYMMETRY = "polypat:symmetry"

#: tile type prefix of partial boundary tiles closed through the base boundary
BOUNDARY_TILE_PREFIX = "boundary-"

POLYGON_NAMES = {
    3: "triangle",
    4: "quad",
    5: "pentagon",
    6: "hexagon",
    7: "heptagon",
    8: "octagon",
    10: "decagon",
    12: "dodecagon",
    14: "tetradecagon",
}


def tile_type_name(source_kind: str, degree: int) -> str:
    """Tile type of a face made from a base element, e.g. ``("edge", 4) -> "edge-quad"``."""
    return f"{source_kind}-{POLYGON_NAMES.get(int(degree), f'{int(degree)}-gon')}"


def tag(data: dict, kind: str | np.ndarray, index: np.ndarray) -> None:
    """Store source kind (a name for all elements, or per-element codes) and index in ``data``."""
    index = np.asarray(index, dtype=np.int64)
    if isinstance(kind, str):
        codes = np.full(index.shape, KIND_CODE[kind], dtype=np.int8)
    else:
        codes = np.asarray(kind, dtype=np.int8)
    data[SOURCE_KIND] = codes
    data[SOURCE_INDEX] = index


def source(data: dict) -> tuple[np.ndarray, np.ndarray] | None:
    """The (kind codes, indices) stored by :func:`tag`, or None if untagged."""
    if SOURCE_KIND not in data or SOURCE_INDEX not in data:
        return None
    return np.asarray(data[SOURCE_KIND], dtype=np.int8), np.asarray(
        data[SOURCE_INDEX], dtype=np.int64
    )
