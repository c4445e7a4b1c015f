"""Descriptor objects that plugins return from registration hooks.

A descriptor is a small frozen record: a unique ``name``, a one-line
``description`` and a ``factory`` that builds the working object. The registry
indexes descriptors by name per kind and rejects duplicates. Plugins never need
to subclass anything in the core beyond returning these records.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

__all__ = [
    "Descriptor",
    "PatternDescriptor",
    "SymmetryDescriptor",
    "StripDescriptor",
    "EnergyTermDescriptor",
    "SolverDescriptor",
    "FormatDescriptor",
    "SurfaceDescriptor",
    "PanelWriterDescriptor",
    "KINDS",
]


@dataclass(frozen=True)
class Descriptor:
    """Common fields of every plugin-provided component.

    Attributes
    ----------
    name : str
        Unique name within its kind (``"ambo"``, ``"planarity"``, ...).
    description : str
        One line shown by ``polypat plugins`` and ``--list`` options.
    factory : callable
        Builds the component; its signature is defined per kind (see the hookspecs).
    aliases : tuple of str
        Other names the component answers to.
    """

    name: str
    description: str
    factory: Callable[..., Any]
    aliases: tuple[str, ...] = ()

    kind = "component"

    def info(self) -> dict:
        """JSON-friendly summary."""
        return {"name": self.name, "description": self.description, "aliases": list(self.aliases)}


@dataclass(frozen=True)
class PatternDescriptor(Descriptor):
    """A pattern operator (Conway-style topological rule).

    Attributes
    ----------
    produces : mapping of str to str
        Base mesh kind (``"tri"``, ``"quad"``, ``"hex"``) -> the target pattern name
        the operator makes from it (``"3.4.6.4"``, ``"4.8.8*"``, ...).
    chiral : bool
        True if the operator has a hand (snub, gyro).

    ``factory(**options)`` returns an object with
    ``apply(base: PolyMesh, **options) -> PolyMesh``.
    """

    produces: Mapping[str, str] = field(default_factory=dict)
    chiral: bool = False
    kind = "pattern"

    def info(self) -> dict:
        return {**super().info(), "produces": dict(self.produces), "chiral": self.chiral}


@dataclass(frozen=True)
class SymmetryDescriptor(Descriptor):
    """A symmetry generator: which vertex pairs are symmetric about which centers.

    ``factory(**options)`` returns an object producing symmetry pairs for a pattern.
    """

    center: str = ""  # "vertex", "edge-midpoint", "face", "edge"
    kind = "symmetry"

    def info(self) -> dict:
        return {**super().info(), "center": self.center}


@dataclass(frozen=True)
class StripDescriptor(Descriptor):
    """A strip-decomposition generator."""

    kind = "strips"


@dataclass(frozen=True)
class EnergyTermDescriptor(Descriptor):
    """An energy term of the optimizer (residuals and their Jacobian).

    Attributes
    ----------
    default_weight : float
        The weight used when the user gives none (the paper's defaults).
    role : str
        ``"core"`` (planarity, closeness), ``"degeneracy"`` or ``"regularizer"``.
    """

    default_weight: float = 1.0
    role: str = "regularizer"
    kind = "energy"

    def info(self) -> dict:
        return {**super().info(), "default_weight": self.default_weight, "role": self.role}


@dataclass(frozen=True)
class SolverDescriptor(Descriptor):
    """An optimization solver; ``factory(**options)`` returns an object with ``solve(problem)``."""

    kind = "solver"


@dataclass(frozen=True)
class FormatDescriptor(Descriptor):
    """A mesh file format.

    Attributes
    ----------
    extensions : tuple of str
        Lower-case file endings with the dot (``(".obj",)``).
    reader : callable or None
        ``reader(path, **options) -> list[PolyMesh]`` (every mesh in the file).
    writer : callable or None
        ``writer(path, meshes: list[PolyMesh], **options)``; must write atomically.
    polygons : bool
        True if the format keeps n-gons (False: triangles only).
    multiple : bool
        True if one file can hold several named meshes.
    records_up_axis : bool
        True if the format's files say which way is up (USD's ``upAxis``; glTF is Y-up by
        definition): its reader turns Y-up points to polypat's Z-up and records
        ``metadata["source_up_axis"]``, its writer turns them back. For the other formats
        (False) :func:`polypat.io.save` writes meshes read as Y-up back Y-up itself.
    attributes : bool
        True if the writer keeps numeric per-vertex and per-face attributes (PLY, USD), e.g. the
        strip ids ``face_data["polypat:strip"]``.
    metadata : bool
        True if the writer keeps the mesh's metadata (USD): a symmetry configuration (its vertex
        pairs and centres), strip and provenance records. :func:`polypat.io.check_keeps` refuses
        the others where a command's output exists to carry these.
    rewrite_losses : callable or None
        ``rewrite_losses(path, kept: list[PolyMesh]) -> list[str]``: what writing ``kept`` over
        the file ``path`` would lose (one phrase each, empty if nothing), for formats whose files
        hold more than meshes. The output guard (:func:`polypat.io.guard.check_outputs`) calls it
        before a command rewrites an input in place; None: only the other meshes count.
    """

    extensions: tuple[str, ...] = ()
    reader: Callable[..., Any] | None = None
    writer: Callable[..., Any] | None = None
    polygons: bool = True
    multiple: bool = False
    records_up_axis: bool = False
    attributes: bool = False
    metadata: bool = False
    rewrite_losses: Callable[..., list[str]] | None = None
    kind = "format"

    def info(self) -> dict:
        return {
            **super().info(),
            "extensions": list(self.extensions),
            "read": self.reader is not None,
            "write": self.writer is not None,
            "polygons": self.polygons,
            "multiple": self.multiple,
            "records_up_axis": self.records_up_axis,
            "attributes": self.attributes,
            "metadata": self.metadata,
        }


@dataclass(frozen=True)
class SurfaceDescriptor(Descriptor):
    """A parametric reference surface; ``factory(**params)`` returns the surface object."""

    kind = "surface"


@dataclass(frozen=True)
class PanelWriterDescriptor(Descriptor):
    """A panel file writer (``polypat panels``: cutting sheets, schedules).

    ``factory()`` returns ``write(result, folder) -> list of paths`` that writes the
    :class:`polypat.fabrication.PanelResult` ``result`` into the (temporary) ``folder`` and returns the
    files it wrote; :func:`polypat.fabrication.write_panels` moves the folder into place once every
    writer has finished.

    Attributes
    ----------
    extensions : tuple of str
        File endings it writes (``(".dxf",)``).
    """

    extensions: tuple[str, ...] = ()
    kind = "panel_writer"

    def info(self) -> dict:
        return {**super().info(), "extensions": list(self.extensions)}


#: kind name -> (descriptor class, hook name)
KINDS: dict[str, tuple[type, str]] = {
    "pattern": (PatternDescriptor, "polypat_register_patterns"),
    "symmetry": (SymmetryDescriptor, "polypat_register_symmetries"),
    "strips": (StripDescriptor, "polypat_register_strip_generators"),
    "energy": (EnergyTermDescriptor, "polypat_register_energy_terms"),
    "solver": (SolverDescriptor, "polypat_register_solvers"),
    "format": (FormatDescriptor, "polypat_register_formats"),
    "surface": (SurfaceDescriptor, "polypat_register_surfaces"),
    "panel_writer": (PanelWriterDescriptor, "polypat_register_panel_writers"),
}
