"""polypat: polyhedral patterns on freeform surfaces.

Turn a coarse triangle, quad or hex mesh on a reference surface into a
semi-regular pattern with planar faces (Jiang, Tang, Vaxman, Wonka, Pottmann:
"Polyhedral Patterns", SIGGRAPH Asia 2015).

Public API
----------
PolyMesh            the polygon mesh model
load, load_all, save    file I/O (USD native; OBJ, OFF, PLY; trimesh formats for reading)
load_reference      read a reference surface, checked for what surface queries need
get_registry        the plugin registry (patterns, energies, solvers, formats, ...)
optimize            :func:`polypat.optimization.optimize` (the package
                    :mod:`polypat.optimization` holds ``EnergyTerm``, ``DEFAULT_TERMS``, ...)
batch               :func:`polypat.batching.batch` (the package module :mod:`polypat.batching`
                    holds ``BatchResult``, ``expand``, ...)
panels              :func:`polypat.fabrication.panels` (flat panels, IDs, schedule, types, sheets)
gate                :func:`polypat.quality_gate.check` (the quality gate in real units)
generate, run, make_base, surface, ...   see ``__all__``; the submodules ``polypat.metrics``,
                    ``polypat.render``, ``polypat.strips``, ``polypat.symmetry``, ... load on first use
hookimpl            decorator for plugin hook implementations
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ._version import __version__

# Make polypat's USD schema known to USD before anything builds USD's schema
# registry (cheap: no pxr import if pxr is not loaded yet; see polypat.io.usd_schema).
from .io import usd_schema as _usd_schema

_usd_schema.register()

from .descriptors import (
    EnergyTermDescriptor,
    FormatDescriptor,
    PatternDescriptor,
    SolverDescriptor,
    StripDescriptor,
    SurfaceDescriptor,
    SymmetryDescriptor,
)
from .errors import (
    ConfigError,
    FormatError,
    MeshError,
    OptimizationError,
    PatternError,
    PluginError,
    PolypatError,
)
from .hookspecs import hookimpl
from .io import load, load_all, load_reference, save
from .mesh import PolyMesh
from .registry import get_registry
from .validation import ValidationReport, validate

__all__ = [
    "optimize",
    "__version__",
    "PolyMesh",
    "load",
    "load_all",
    "load_reference",
    "save",
    "validate",
    "ValidationReport",
    "get_registry",
    "hookimpl",
    "PolypatError",
    "MeshError",
    "FormatError",
    "PluginError",
    "ConfigError",
    "PatternError",
    "OptimizationError",
    "PatternDescriptor",
    "SymmetryDescriptor",
    "StripDescriptor",
    "EnergyTermDescriptor",
    "SolverDescriptor",
    "FormatDescriptor",
    "SurfaceDescriptor",
    "run",
    "batch",
    "generate",
    "list_patterns",
    "surface",
    "list_surfaces",
    "make_base",
    "panels",
    "gate",
    "view",
]

# Public functions that live in heavier modules are imported on first use (start-up cost:
# scipy.sparse, libigl, embree). Each entry: attribute -> "module:object". Type checkers see
# the same names through the imports below.
_LAZY = {
    "optimize": "polypat.optimization:optimize",
    "run": "polypat.pipeline:run",
    "generate": "polypat.patterns:generate",
    "list_patterns": "polypat.patterns:list_patterns",
    "batch": "polypat.batching:batch",
    "surface": "polypat.surfaces:get",
    "list_surfaces": "polypat.surfaces:list_surfaces",
    "make_base": "polypat.basemesh:make_base",
    "panels": "polypat.fabrication:panels",
    "gate": "polypat.quality_gate:check",
    "view": "polypat.viewer:view",
}

if TYPE_CHECKING:
    from .basemesh import make_base as make_base
    from .batching import batch as batch
    from .quality_gate import check as gate
    from .optimization import optimize as optimize
    from .patterns import generate as generate
    from .fabrication import panels as panels
    from .patterns import list_patterns as list_patterns
    from .pipeline import run as run
    from .surfaces import get as surface
    from .surfaces import list_surfaces as list_surfaces
    from .viewer import view as view


# Submodules named in the docs, importable on attribute access (``polypat.metrics.compute``).
_SUBMODULES = (
    "analysis",
    "basemesh",
    "batching",
    "lattice",
    "metrics",
    "optimization",
    "patterns",
    "pipeline",
    "provenance",
    "reference",
    "render",
    "strips",
    "surfaces",
    "symmetry",
)


def __getattr__(name: str) -> Any:
    target = _LAZY.get(name) or (f"polypat.{name}" if name in _SUBMODULES else None)
    if target is None:
        raise AttributeError(f"module 'polypat' has no attribute {name!r}")
    module, _, obj = target.partition(":")
    value = importlib.import_module(module)
    if obj:
        value = getattr(value, obj)
    globals()[name] = value
    return value
