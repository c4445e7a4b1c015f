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
hookimpl            decorator for plugin hook implementations
"""

from __future__ import annotations

__version__ = "0.1.0"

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
]

# Public functions that live in heavier modules are imported on first use.
# Each entry: attribute -> "module:object".
_LAZY = {
    "optimize": "polypat.optimize:optimize",
    "run": "polypat.pipeline:run",
    "generate": "polypat.patterns:generate",
    "list_patterns": "polypat.patterns:list_patterns",
    "batch": "polypat.batch:batch",
    "surface": "polypat.surfaces:get",
    "list_surfaces": "polypat.surfaces:list_surfaces",
    "make_base": "polypat.basemesh:make_base",
}


def __getattr__(name):
    target = _LAZY.get(name)
    if target is None:
        raise AttributeError(f"module 'polypat' has no attribute {name!r}")
    import importlib

    module, obj = target.split(":")
    value = getattr(importlib.import_module(module), obj)
    globals()[name] = value
    return value
