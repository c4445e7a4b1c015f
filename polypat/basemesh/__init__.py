"""Base meshes: coarse tri / quad / hex meshes on a reference surface.

Two routes, as in practice (see the paper's Sec. 5, "Pre-processing"):

Parametric surfaces (:func:`parametric_base`)
    A regular lattice from :mod:`polypat.lattice` is laid out in the
    parameter domain (welded across periodic seams, so a torus or cyclide
    gets a closed lattice without singularities), sized from the first
    fundamental form so the cells are close to isotropic in 3D, and lifted
    with ``X(u, v)``. Where the natural chart is far from isometric (the
    Dupin cyclide) each parameter is first reparametrized by mean arc length.
    ``align='curvature'`` turns the lattice so its axes follow the principal
    curvature directions as well as one global rotation can (open surfaces);
    charts made of curvature lines are aligned already. ``align='diagonal'``
    turns a quad lattice by 45 degrees in the chart (the layout for (4,8,8)).

    A lattice without singularities keeps a fixed cell count around every
    closed parameter line, so on the default Dupin cyclide (curvature circles
    of radius 6-14 m and 2.5-5.5 m) the edge lengths vary with the circles:
    CV 0.25 (hex); equal lengths there would need anisotropic cells.

Triangle meshes (:func:`mesh_base`), e.g. a user's scan
    ``tri``: isotropic remeshing (gpytoolbox's Botsch-Kobbelt
    ``remesh_botsch``); ``hex``: the centroid dual of such a triangle mesh
    (hex-dominant: 5- and 7-gons at valence-5/7 vertices); or the
    field-aligned route (Instant Meshes via ``pyinstantmeshes``) for
    ``quad`` and ``hex`` with far fewer singularities. Both packages are
    dependencies of polypat (installed with it).

Every result carries ``metadata['base']``: a :func:`base_report` with the
edge-length coefficient of variation and the singularity count.

The package's modules: :mod:`.kinds` (the kinds and the checked size of a base),
:mod:`.parametric` (lattices on parametric surfaces), :mod:`.remesh` (the remeshers),
:mod:`.repair` (doublets, folds, the centroid dual), :mod:`.report` (what a base reports) and
:mod:`.build` (:func:`mesh_base`, :func:`make_base`).
"""

from __future__ import annotations

# names outside __all__ (used by the CLI and tests) are re-exported as "name as name"
from .build import make_base, mesh_base
from .kinds import KINDS
from .kinds import MAX_MESH_BASE_FACES as MAX_MESH_BASE_FACES
from .kinds import REGULAR as REGULAR
from .kinds import REMESH_HINT as REMESH_HINT
from .parametric import ArcLengthChart, parametric_base
from .remesh import ALIGNMENT_SLACK as ALIGNMENT_SLACK
from .remesh import principal_alignment as principal_alignment
from .remesh import principal_directions as principal_directions
from .remesh import remesh_field_aligned, remesh_isotropic
from .repair import _flipped as _flipped
from .repair import _queries as _queries
from .repair import centroid_dual
from .repair import dissolve_doublets as dissolve_doublets
from .repair import unfold as unfold
from .report import base_report, singularities

__all__ = [
    "KINDS",
    "ArcLengthChart",
    "parametric_base",
    "mesh_base",
    "remesh_isotropic",
    "remesh_field_aligned",
    "centroid_dual",
    "singularities",
    "base_report",
    "make_base",
]
