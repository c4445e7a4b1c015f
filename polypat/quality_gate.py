"""A quality gate in real units: is every panel buildable?

:func:`check` measures every panel of a pattern against limits in metres (model units come from
the mesh's ``metadata["meters_per_unit"]``; metres when it records none) and names the panels
that fail, by their panel ID (``face_data["polypat:panel_id"]`` where :func:`polypat.panels`
wrote one, else the IDs it would give) and by how much:

``max_flatness``
    largest distance of a panel's corner to its best-fit plane (default 1 mm).
``max_deviation``
    largest distance of a panel's corners and centre to the reference surface (default 20 mm;
    only with a reference).
``min_edge``
    shortest panel edge (default 100 mm).
``max_stretch``
    the panel's stretch: ``sqrt(l1 / l2)`` of the principal second moments of its corners in its
    plane, 1 for every regular polygon and ``s`` for one stretched ``s`` times one way (the stretch
    of the affine map from a regular tile; default 3).
``convex``
    every corner angle below 180 degrees (off by default).

A limit of None is not checked. The same gate serves ``polypat check``, ``optimize --strict``,
a config's ``[gate]`` section and batches.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from .errors import ConfigError
from .mesh import PolyMesh

__all__ = ["Gate", "GateFailure", "GateReport", "check", "DEFAULT_GATE", "gate_from_config"]


@dataclass(frozen=True)
class Gate:
    """Limits in metres (``max_stretch`` is a ratio); None: not checked."""

    max_flatness: float | None = 1e-3
    max_deviation: float | None = 20e-3
    min_edge: float | None = 0.1
    max_stretch: float | None = 3.0
    convex: bool = False

    def describe(self) -> str:
        parts = []
        if self.max_flatness is not None:
            parts.append(f"flatness <= {_mm(self.max_flatness)}")
        if self.max_deviation is not None:
            parts.append(f"deviation <= {_mm(self.max_deviation)}")
        if self.min_edge is not None:
            parts.append(f"edges >= {_mm(self.min_edge)}")
        if self.max_stretch is not None:
            parts.append(f"stretch <= {self.max_stretch:g}")
        if self.convex:
            parts.append("convex")
        return ", ".join(parts) or "no limits"


DEFAULT_GATE = Gate()


def _mm(metres: float) -> str:
    return f"{metres * 1000:.4g} mm"


@dataclass
class GateFailure:
    """One panel over one limit: value and limit in mm (a ratio for stretch, degrees for convex)."""

    panel: str
    face: int
    criterion: str
    value: float
    limit: float

    @property
    def excess(self) -> float:
        return abs(self.value - self.limit)

    def describe(self) -> str:
        unit = {"stretch": ":1", "convex": " deg"}.get(self.criterion, " mm")
        op = ">=" if self.criterion == "min_edge" else "<="
        word = {
            "flatness": "flatness",
            "deviation": "distance to the reference",
            "min_edge": "shortest edge",
            "stretch": "stretch",
            "convex": "largest corner angle",
        }[self.criterion]
        return (
            f"{self.panel}: {word} {self.value:.4g}{unit}, limit {op} {self.limit:.4g}{unit} "
            f"(off by {self.excess:.3g}{unit})"
        )

    def to_dict(self) -> dict:
        return {
            "panel": self.panel,
            "face": self.face,
            "criterion": self.criterion,
            "value": self.value,
            "limit": self.limit,
            "excess": self.excess,
        }


@dataclass
class GateReport:
    """Result of :func:`check`: ``passed``, the failures (worst first per criterion) and the figures."""

    gate: Gate
    failures: list[GateFailure] = field(default_factory=list)
    figures: dict = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.failures

    @property
    def failing_panels(self) -> list[str]:
        return sorted({f.panel for f in self.failures})

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for f in self.failures:
            out[f.criterion] = out.get(f.criterion, 0) + 1
        return out

    def message(self, limit: int = 10) -> str:
        """One line: passed, or how many panels fail which limits and the worst of them."""
        if self.passed:
            return f"gate passed ({self.gate.describe()})"
        c = self.counts()
        worst = ", ".join(f.describe() for f in self.failures[:limit])
        more = len(self.failures) - limit
        return (
            f"gate failed: {len(self.failing_panels)} panel(s) ("
            + ", ".join(f"{n} {k}" for k, n in c.items())
            + f"): {worst}"
            + (f" ... and {more} more failure(s)" if more > 0 else "")
            + self._centre_hint()
        )

    def _centre_hint(self) -> str:
        """When only the panels' centres break the deviation limit (every corner is within it),
        the reason: a flat panel's middle sits off a curved surface by its sagitta."""
        corners = self.figures.get("deviation_corners_max_mm")
        limit = self.gate.max_deviation
        if "deviation" not in self.counts() or corners is None or limit is None:
            return ""
        if corners > limit * 1000:
            return ""
        return (
            f"; the corners are at most {corners:.3g} mm off: the centres of flat panels sit off the "
            "curved surface by their sagitta (smaller panels lower it), or set the project's "
            "limit (polypat check --max-deviation, [gate] max_deviation_mm)"
        )

    def to_dict(self) -> dict:
        return {
            "passed": self.passed,
            "gate": {f.name: getattr(self.gate, f.name) for f in fields(self.gate)},
            "n_failing_panels": len(self.failing_panels),
            "counts": self.counts(),
            "figures": self.figures,
            "skipped": self.skipped,
            "failures": [f.to_dict() for f in self.failures],
        }


def stretch(ps) -> np.ndarray:
    """Per panel ``sqrt(l1 / l2)`` of the principal second moments of its outline's corners."""
    P = ps.outline - np.repeat(_means(ps), ps.counts, axis=0)
    xx = np.add.reduceat(P[:, 0] ** 2, ps.offsets[:-1])
    yy = np.add.reduceat(P[:, 1] ** 2, ps.offsets[:-1])
    xy = np.add.reduceat(P[:, 0] * P[:, 1], ps.offsets[:-1])
    h, r = (xx + yy) / 2, np.sqrt(((xx - yy) / 2) ** 2 + xy**2)
    lo = h - r
    return np.where(lo > 1e-300, np.sqrt((h + r) / np.maximum(lo, 1e-300)), np.inf)


def _means(ps) -> np.ndarray:
    return np.add.reduceat(ps.outline, ps.offsets[:-1], axis=0) / ps.counts[:, None]


def check(mesh: PolyMesh, reference=None, gate: Gate = DEFAULT_GATE) -> GateReport:
    """Measure every panel of ``mesh`` against ``gate`` (see the module docstring).

    Parameters
    ----------
    mesh : PolyMesh
    reference : path, PolyMesh or ReferenceSurface, optional
        Needed for ``max_deviation`` (without it that limit is skipped and listed in ``skipped``).
    gate : Gate

    Returns
    -------
    GateReport
        Failures sorted per criterion, worst first; ``figures`` the largest / smallest values in mm.
    """
    from .fabrication import flatten, mesh_panel_ids

    ps = flatten(mesh)
    mpu = float(mesh.metadata.get("meters_per_unit", 1.0))
    ids = mesh_panel_ids(mesh, ps)[0]
    mean_edge = float(ps.edge_length.mean())
    rep = GateReport(gate=gate)
    mm = 1000.0 * mpu  # mm per model unit
    short = ps.shortest_edge
    st = stretch(ps)
    flat = ps.flatness
    rep.figures = {
        "flatness_max_mm": float(flat.max() * mm),
        "flatness_max_ratio": float(flat.max() / mean_edge),
        "shortest_edge_mm": float(short.min() * mm),
        "stretch_max": float(st.max()),
        "largest_angle_deg": float(ps.max_angle.max()),
        "mean_edge_mm": mean_edge * mm,
    }
    criteria = []
    if gate.max_flatness is not None:
        criteria.append(("flatness", flat * mm, gate.max_flatness * 1000, True))
    if gate.max_deviation is not None:
        if reference is None:
            rep.skipped.append("max_deviation (no reference)")
        else:
            from .io import as_reference
            from .reference import ReferenceSurface

            ref = as_reference(reference, mesh)
            ref = ref if isinstance(ref, ReferenceSurface) else ReferenceSurface(ref)
            dv = ref.closest(mesh.vertices, exact=True).distances
            corners = ps.per_face_max(dv[mesh.face_indices])
            dev = np.maximum(corners, ref.closest(ps.centroids, exact=True).distances)
            rep.figures["deviation_max_mm"] = float(dev.max() * mm)
            rep.figures["deviation_max_ratio"] = float(dev.max() / mean_edge)
            rep.figures["deviation_corners_max_mm"] = float(corners.max() * mm)
            criteria.append(("deviation", dev * mm, gate.max_deviation * 1000, True))
    if gate.min_edge is not None:
        criteria.append(("min_edge", short * mm, gate.min_edge * 1000, False))
    if gate.max_stretch is not None:
        criteria.append(("stretch", st, float(gate.max_stretch), True))
    if gate.convex:
        criteria.append(("convex", ps.max_angle, 180.0, True))
    for name, values, limit, upper in criteria:
        bad = np.flatnonzero(values > limit if upper else values < limit)
        if name == "convex":
            bad = np.flatnonzero(values >= limit - 1e-9)
        bad = bad[np.argsort(-values[bad] if upper else values[bad], kind="stable")]
        rep.failures.extend(
            GateFailure(str(ids[f]), int(f), name, float(values[f]), float(limit)) for f in bad
        )
    return rep


#: [gate] config keys -> Gate fields (lengths in millimetres)
_CONFIG_KEYS = {
    "max_flatness_mm": "max_flatness",
    "max_deviation_mm": "max_deviation",
    "min_edge_mm": "min_edge",
    "max_stretch": "max_stretch",
    "convex": "convex",
}


def gate_from_config(section: dict) -> Gate:
    """A :class:`Gate` from a config's ``[gate]`` table (``max_flatness_mm``, ``max_deviation_mm``,
    ``min_edge_mm``, ``max_stretch``, ``convex``; a key left out keeps its default, ``false`` for a
    limit turns it off)."""
    kw = {}
    for key, value in section.items():
        if key == "enabled":
            continue
        name = _CONFIG_KEYS.get(key)
        if name is None:
            raise ConfigError(f"gate.{key}: unknown key; allowed: {', '.join(_CONFIG_KEYS)}")
        if name == "convex":
            kw[name] = bool(value)
        elif value is False:
            kw[name] = None
        else:
            v = float(value)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"gate.{key}: {value!r} must be a number >= 0")
            kw[name] = v / 1000 if key.endswith("_mm") else v
    return Gate(**kw)
