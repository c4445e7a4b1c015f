"""Symmetry configuration: centers, kinds and symmetric vertex pairs (paper sections 4 and 6).

A *symmetry configuration* says which vertex pairs ``(v_i, v_j)`` of a pattern
must be (affinely) symmetric about which *center* ``k``, and with which kind of
symmetry. The optimizer turns it into energy terms (Eqs. 5-8)::

    from polypat import symmetry, strips
    dec = strips.decompose(pattern, "canonical", reference=ref)
    cfg = symmetry.configure(pattern, "face", strips=dec)          # all even faces
    cfg = symmetry.configure(pattern, "face", element=12, strips=dec)  # one face, propagated
    configured = cfg.attach(pattern)            # metadata['symmetry'] (USD: PolypatSymmetryAPI)
    terms = cfg.energy_terms()                  # [("symmetry-axial", {...}), ...]

Kinds (registry kind ``"symmetry"``; the built-in generators live in
``polypat_plugins.symmetry``):

=========================  ==========  ===========================================
kind                        center      energy term
=========================  ==========  ===========================================
``vertex``                  vertex      ``symmetry-axial`` (Eq. 5)
``edge-midpoint``           edge        ``symmetry-axial`` (Eq. 5)
``face``                    face        ``symmetry-axial`` (Eq. 5)
``edge``                    edge        ``symmetry-reflective`` (Eq. 6)
``tangential-face`` ...     face ...    ``symmetry-tangential`` (Eqs. 7-8)
=========================  ==========  ===========================================

A generator object (``descriptor.factory()``) provides

``element`` (str)
    ``"vertex"``, ``"edge"`` or ``"face"``: the element type its centers index;
``centers(mesh, *, strips=None, element=None, tile_type=None) -> ndarray``
    the center element indices (vertices, edges or faces) the kind applies to;
    with ``element`` or ``tile_type`` the assignment is *propagated* over the
    mesh (see :func:`propagate`);
``pairs(mesh, centers, *, ring=True) -> (pairs (P, 2), local_center (P,))``
    the symmetric vertex pairs of each center over its neighbourhood (optional
    ``default_ring``: what :func:`configure` passes when not told, default True;
    ``default_euclidean`` (default False) and ``default_anchor`` (tangential-anchor options
    for open patterns, default None) likewise; generators
    with ``uses_strips = True`` get ``strips=`` too; ``strip_companion`` names a
    kind whose pairs :func:`configure` adds when strips are given);
``energy`` (str)
    the registry name of the energy term that enforces it.

Storage: ``mesh.metadata["symmetry"]`` holds the arrays the USD writer puts
under ``PolypatSymmetryAPI`` (``kinds``, ``centers``, ``center_kinds``,
``pairs``, ``pair_centers``, ``strip_ids``) plus JSON extras
(``center_elements``, ``euclidean``, ``strips``: the strip generator's name,
``anchor``); ``face_data["polypat:symmetry"]`` names
the kind of each face center ("" for none).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import provenance
from ._centers import ELEMENTS, center_vertices, element_count
from .analysis import survival
from .errors import ConfigError
from .mesh import PolyMesh, vertex_rings
from .reference import ReferenceSurface
from .registry import get_registry
from .strips import StripDecomposition, decompose
from .symmetry_generators import generator

__all__ = [
    "ELEMENTS",
    "SymmetryConfig",
    "configure",
    "combine",
    "from_mesh",
    "propagate",
    "edge_classes",
    "center_vertices",
    "generator",
    "suggest",
    "vertex_rings",
    "pair_defects",
    "OPEN_ANCHOR",
]


@dataclass
class SymmetryConfig:
    """Symmetry centers and their vertex pairs.

    Attributes
    ----------
    kinds : list of str
        Symmetry kinds used; ``center_kind`` indexes into it.
    center_kind : (K,) int64
    center_element : (K,) int64
        Center element type, index into :data:`ELEMENTS`.
    center_index : (K,) int64
        Vertex, edge or face index of each center.
    pairs : (P, 2) int64
        Symmetric vertex pairs.
    pair_center : (P,) int64
        Center of each pair.
    euclidean : bool
        Euclidean instead of affine symmetry (``n_k* = a_k`` in Eq. 5, ``r_k = n_bar_k`` in Eq. 6).
    strip_ids : (F,) int64 or None
        Per-face strip id of the decomposition the configuration was propagated along.
    strips : str or None
        The strip generator that made that decomposition (``StripDecomposition.method``, e.g.
        ``"canonical"``); None without one.
    anchor : dict or None
        Options of the ``tangential-anchor`` term that :meth:`energy_terms` adds (None: none),
        e.g. :data:`OPEN_ANCHOR`.
    """

    kinds: list = field(default_factory=list)
    center_kind: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    center_element: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    center_index: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    pair_center: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    euclidean: bool = False
    strip_ids: np.ndarray | None = None
    anchor: dict | None = None
    strips: str | None = None

    @property
    def n_centers(self) -> int:
        return int(len(self.center_index))

    @property
    def n_pairs(self) -> int:
        return int(len(self.pairs))

    def __repr__(self) -> str:  # the arrays are thousands of numbers: say what it is
        return (
            f"<SymmetryConfig {'+'.join(self.kinds) or 'empty'}: {self.n_centers} centers, {self.n_pairs} "
            f"pairs{', euclidean' if self.euclidean else ''}{', anchored' if self.anchor else ''}"
            f"{', along ' + self.strips + ' strips' if self.strips else ''}>"
        )

    def center_points(self, mesh: PolyMesh) -> np.ndarray:
        """(K, 3) center positions on ``mesh``."""
        idx, w = center_vertices(mesh, self.center_element, self.center_index)
        return np.einsum("km,kmd->kd", w, mesh.vertices[idx])

    def select(self, kinds) -> "SymmetryConfig":
        """The sub-configuration of the given kind names (centers renumbered)."""
        kinds = [kinds] if isinstance(kinds, str) else list(kinds)
        keep_k = np.isin(
            np.asarray(self.kinds, dtype=object)[self.center_kind]
            if self.n_centers
            else np.zeros(0, object),
            kinds,
        )
        new_id = np.full(self.n_centers, -1, dtype=np.int64)
        new_id[keep_k] = np.arange(int(keep_k.sum()))
        keep_p = keep_k[self.pair_center] if self.n_pairs else np.zeros(0, bool)
        kind_list = [k for k in self.kinds if k in kinds]
        remap = np.array(
            [kind_list.index(k) if k in kind_list else -1 for k in self.kinds], dtype=np.int64
        )
        return SymmetryConfig(
            kinds=kind_list,
            center_kind=remap[self.center_kind[keep_k]] if keep_k.any() else np.zeros(0, np.int64),
            center_element=self.center_element[keep_k],
            center_index=self.center_index[keep_k],
            pairs=self.pairs[keep_p],
            pair_center=new_id[self.pair_center[keep_p]],
            euclidean=self.euclidean,
            strip_ids=self.strip_ids,
            anchor=self.anchor,
            strips=self.strips,
        )

    def energy_terms(self, *, anchor: bool = True) -> list[tuple[str, dict]]:
        """``[(energy term name, options), ...]`` enforcing this configuration (for ``optimize(terms=...)``).

        With ``anchor`` (default) and a configuration whose :attr:`anchor` is set (see
        :func:`configure`), the ``tangential-anchor`` term comes last.
        """
        by_term: dict[str, list[str]] = {}
        for k in self.kinds:
            gen = generator(k)
            by_term.setdefault(gen.energy, []).append(k)
        out = []
        for term, kinds in by_term.items():
            out.append((term, {"config": self.select(kinds)}))
        if anchor and self.anchor is not None and self.n_pairs:
            out.append(("tangential-anchor", dict(self.anchor)))
        return out

    def to_metadata(self, mesh: PolyMesh) -> dict:
        """The ``metadata['symmetry']`` dict (USD ``PolypatSymmetryAPI`` arrays + JSON extras)."""
        md = {
            "kinds": list(self.kinds),
            "centers": self.center_points(mesh),
            "center_kinds": self.center_kind.astype(np.int64),
            "pairs": self.pairs.astype(np.int64).reshape(-1, 2),
            "pair_centers": self.pair_center.astype(np.int64),
            "center_elements": [
                [ELEMENTS[int(e)], int(i)] for e, i in zip(self.center_element, self.center_index)
            ],
            "euclidean": bool(self.euclidean),
        }
        if self.strip_ids is not None:
            md["strip_ids"] = np.asarray(self.strip_ids, dtype=np.int64)
            if self.strips:
                md["strips"] = str(self.strips)
        if self.anchor is not None:
            md["anchor"] = dict(self.anchor)
        return md

    def attach(self, mesh: PolyMesh) -> PolyMesh:
        """A copy of ``mesh`` carrying this configuration (metadata and per-face kind).

        Raises
        ------
        ConfigError
            ``mesh`` is not the pattern the configuration was made for (its pairs, centers or
            strip ids point past its vertices, elements or faces).
        """
        if not isinstance(mesh, PolyMesh):
            raise ConfigError(f"attach needs a PolyMesh pattern, got {type(mesh).__name__}")
        self._check_fits(mesh)
        out = mesh.with_vertices(mesh.vertices)
        out.metadata["symmetry"] = self.to_metadata(mesh)
        face_kind = np.full(mesh.n_faces, "", dtype=object)
        fs = self.center_element == 2
        if fs.any():
            face_kind[self.center_index[fs]] = np.asarray(self.kinds, dtype=object)[
                self.center_kind[fs]
            ]
        out.face_data[provenance.SYMMETRY] = face_kind.astype(str)
        if self.strip_ids is not None:
            out.face_data[provenance.STRIP] = np.asarray(self.strip_ids, dtype=np.int64)
        return out

    def _check_fits(self, mesh: PolyMesh) -> None:
        sizes = (mesh.n_vertices, mesh.n_edges, mesh.n_faces)
        if self.n_pairs and int(np.max(self.pairs)) >= mesh.n_vertices:
            raise ConfigError(
                f"this symmetry configuration pairs vertex {int(np.max(self.pairs))}, but the pattern has "
                f"{mesh.n_vertices} vertices: it was made for another mesh (symmetry.configure(this one))"
            )
        for el, name in enumerate(ELEMENTS):
            sel = self.center_element == el
            if sel.any() and int(self.center_index[sel].max()) >= sizes[el]:
                raise ConfigError(
                    f"this symmetry configuration has a center at {name} {int(self.center_index[sel].max())}, "
                    f"but the pattern has {sizes[el]} {name}s: it was made for another mesh"
                )
        if self.strip_ids is not None and len(self.strip_ids) != mesh.n_faces:
            raise ConfigError(
                f"this symmetry configuration's strip ids cover {len(self.strip_ids)} faces, but the "
                f"pattern has {mesh.n_faces}: it was made for another mesh"
            )

    def summary(self) -> dict:
        per = {}
        for i, k in enumerate(self.kinds):
            ck = self.center_kind == i
            per[k] = {
                "centers": int(ck.sum()),
                "pairs": int(np.isin(self.pair_center, np.flatnonzero(ck)).sum()),
            }
        return {
            "kinds": per,
            "centers": self.n_centers,
            "pairs": self.n_pairs,
            "euclidean": self.euclidean,
        }


#: metadata['symmetry'] key -> the USD attribute it is stored in (PolypatSymmetryAPI), for messages
_STORED_AS = {
    "kinds": "polypat:symmetry:kinds",
    "center_kinds": "polypat:symmetry:centerKinds",
    "pairs": "polypat:symmetry:pairs",
    "pair_centers": "polypat:symmetry:pairCenters",
    "strip_ids": "polypat:symmetry:stripIds",
    "center_elements": "center_elements (polypat:metadata)",
}


def _invalid(message: str) -> ConfigError:
    return ConfigError(f"invalid symmetry configuration (PolypatSymmetryAPI): {message}")


def _check_indices(values: np.ndarray, key: str, bound: int, what: str) -> None:
    """Every value of ``values`` must be in ``[0, bound)``."""
    bad = np.flatnonzero((values < 0) | (values >= bound))
    if bad.size:
        raise _invalid(
            f"{_STORED_AS[key]}[{int(bad[0])}] = {int(values[bad[0]])} is not {what} "
            f"(0 .. {bound - 1}; {bad.size} such value{'s' if bad.size > 1 else ''})"
        )


def _check_lengths(key: str, n: int, other: str, m: int) -> None:
    if n != m:
        raise _invalid(f"{_STORED_AS[key]} has {n} values but {other} has {m}; edit them together")


def from_mesh(mesh: PolyMesh) -> SymmetryConfig | None:
    """The configuration stored in ``mesh.metadata['symmetry']`` (e.g. read from USD), or None.

    Raises
    ------
    ConfigError
        When the stored arrays do not fit together or the mesh (as after an edit by another
        tool): lengths that differ, indices out of range, a kind whose centers are of another
        element type; the message names the USD attribute.
    """
    md = mesh.metadata.get("symmetry")
    if not md or "pairs" not in md:
        return None
    pairs = np.asarray(md.get("pairs", []), dtype=np.int64).reshape(-1, 2)
    pc = np.asarray(md.get("pair_centers", []), dtype=np.int64).ravel()
    ck = np.asarray(md.get("center_kinds", []), dtype=np.int64).ravel()
    kinds = [str(k) for k in md.get("kinds", [])]
    elems = md.get("center_elements")
    if elems is None:
        raise _invalid(
            "no center_elements in polypat:metadata: cannot tell which vertices form each center "
            "(write the configuration with polypat, then edit it)"
        )
    try:
        el = np.array([ELEMENTS.index(str(e)) for e, _ in elems], dtype=np.int64)
        ix = np.array([int(i) for _, i in elems], dtype=np.int64)
    except (ValueError, TypeError):
        raise _invalid(
            f"center_elements must be [element, index] pairs with element one of "
            f"{', '.join(ELEMENTS)}"
        ) from None
    _check_lengths("center_kinds", len(ck), "center_elements", len(el))
    _check_lengths("pair_centers", len(pc), _STORED_AS["pairs"], len(pairs))
    _check_indices(ck, "center_kinds", len(kinds), f"one of the {len(kinds)} kinds")
    _check_indices(pc, "pair_centers", len(ck), f"one of the {len(ck)} centers")
    _check_indices(pairs.ravel(), "pairs", mesh.n_vertices, "a vertex")
    for e, name in enumerate(ELEMENTS):
        _check_indices(ix[el == e], "center_elements", element_count(mesh, name), f"a {name}")
    sid = md.get("strip_ids")
    if sid is not None:
        sid = np.asarray(sid, dtype=np.int64).ravel()
        if len(sid) != mesh.n_faces:
            raise _invalid(
                f"{_STORED_AS['strip_ids']} has {len(sid)} values, the mesh {mesh.n_faces} faces"
            )
    _check_center_elements(kinds, ck, el)
    return SymmetryConfig(
        kinds=kinds,
        center_kind=ck,
        center_element=el,
        center_index=ix,
        pairs=pairs,
        pair_center=pc,
        euclidean=bool(md.get("euclidean", False)),
        strip_ids=sid,
        anchor=dict(md["anchor"]) if isinstance(md.get("anchor"), dict) else None,
        strips=str(md["strips"]) if sid is not None and md.get("strips") else None,
    )


def _check_center_elements(
    kinds: list, center_kind: np.ndarray, center_element: np.ndarray
) -> None:
    """Each kind's centers must be of the element type its generator uses (a kind renamed to one
    of another element type would otherwise be enforced about the wrong centers)."""
    reg = get_registry()
    for k, kind in enumerate(kinds):
        desc = reg.find("symmetry", kind)
        if desc is None:
            known = ", ".join(reg.names("symmetry"))
            raise _invalid(f"{_STORED_AS['kinds']}[{k}]: unknown symmetry {kind!r}; known: {known}")
        want = generator(kind).element
        have = sorted({ELEMENTS[int(e)] for e in center_element[center_kind == k]})
        if have and have != [want]:
            raise _invalid(
                f"{_STORED_AS['kinds']}[{k}] = {kind!r} has {want} centers, but its centers "
                f"are {' and '.join(have)}s; reconfigure with 'polypat symmetry configure'"
            )


def combine(configs) -> SymmetryConfig:
    """Merge several configurations into one (kinds united, centers renumbered)."""
    configs = [c for c in configs if c is not None]
    kinds: list[str] = []
    parts = {k: [] for k in ("ck", "ce", "ci", "p", "pc")}
    off = 0
    for c in configs:
        remap = np.array(
            [
                kinds.index(k) if k in kinds else (kinds.append(k) or len(kinds) - 1)
                for k in c.kinds
            ],
            dtype=np.int64,
        )
        parts["ck"].append(remap[c.center_kind] if c.n_centers else np.zeros(0, np.int64))
        parts["ce"].append(c.center_element)
        parts["ci"].append(c.center_index)
        parts["p"].append(c.pairs.reshape(-1, 2))
        parts["pc"].append(c.pair_center + off)
        off += c.n_centers
    cat = lambda k, shape: np.concatenate(parts[k]) if parts[k] else np.zeros(shape, np.int64)  # noqa: E731
    return SymmetryConfig(
        kinds=kinds,
        center_kind=cat("ck", 0),
        center_element=cat("ce", 0),
        center_index=cat("ci", 0),
        pairs=cat("p", (0, 2)),
        pair_center=cat("pc", 0),
        euclidean=any(c.euclidean for c in configs),
        strip_ids=next((c.strip_ids for c in configs if c.strip_ids is not None), None),
        anchor=next((c.anchor for c in configs if c.anchor is not None), None),
        strips=next((c.strips for c in configs if c.strip_ids is not None), None),
    )


def pair_defects(
    mesh: PolyMesh, config: SymmetryConfig, reference=None, *, normalize: bool = True
) -> np.ndarray:
    """Per-pair affine-symmetry defect: how far each pair's midpoint is from its center's axis.

    The distance of ``(v_i + v_j)/2`` from the line through ``c_k`` along the normal
    ``n_k`` (the reference surface's normal at the point closest to ``c_k``, or the
    mesh normal there), i.e. the residual of Eqs. 7-8; for plane-reflective centers
    (``edge``, ``strip-mirror``) the distance of the midpoint from the mirror plane
    (Eq. 6, first term). Divided by the mean edge length with ``normalize``.
    """
    V = mesh.vertices
    C = config.center_points(mesh)
    i, j, pc = config.pairs[:, 0], config.pairs[:, 1], config.pair_center
    mid = 0.5 * (V[i] + V[j]) - C[pc]
    el, ix = config.center_element, config.center_index
    fn = mesh.face_normals
    N = np.zeros((config.n_centers, 3))
    N[el == 2] = fn[ix[el == 2]]
    N[el == 0] = mesh.vertex_normals[ix[el == 0]]
    ef = mesh.edge_faces[ix[el == 1]]
    N[el == 1] = fn[np.maximum(ef[:, 0], 0)] + np.where(
        ef[:, 1:] >= 0, fn[np.maximum(ef[:, 1], 0)], 0
    )
    if reference is not None and config.n_centers:
        ref = reference if hasattr(reference, "closest") else ReferenceSurface(reference)
        N = ref.closest(C).normals
    N = N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
    reflective = np.asarray([k in ("edge", "strip-mirror") for k in config.kinds], dtype=bool)
    is_plane = reflective[config.center_kind[pc]] if len(config.kinds) else np.zeros(len(pc), bool)
    d = np.linalg.norm(np.cross(mid, N[pc]), axis=1)
    if is_plane.any():
        # the mirror plane's normal: across the edge (edge centers), or the center's mean pair
        # direction tangent to the surface (strip-mirror face centers)
        D = np.zeros((config.n_centers, 3))
        np.add.at(D, pc, V[i] - V[j])
        D -= np.einsum("ij,ij->i", D, N)[:, None] * N
        ek = el == 1
        if ek.any():
            e = mesh.edges[ix[ek]]
            D[ek] = np.cross(V[e[:, 1]] - V[e[:, 0]], N[ek])
        nb = D[pc[is_plane]]
        nb /= np.maximum(np.linalg.norm(nb, axis=1, keepdims=True), 1e-300)
        d[is_plane] = np.abs(np.einsum("ij,ij->i", mid[is_plane], nb))
    return d / mesh.mean_edge_length if normalize else d


# ------------------------------------------------------------------ propagation
def _face_class(mesh: PolyMesh) -> np.ndarray:
    """Per-face class label: the tile type if tagged, else the degree."""
    tt = mesh.face_data.get(provenance.TILE_TYPE)
    if tt is not None:
        return np.asarray(tt).astype(str)
    return np.char.add("deg-", mesh.face_counts.astype(str))


def edge_classes(mesh: PolyMesh, strips=None) -> np.ndarray:
    """Per-edge class label for propagation: the face classes on both sides + strip role.

    Strip role (with a decomposition): ``rung`` (the edge joins two faces of one
    strip), ``rail`` (faces of two different strips), ``free`` (otherwise).
    Boundary edges get ``"boundary"``.
    """
    fc = _face_class(mesh)
    ef = mesh.edge_faces
    inner = (ef[:, 0] >= 0) & (ef[:, 1] >= 0)
    out = np.full(mesh.n_edges, "boundary", dtype=object)
    a, b = fc[np.maximum(ef[:, 0], 0)], fc[np.maximum(ef[:, 1], 0)]
    swap = a > b
    lo, hi = np.where(swap, b, a), np.where(swap, a, b)
    lab = np.char.add(np.char.add(lo.astype(str), "|"), hi.astype(str))
    if strips is not None:
        sid = strips.face_strip
        s0, s1 = sid[np.maximum(ef[:, 0], 0)], sid[np.maximum(ef[:, 1], 0)]
        rung = strips.rung_edge_mask(mesh)
        role = np.where(rung, "rung", np.where((s0 >= 0) & (s1 >= 0) & (s0 != s1), "rail", "free"))
        lab = np.char.add(np.char.add(lab, "|"), role.astype(str))
    out[inner] = lab[inner]
    return out.astype(str)


def _vertex_class(mesh: PolyMesh) -> np.ndarray:
    src = provenance.source(mesh.vertex_data)
    val = mesh.vertex_face_count.astype(str)
    if src is None:
        return np.char.add("val-", val)
    kind = np.asarray(provenance.SOURCE_KINDS, dtype=object)[src[0]].astype(str)
    return np.char.add(np.char.add(kind, "|val-"), val)


def propagate(
    mesh: PolyMesh,
    center: str,
    *,
    element: int | None = None,
    tile_type: str | None = None,
    strips=None,
) -> np.ndarray:
    """Propagate a symmetry assignment from one element (or a tile type) over the mesh.

    The assignment spreads to every element of the same class: faces of the same
    tile type (or degree) and the same strip membership; vertices of the same
    provenance kind and valence; edges with the same faces on both sides and the
    same role relative to the strips (rung / rail / free). Without ``element`` and
    ``tile_type`` all elements of ``center`` type are returned.

    Parameters
    ----------
    center : {'vertex', 'edge', 'face'}
    element : int, optional
        The element the user assigned the symmetry to.
    tile_type : str, optional
        Assign to every face of this tile type (``center='face'``) or to every
        vertex / edge of a face of this tile type.
    strips : StripDecomposition, optional

    Returns
    -------
    ndarray of int64
        Indices of the elements that get the symmetry.
    """
    if center not in ELEMENTS:
        raise ConfigError(f"unknown center element {center!r}; choose one of {', '.join(ELEMENTS)}")
    n = element_count(mesh, center)
    if element is not None and not (0 <= int(element) < n):
        raise ConfigError(f"{center} {element} is out of range (the mesh has {n} {center}s)")
    fcls = _face_class(mesh)
    if tile_type is not None:
        if tile_type not in set(fcls.tolist()):
            raise ConfigError(
                f"no face of tile type {tile_type!r}; the mesh has {', '.join(sorted(set(fcls.tolist())))}"
            )
        fmask = fcls == tile_type
        if center == "face":
            return np.flatnonzero(fmask)
        if center == "vertex":
            vm = np.zeros(mesh.n_vertices, bool)
            vm[mesh.face_indices[fmask[mesh.corner_face]]] = True
            return np.flatnonzero(vm)
        em = np.zeros(mesh.n_edges, bool)
        em[mesh.halfedge_edge[fmask[mesh.corner_face]]] = True
        return np.flatnonzero(em)
    if element is None:
        return np.arange(n, dtype=np.int64)
    if center == "face":
        cls = fcls.astype(object)
        if strips is not None:
            cls = np.char.add(fcls, np.where(strips.face_strip >= 0, "|strip", "|free")).astype(
                object
            )
    elif center == "vertex":
        cls = _vertex_class(mesh).astype(object)
    else:
        cls = edge_classes(mesh, strips).astype(object)
    return np.flatnonzero(cls == cls[int(element)])


#: ``tangential-anchor`` options for open patterns (``configure(..., anchor=OPEN_ANCHOR)``, in a pipeline
#: config ``[symmetry] options = { anchor = { rest = "faces", radius = 0.5 } }``): each face barycenter
#: stays within half a mean edge of its input position along the surface (free inside; the paper's fixed
#: dual centers, section 3.2, relaxed). Without it the face / vertex / edge symmetric patterns of
#: tests/test_symmetry.py slid off their open reference or squashed (extent 0.06-0.33 of the input);
#: anchoring every vertex blocked planarity instead. Not automatic: on the Fig. 4 bilinear quads with
#: edge-midpoint symmetry it kept planarity at 2.2e-2 (without: 6e-6), as those quads must shift.
OPEN_ANCHOR = {"rest": "faces", "radius": 0.5}


def no_pairs_reason(kind: str, where: str = " on this pattern") -> str:
    """Why a configuration of ``kind`` holds no pairs, for an error message: the kind, ``where`` it was
    assigned and the generator's rule (its registered description)."""
    d = get_registry().get("symmetry", kind)
    return f"symmetry kind {d.name!r} finds no symmetric pairs{where} (its rule: {d.description})"


def _as_strips(mesh: PolyMesh, strips):
    """``strips`` as a decomposition of ``mesh``: None, a :class:`~polypat.strips.StripDecomposition`
    of it, or a generator name (``"canonical"``, ...; ``"none"``), decomposed here without a
    reference surface (:func:`polypat.strips.decompose` takes one)."""
    if strips is None or (isinstance(strips, str) and strips == "none"):
        return None
    if isinstance(strips, str):
        return decompose(mesh, strips)
    if not isinstance(strips, StripDecomposition):
        raise ConfigError(
            "strips must be a StripDecomposition (polypat.strips.decompose), a strip generator "
            f"name or None, got {type(strips).__name__}"
        )
    if strips.n_faces != mesh.n_faces:
        raise ConfigError(
            f"strips is a decomposition of a mesh with {strips.n_faces} faces, not of this "
            f"pattern ({mesh.n_faces} faces)"
        )
    return strips


def configure(
    mesh: PolyMesh,
    kind: str,
    *,
    strips=None,
    element: int | None = None,
    tile_type: str | None = None,
    ring: bool | None = None,
    euclidean: bool | None = None,
    anchor: dict | bool | None = None,
) -> SymmetryConfig:
    """Build the symmetry configuration of one kind.

    Parameters
    ----------
    kind : str
        A registered symmetry kind (``face``, ``vertex``, ``edge-midpoint``, ``edge``,
        ``tangential-face``, ...; see ``polypat plugins``).
    strips : StripDecomposition or str, optional
        A decomposition of ``mesh``, or a strip generator's name (decomposed here, without a
        reference surface). Propagation follows it; its strip ids are stored with the configuration. For
        kinds with a ``strip_companion`` (``face``) the companion's pairs are added
        (``strip-mirror``: each strip face mirrored across its strip axis), so two
        decompositions give two configurations.
    element, tile_type : optional
        Assign to one element / a tile type and propagate (see :func:`propagate`);
        default: every element the kind applies to.
    ring : bool, optional
        Include the ring of vertices around each center (Figs. 13c, 16), not only
        the center's own vertices. Default: the kind's ``default_ring`` (``face``: off, the
        others on; see docs/guide/symmetry.md for the measurements behind it).
    euclidean : bool, optional
        Euclidean instead of affine symmetry. Default: the kind's ``default_euclidean``
        (``vertex``: on, the others off).
    anchor : dict or bool, optional
        Options of a ``tangential-anchor`` term that :meth:`SymmetryConfig.energy_terms` adds and the
        stored configuration keeps (e.g. :data:`OPEN_ANCHOR` for open patterns); ``True`` is
        :data:`OPEN_ANCHOR`, ``False`` none. Default: the kind's ``default_anchor`` on a pattern with
        a boundary (``vertex``: :data:`OPEN_ANCHOR`), else none.
    """
    if anchor is not None and not isinstance(anchor, (dict, bool, np.bool_)):
        raise ConfigError(
            f"anchor must be None, true, false or a dict of tangential-anchor options, got {anchor!r}"
        )
    for key, flag in (
        ("ring", False if ring is None else ring),
        ("euclidean", False if euclidean is None else euclidean),
    ):
        if not isinstance(flag, (bool, np.bool_)):
            raise ConfigError(f"{key} must be true or false, got {flag!r}")
    if element is not None and (
        isinstance(element, (bool, np.bool_)) or not isinstance(element, (int, np.integer))
    ):
        raise ConfigError(f"element must be an element index (a whole number), got {element!r}")
    if tile_type is not None and not isinstance(tile_type, str):
        raise ConfigError(f"tile_type must be a tile type name, got {tile_type!r}")
    if not isinstance(mesh, PolyMesh):
        raise ConfigError(
            f"mesh must be a PolyMesh pattern (polypat.load(path) reads one), got {type(mesh).__name__}"
        )
    strips = _as_strips(mesh, strips)
    gen = generator(kind)
    name = gen.name
    euclidean = gen.default_euclidean if euclidean is None else bool(euclidean)
    if anchor is None:
        anchor = (
            gen.default_anchor if gen.default_anchor and mesh.boundary_edge_mask.any() else None
        )
    anchor = dict(OPEN_ANCHOR) if anchor is True else (dict(anchor) if anchor else None)
    centers = gen.centers(mesh, strips=strips, element=element, tile_type=tile_type)
    pairs, local = gen.pairs(
        mesh, centers, ring=gen.default_ring if ring is None else bool(ring), strips=strips
    )
    used = np.unique(local)
    new_id = np.full(len(centers), -1, dtype=np.int64)
    new_id[used] = np.arange(len(used))
    el = ELEMENTS.index(gen.element)
    cfg = SymmetryConfig(
        kinds=[name],
        center_kind=np.zeros(len(used), np.int64),
        center_element=np.full(len(used), el, np.int64),
        center_index=centers[used],
        pairs=pairs,
        pair_center=new_id[local],
        euclidean=bool(euclidean),
        strip_ids=None if strips is None else strips.face_strip.copy(),
        anchor=anchor,
        strips=None if strips is None else (strips.method or None),
    )
    companion = gen.strip_companion
    if strips is not None and companion:
        # the decomposition decides the configuration (section 3.3): a strip through a face is a
        # plane of symmetry along the strip axis, orthogonal to the tile
        extra = configure(
            mesh,
            companion,
            strips=strips,
            element=element,
            tile_type=tile_type,
            ring=ring,
            euclidean=euclidean,
            anchor=anchor,
        )
        if extra.n_pairs:
            cfg = combine([cfg, extra])
    return cfg


def suggest(mesh: PolyMesh, strips=None) -> list[dict]:
    """Feasible symmetry kinds for a pattern (and strip decomposition), best first.

    Uses :mod:`polypat.analysis.survival` (the paper's section-3 survival table) when
    it knows the pattern; otherwise a combinatorial rule derived from the
    paper: a center is feasible if the local half-turn (axial kinds) or mirror (edge kind)
    maps the pattern's neighbourhood onto itself, i.e. the generator finds pairs. The
    generators of third-party plugins, which the table does not analyse, follow the
    table's entries by the combinatorial rule (``source`` says "not analysed").
    Each entry: ``kind``, ``element``, ``energy``, ``centers``, ``coverage``, ``pairs``,
    ``source``, ``note``.
    """
    reg = get_registry()
    res = survival.suggest(mesh, strips=strips)
    if res:  # the table knows polypat's kinds; third-party ones by the combinatorial rule
        others = [
            d
            for d in reg.all("symmetry")
            if d.name not in set(survival.KINDS) and reg.third_party("symmetry", d.name) is not None
        ]
        return list(res) + _combinatorial(
            mesh,
            strips,
            others,
            "combinatorial; not analysed by section 3 (a third-party generator)",
        )
    return _combinatorial(
        mesh, strips, reg.all("symmetry"), "combinatorial (paper sections 3.4, 6)"
    )


def _combinatorial(mesh: PolyMesh, strips, descriptors, source: str) -> list[dict]:
    """:func:`suggest`'s entries for the generators of ``descriptors`` that find pairs, best first."""
    out = []
    for d in descriptors:
        gen = generator(d.name)
        centers = gen.centers(mesh, strips=strips)
        pairs, local = gen.pairs(mesh, centers, ring=False)
        nc = int(len(np.unique(local))) if len(local) else 0
        n_el = element_count(mesh, gen.element)
        if nc == 0:
            continue
        out.append(
            {
                "kind": d.name,
                "element": gen.element,
                "energy": gen.energy,
                "centers": nc,
                "coverage": nc / max(n_el, 1),
                "pairs": int(len(pairs)),
                "source": source,
                "note": d.description,
            }
        )
    out.sort(key=lambda s: (s["kind"].startswith("tangential"), -s["coverage"]))
    return out
