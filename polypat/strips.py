"""Strip decompositions of patterns (paper section 3.3).

A *strip* is a string of faces, each sharing an edge with the next: a path in
the dual graph whose inner nodes have exactly two strip neighbours (an
*induced* dual path: two faces of one strip that are not consecutive never share
an edge). A strip may close up into a loop (around a cylinder or torus). A
*strip decomposition* is a set of disjoint strips; it *covers* the faces in
its strips, and is *complete* when it covers every face.

The decomposition is the combinatorial input of the symmetry regularizers: it
fixes a dual axis through consecutive faces, and symmetry assignments are
propagated along it (:mod:`polypat.symmetry`).

Generators are plugins (registry kind ``"strips"``); a generator's
``factory(**options)`` returns an object with
``decompose(mesh, **options) -> StripDecomposition``. The built-in ones
(``polypat_plugins.strips``): ``seed`` (straight strips grown from a user face
and direction, the parallel family filled in), ``canonical`` (strips along the
reference surface's ruling / minimum-curvature direction) and ``straight``
(the family through the edges of a face, chosen by index).

Examples
--------
>>> from polypat import lattice, strips
>>> dec = strips.decompose(lattice.planar("quad", 4, 3), "seed", seed_face=0, direction=[1, 0, 0])
>>> dec.n_strips, dec.complete
(3, True)
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from . import provenance
from .errors import ConfigError, MeshError, PatternError, PluginError
from .io import as_reference
from .jsonutil import to_jsonable
from .mesh import PolyMesh
from .registry import blaming, get_registry

__all__ = [
    "StripDecomposition",
    "StripCheck",
    "NoDecomposition",
    "check",
    "decompose",
    "enumerate_decompositions",
    "feasible",
    "from_mesh",
    "parse_method",
    "UNDECOMPOSABLE",
]

#: patterns the paper proves to have no strip decomposition (section 3.3)
UNDECOMPOSABLE = {
    "3.6.3.6": "the tri-hex pattern (3,6,3,6) has no strip decomposition: its hexagons share no edge, "
    "and a straight strip through a hexagon leaves every second triangle without a strip",
    "3.12.12": "the (3,12,12) pattern has no strip decomposition: each triangle touches three mutually "
    "adjacent 12-gons, so no dual path can pass through it",
    "3.6.3.6*": "the rhombille pattern (3,6,3,6)* has no strip decomposition: straight strips of rhombi "
    "cross each other, a family leaves a third of the rhombi as isolated faces",
    "3.12.12*": "the (3,12,12)* pattern has no strip decomposition (dual of (3,12,12))",
}


class NoDecomposition(PatternError):
    """The pattern admits no (complete) strip decomposition."""


@dataclass
class StripCheck:
    """Result of :func:`check`: is a decomposition valid, and what does it cover?"""

    valid: bool
    problems: list
    n_strips: int
    covered: int
    n_faces: int
    singletons: int

    @property
    def complete(self) -> bool:
        return self.valid and self.covered == self.n_faces

    def to_dict(self) -> dict:
        return {
            "valid": self.valid,
            "complete": self.complete,
            "problems": list(self.problems),
            "n_strips": self.n_strips,
            "covered": self.covered,
            "n_faces": self.n_faces,
            "singletons": self.singletons,
        }


@dataclass
class StripDecomposition:
    """Disjoint strips of faces.

    Attributes
    ----------
    strips : list of (k,) int64 arrays
        Face indices of each strip, in order along the strip.
    closed : (S,) bool
        Strip ``s`` is a loop (its last face is adjacent to its first).
    n_faces : int
        Face count of the mesh it decomposes.
    method : str
        The generator that made it.
    info : dict
        Generator details (seed, direction, reasons for gaps...).
    """

    strips: list
    closed: np.ndarray
    n_faces: int
    method: str = ""
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        self.strips = [np.asarray(s, dtype=np.int64).ravel() for s in self.strips]
        self.closed = np.asarray(self.closed, dtype=bool).ravel()
        if len(self.closed) != len(self.strips):
            raise ConfigError("StripDecomposition: one 'closed' flag per strip is required")

    def __repr__(self) -> str:  # the arrays are thousands of numbers: say what it is
        covered = sum(len(x) for x in self.strips)
        return (
            f"<StripDecomposition {self.method or '?'}: {self.n_strips} strips ({int(self.closed.sum())} "
            f"closed), {covered} of {self.n_faces} faces>"
        )

    @property
    def n_strips(self) -> int:
        return len(self.strips)

    @property
    def face_strip(self) -> np.ndarray:
        """(F,) strip id of each face, -1 for faces in no strip."""
        out = np.full(self.n_faces, -1, dtype=np.int64)
        for i, s in enumerate(self.strips):
            out[s] = i
        return out

    @property
    def face_order(self) -> np.ndarray:
        """(F,) position of each face along its strip, -1 for faces in no strip."""
        out = np.full(self.n_faces, -1, dtype=np.int64)
        for s in self.strips:
            out[s] = np.arange(len(s))
        return out

    @property
    def covered(self) -> np.ndarray:
        return self.face_strip >= 0

    @property
    def complete(self) -> bool:
        """Every face is in a strip."""
        return bool(self.covered.all())

    def strip_lengths(self) -> np.ndarray:
        return np.array([len(s) for s in self.strips], dtype=np.int64)

    def rung_edge_mask(self, mesh: PolyMesh) -> np.ndarray:
        """(E,) edges joining two consecutive faces of one strip (crossed by the strip's dual axis)."""
        ef = mesh.edge_faces
        inner = (ef[:, 0] >= 0) & (ef[:, 1] >= 0)
        sid, pos = self.face_strip, self.face_order
        a, b = np.maximum(ef[:, 0], 0), np.maximum(ef[:, 1], 0)
        same = inner & (sid[a] >= 0) & (sid[a] == sid[b])
        lens = np.zeros(max(self.n_strips, 1), dtype=np.int64)
        if self.n_strips:
            lens[:] = self.strip_lengths()
        d = np.abs(pos[a] - pos[b])
        wrap = self.closed[np.maximum(sid[a], 0)] if self.n_strips else np.zeros(len(a), bool)
        consecutive = (d == 1) | (wrap & (d == lens[np.maximum(sid[a], 0)] - 1))
        return same & consecutive

    def rail_edge_mask(self, mesh: PolyMesh) -> np.ndarray:
        """(E,) edges between faces of two different strips (the primal rulings)."""
        ef = mesh.edge_faces
        inner = (ef[:, 0] >= 0) & (ef[:, 1] >= 0)
        sid = self.face_strip
        s0, s1 = sid[np.maximum(ef[:, 0], 0)], sid[np.maximum(ef[:, 1], 0)]
        return inner & (s0 >= 0) & (s1 >= 0) & (s0 != s1)

    def edge_pairs(self, mesh: PolyMesh) -> np.ndarray:
        """(P, 2) halfedge pairs for the edge-length regularizer (paper Eq. 10) chosen by the strips.

        In every strip face with an entry and an exit edge (two rung edges), those
        two edges form a pair: the edges the strip's dual axis crosses keep similar
        lengths along the strip. Pass it as ``("edge-ratio", {"pairs": dec.edge_pairs(mesh)})``.
        """
        rung = self.rung_edge_mask(mesh)[mesh.halfedge_edge]
        f = mesh.corner_face[rung]
        h = np.flatnonzero(rung)
        cnt = np.bincount(f, minlength=mesh.n_faces)
        two = cnt[f] == 2
        h, f = h[two], f[two]
        order = np.argsort(f, kind="stable")
        h = h[order]
        return h.reshape(-1, 2) if len(h) else np.zeros((0, 2), np.int64)

    def attach(self, mesh: PolyMesh) -> PolyMesh:
        """A copy of ``mesh`` with ``face_data['polypat:strip']`` and ``metadata['strips']``."""
        if mesh.n_faces != self.n_faces:
            raise ConfigError(
                f"decomposition is for {self.n_faces} faces, the mesh has {mesh.n_faces}"
            )
        out = mesh.with_vertices(mesh.vertices)
        out.face_data[provenance.STRIP] = self.face_strip
        out.face_data["polypat:strip_order"] = self.face_order
        out.metadata["strips"] = {
            "method": self.method,
            "n_strips": self.n_strips,
            "closed": self.closed.astype(int).tolist(),
            "complete": self.complete,
            "info": to_jsonable(self.info),
        }
        return out

    def summary(self) -> dict:
        lens = self.strip_lengths()
        return {
            "method": self.method,
            "n_strips": self.n_strips,
            "n_faces": self.n_faces,
            "covered": int(self.covered.sum()),
            "complete": self.complete,
            "closed": int(self.closed.sum()),
            "singletons": int((lens == 1).sum()),
            "length_min": int(lens.min()) if len(lens) else 0,
            "length_max": int(lens.max()) if len(lens) else 0,
            "length_mean": float(lens.mean()) if len(lens) else 0.0,
            "info": to_jsonable(self.info),
        }


def check(mesh: PolyMesh, dec: StripDecomposition) -> StripCheck:
    """Check that ``dec`` is a valid strip decomposition of ``mesh``.

    Valid means: strips are disjoint, every face index is in range, consecutive
    faces of a strip share an edge (a loop's last and first too), and no two
    non-consecutive faces of one strip share an edge (an induced dual path, i.e.
    inner nodes of dual valence 2).
    """
    problems: list[str] = []
    if dec.n_faces != mesh.n_faces:
        problems.append(f"decomposition is for {dec.n_faces} faces, the mesh has {mesh.n_faces}")
        return StripCheck(False, problems, dec.n_strips, 0, mesh.n_faces, 0)
    allf = np.concatenate(dec.strips) if dec.strips else np.zeros(0, np.int64)
    if allf.size and (allf.min() < 0 or allf.max() >= mesh.n_faces):
        problems.append("face index out of range")
        return StripCheck(False, problems, dec.n_strips, 0, mesh.n_faces, 0)
    counts = np.bincount(allf, minlength=mesh.n_faces)
    if (counts > 1).any():
        problems.append(
            f"{int((counts > 1).sum())} faces are in more than one strip (e.g. face "
            f"{int(np.flatnonzero(counts > 1)[0])})"
        )
    # dual adjacency as a set of (min, max) face pairs
    adj = mesh.face_adjacency
    key = np.unique(
        np.minimum(adj[:, 0], adj[:, 1]) * mesh.n_faces + np.maximum(adj[:, 0], adj[:, 1])
    )
    sid, pos = dec.face_strip, dec.face_order
    # every strip's consecutive pairs (a loop's last and first at its end), looked up at once
    pa, pb, ps = [], [], []
    for s, faces in enumerate(dec.strips):
        if len(faces) < 2:
            continue
        a, b = faces[:-1], faces[1:]
        if dec.closed[s]:
            a, b = np.r_[a, faces[-1]], np.r_[b, faces[0]]
        pa.append(a)
        pb.append(b)
        ps.append(np.full(len(a), s))
    if pa:
        a, b, ps = np.concatenate(pa), np.concatenate(pb), np.concatenate(ps)
        bad = np.flatnonzero(~np.isin(np.minimum(a, b) * mesh.n_faces + np.maximum(a, b), key))
        for s, i in zip(*np.unique(ps[bad], return_index=True)):  # the first bad pair of each strip
            i = bad[i]
            problems.append(
                f"strip {s}: faces {int(a[i])} and {int(b[i])} are consecutive but share no edge"
            )
    # induced: adjacent faces of the same strip must be consecutive
    if counts.max(initial=0) <= 1 and len(adj):
        fa, fb = adj[:, 0], adj[:, 1]
        same = (sid[fa] >= 0) & (sid[fa] == sid[fb])
        if same.any():
            s = sid[fa[same]]
            d = np.abs(pos[fa[same]] - pos[fb[same]])
            lens = dec.strip_lengths()
            ok = (d == 1) | (dec.closed[s] & (d == lens[s] - 1))
            if (~ok).any():
                i = int(np.flatnonzero(~ok)[0])
                problems.append(
                    f"strip {int(s[i])} is not a dual path: faces {int(fa[same][i])} and "
                    f"{int(fb[same][i])} share an edge but are not consecutive"
                )
    lens = dec.strip_lengths()
    return StripCheck(
        not problems,
        problems,
        dec.n_strips,
        int((counts > 0).sum()),
        mesh.n_faces,
        int((lens == 1).sum()),
    )


def from_mesh(mesh: PolyMesh) -> StripDecomposition | None:
    """Rebuild the decomposition stored in ``face_data['polypat:strip']`` (e.g. read back from USD)."""
    sid = mesh.face_data.get(provenance.STRIP)
    if sid is None:
        return None
    sid = np.asarray(sid, dtype=np.int64)
    order = mesh.face_data.get("polypat:strip_order")
    md = mesh.metadata.get("strips", {}) or {}
    n = int(sid.max()) + 1 if sid.size and sid.max() >= 0 else 0
    strips, closed = [], np.zeros(n, dtype=bool)
    cl = md.get("closed")
    if cl is not None and len(cl) == n:
        closed = np.asarray(cl, dtype=bool)
    for s in range(n):
        f = np.flatnonzero(sid == s)
        if order is not None:
            f = f[np.argsort(np.asarray(order)[f], kind="stable")]
        strips.append(f)
    return StripDecomposition(strips, closed, mesh.n_faces, method=str(md.get("method", "stored")))


def parse_method(spec: str) -> tuple[str, dict]:
    """Parse a CLI strip spec: ``canonical``, ``seed:<face>:<direction>`` or ``N`` (family index).

    ``<direction>`` is ``x``, ``y``, ``z``, ``-x`` ..., ``dx,dy,dz``, or ``e<k>``
    (towards the midpoint of the seed face's k-th edge).
    """
    spec = str(spec).strip()
    if spec in ("canonical", "none", ""):
        return spec or "none", {}
    if spec.isdigit():
        return "straight", {"family": int(spec)}
    if spec.startswith("seed:"):
        parts = spec.split(":")
        if len(parts) != 3 or not parts[1].isdigit():
            raise ConfigError(
                f"bad strip spec {spec!r}; expected seed:<face>:<direction>, e.g. seed:12:x or seed:12:e0"
            )
        d = parts[2].strip().lower()
        axes = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}
        if d.lstrip("+-") in axes:
            v = np.asarray(axes[d.lstrip("+-")], float) * (-1 if d.startswith("-") else 1)
            return "seed", {"seed_face": int(parts[1]), "direction": v.tolist()}
        if d.startswith("e") and d[1:].isdigit():
            return "seed", {"seed_face": int(parts[1]), "edge": int(d[1:])}
        try:
            v = [float(t) for t in d.split(",")]
        except ValueError:
            v = []
        if len(v) != 3:
            raise ConfigError(
                f"bad strip direction {parts[2]!r}; use x, y, z, -x, ..., dx,dy,dz or e<k>"
            )
        return "seed", {"seed_face": int(parts[1]), "direction": v}
    raise ConfigError(
        f"bad strip spec {spec!r}; use canonical, seed:<face>:<direction> or a family number"
    )


def decompose(
    mesh: PolyMesh, method: str = "canonical", *, require_complete: bool = False, **options
) -> StripDecomposition:
    """Strip-decompose ``mesh`` with a registered generator.

    Parameters
    ----------
    method : str
        Generator name (``canonical``, ``seed``, ``straight``) or a CLI spec
        (``seed:12:x``, ``2``), see :func:`parse_method`.
    require_complete : bool
        Raise :class:`NoDecomposition` unless every face is covered.
    **options
        Generator options: ``seed_face``, ``direction``, ``edge``, ``reference`` (a surface, or a
        path read with :func:`polypat.load_reference`), ``family``.

    Raises
    ------
    NoDecomposition
        For patterns that admit none (``(3,6,3,6)``, ``(3,12,12)`` and duals), with the reason.
    PluginError
        The generator returned no valid :class:`StripDecomposition` of ``mesh`` (:func:`check`:
        overlapping strips, faces out of range, not a dual path), or a third-party generator
        raised; the message names the generator and its plugin.
    """
    if not isinstance(mesh, PolyMesh):
        raise MeshError(
            f"mesh must be a PolyMesh pattern (polypat.load(path) reads one), got {type(mesh).__name__}"
        )
    if not isinstance(method, str):
        raise ConfigError(
            f"method must be a strip generator name (canonical, seed, straight, ...), got {method!r}"
        )
    if isinstance(options.get("reference"), (str, os.PathLike)):  # a path, as optimize takes one
        options["reference"] = as_reference(options["reference"], mesh)
    if ":" in method or method.isdigit():
        method, parsed = parse_method(method)
        options = {**parsed, **options}
    pattern = str(mesh.metadata.get("pattern", ""))
    if pattern in UNDECOMPOSABLE:
        raise NoDecomposition(UNDECOMPOSABLE[pattern])
    name = get_registry().get("strips", method).name
    with blaming("strips", name, "strip generator"):
        dec = get_registry().get("strips", method).factory().decompose(mesh, **options)
    _check_output(mesh, name, dec)
    if require_complete and not dec.complete:
        reason = dec.info.get("reason") or f"{int((~dec.covered).sum())} faces are in no strip"
        raise NoDecomposition(f"no complete strip decomposition: {reason}")
    return dec


def _check_output(mesh: PolyMesh, generator: str, dec) -> None:
    """Refuse what a strip generator returned unless it is a valid :class:`StripDecomposition` of
    ``mesh`` (:func:`check`): a one-line :class:`~polypat.errors.PluginError` naming the generator
    and its plugin."""
    if not isinstance(dec, StripDecomposition):
        problem = f"returned {type(dec).__name__}, not a StripDecomposition"
    else:
        res = check(mesh, dec)
        if res.valid:
            return
        problem = f"returned an invalid decomposition: {res.problems[0]}"
    raise PluginError(
        f"strip generator {generator!r}{get_registry().describe_owner('strips', generator)} {problem}"
    )


def enumerate_decompositions(
    mesh: PolyMesh, *, face: int | None = None
) -> list[StripDecomposition]:
    """The straight strip families through the edges of one face (default: a central face).

    Each family is grown from ``face`` through one pair of its (near-)opposite
    edges and completed by parallel strips (generator ``straight``). Families
    that bend at singularities or leave interior faces isolated are returned too;
    the generator ``tiles`` adds its provenance constructions (``info['construction']``);
    see ``info['isolated']`` and :attr:`StripDecomposition.complete`.
    """
    pattern = str(mesh.metadata.get("pattern", ""))
    if pattern in UNDECOMPOSABLE:
        raise NoDecomposition(UNDECOMPOSABLE[pattern])
    reg = get_registry()
    with blaming("strips", "straight", "strip generator"):
        fams = list(reg.get("strips", "straight").factory().families(mesh, face=face))
    for d in fams:
        _check_output(mesh, "straight", d)
    tiles = reg.find("strips", "tiles")  # provenance constructions (rings, rows), when registered
    if tiles is not None:
        with blaming("strips", tiles.name, "strip generator"):
            gen = tiles.factory()
            more = list(gen.candidates(mesh)) if hasattr(gen, "candidates") else []
        for d in more:
            _check_output(mesh, tiles.name, d)
        fams += more
    return fams


def feasible(mesh: PolyMesh) -> tuple[bool, str]:
    """Does the pattern admit a complete strip decomposition? ``(answer, reason)``.

    Known undecomposable patterns (by ``metadata['pattern']``) are answered from
    the paper; otherwise every straight family through a central face is tried,
    and the pattern is decomposable if one covers all faces with no interior face
    left isolated (a one-face strip away from the boundary) and at most 25 % of
    the strip ends inside the pattern at regular faces (strips should run from
    boundary to boundary, or end at singularities).
    """
    pattern = str(mesh.metadata.get("pattern", ""))
    if pattern in UNDECOMPOSABLE:
        return False, UNDECOMPOSABLE[pattern]
    fams = enumerate_decompositions(mesh)
    best = None
    for d in fams:
        n_ends = 2 * max(int((d.strip_lengths() > 1).sum()), 1)
        ends = int(d.info.get("interior_ends", 0))
        iso = int(d.info.get("isolated", 0)) + ends
        # greedy growth near the patch boundary can end a few strips early; tolerate a quarter of the ends
        if d.complete and int(d.info.get("isolated", 0)) == 0 and ends <= 0.25 * n_ends:
            return (
                True,
                f"straight family {d.info.get('family')} covers all {d.n_faces} faces with {d.n_strips} strips",
            )
        if best is None or iso < best[0]:
            best = (iso, d)
    if best is None:
        return False, "no face to grow strips from"
    iso, d = best
    return (
        False,
        f"no straight strip family covers the pattern (best: family {d.info.get('family')}: {d.info.get('reason')})",
    )
