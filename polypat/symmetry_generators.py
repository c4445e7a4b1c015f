"""The symmetry generators of the registry, checked against their contract.

:func:`generator` returns the registered generator of a symmetry kind wrapped so that its
``centers`` and ``pairs`` are validated (see :mod:`polypat.symmetry` for the contract). It is
a module of its own, below both :mod:`polypat.symmetry` (configurations) and
:mod:`polypat.analysis.survival` (the section-3 table), which use it.
"""

from __future__ import annotations

import numpy as np

from ._centers import ELEMENTS, element_count
from .errors import PluginError
from .mesh import PolyMesh
from .registry import blaming, get_registry

__all__ = ["ELEMENTS", "element_count", "generator"]


class _Generator:
    """A registered symmetry generator whose results are checked against the contract of
    :func:`polypat.hookspecs.polypat_register_symmetries` (see :func:`generator`)."""

    def __init__(self, name: str, gen):
        self.name, self.gen = name, gen
        self.element, self.energy = gen.element, gen.energy
        self.uses_strips = bool(getattr(gen, "uses_strips", False))
        self.strip_companion = getattr(gen, "strip_companion", None)
        self.default_ring = bool(getattr(gen, "default_ring", True))
        self.default_euclidean = bool(getattr(gen, "default_euclidean", False))
        anchor = getattr(gen, "default_anchor", None)
        self.default_anchor = dict(anchor) if isinstance(anchor, dict) else None

    def _fail(self, problem: str):
        return _generator_error(self.name, problem)

    def _indices(self, what: str, a, ndim: int, bound: int, of: str) -> np.ndarray:
        """``a`` as int64 if it has ``ndim`` dimensions (pairs: (P, 2)) of integers in [0, bound)."""
        a = np.asarray(a)
        shape_ok = a.ndim == ndim and (ndim == 1 or a.shape[1] == 2 or a.size == 0)
        if not shape_ok or (a.size and a.dtype.kind not in "biuf"):
            raise self._fail(
                f"{what} has shape {a.shape} and dtype {a.dtype}, expected "
                f"{'(n,)' if ndim == 1 else '(P, 2)'} integers"
            )
        if a.dtype.kind == "f" and a.size and not (np.isfinite(a) & (a == np.round(a))).all():
            raise self._fail(
                f"{what} contains NaN, infinite or fractional values, expected integers"
            )
        a = a.astype(np.int64).reshape(-1, 2) if ndim == 2 else a.astype(np.int64)
        bad = (a < 0) | (a >= bound)
        if bad.any():
            raise self._fail(f"{what} contains {int(a[bad][0])}, not {of} (0 .. {bound - 1})")
        return a

    def centers(self, mesh: PolyMesh, **options) -> np.ndarray:
        """The generator's centers: (n,) int64 indices of its element type (checked)."""
        with blaming("symmetry", self.name, "symmetry generator"):
            c = self.gen.centers(mesh, **options)
        n = element_count(mesh, self.element)
        return self._indices("the centers of centers()", c, 1, n, f"a {self.element} index")

    def pairs(self, mesh: PolyMesh, centers: np.ndarray, *, ring: bool = True, strips=None):
        """``(pairs (P, 2), local_center (P,))`` int64 of the generator (checked; ``strips`` only
        reaches generators with ``uses_strips``)."""
        extra = {"strips": strips} if self.uses_strips else {}
        with blaming("symmetry", self.name, "symmetry generator"):
            res = self.gen.pairs(mesh, centers, ring=ring, **extra)
        if not isinstance(res, (tuple, list)) or len(res) != 2:
            raise self._fail(
                f"pairs() returned {type(res).__name__}, expected (pairs, local_center)"
            )
        pairs = self._indices("the pairs of pairs()", res[0], 2, mesh.n_vertices, "a vertex index")
        local = self._indices(
            "the local_center of pairs()", res[1], 1, len(centers), "a position in centers"
        )
        if len(local) != len(pairs):
            raise self._fail(
                f"pairs() returned {len(pairs)} pairs but {len(local)} local_center values"
            )
        return pairs, local


def generator(kind: str) -> _Generator:
    """The registered symmetry generator ``kind``, checked against the contract.

    Its ``centers`` and ``pairs`` return int64 arrays of the documented shapes with indices in
    range.

    Raises
    ------
    PluginError
        ``kind`` is unknown; the generator lacks ``element`` (one of :data:`ELEMENTS`), ``energy``
        (a registered energy term), ``centers`` or ``pairs``; later, ``centers``/``pairs`` return other
        shapes, non-integers (NaN) or out-of-range indices; or a third-party generator raised. The
        message names the generator and its plugin.
    """
    reg = get_registry()
    name = reg.get("symmetry", kind).name
    with blaming("symmetry", name, "symmetry generator"):
        gen = reg.get("symmetry", kind).factory()
    missing = [a for a in ("centers", "pairs") if not callable(getattr(gen, a, None))]
    element, energy = getattr(gen, "element", None), getattr(gen, "energy", None)
    problems = [f"no {a}()" for a in missing]
    if element not in ELEMENTS:
        problems.append(f"element {element!r}, not one of {', '.join(ELEMENTS)}")
    if not isinstance(energy, str) or reg.find("energy", energy) is None:
        problems.append(f"energy {energy!r}, not a registered energy term")
    if problems:
        raise _generator_error(
            name, f"the factory returned {type(gen).__name__}, which has {'; '.join(problems)}"
        )
    return _Generator(name, gen)


def _generator_error(name: str, problem: str):
    """The one-line :class:`~polypat.errors.PluginError` about symmetry generator ``name``, naming its plugin."""
    return PluginError(
        f"symmetry generator {name!r}{get_registry().describe_owner('symmetry', name)}: {problem}"
    )
