"""The plugin contract: every hook a polypat plugin may implement.

A plugin is a module (or object) registered under the ``polypat`` entry-point
group. It implements any of the hooks below with :data:`hookimpl`, each
returning a list of descriptor objects from :mod:`polypat.descriptors`::

    # my_plugin.py
    from polypat import hookimpl, PatternDescriptor

    @hookimpl
    def polypat_register_patterns():
        return [PatternDescriptor(name="mine", description="...", factory=MyOperator,
                                  produces={"hex": "my-pattern"})]

and in the plugin's ``pyproject.toml``::

    [project.entry-points.polypat]
    mine = "my_plugin"

Hooks take no arguments and are called once per process, when the registry is
built (the first :func:`polypat.get_registry`); the core indexes the results by
name and rejects duplicates. A hook that raises or returns something other than
a list of its descriptor class leaves the whole plugin out (``polypat plugins``
lists it with the error). What each factory is given and must return is below.
"""

from __future__ import annotations

import pluggy

__all__ = ["hookspec", "hookimpl", "PROJECT"]

PROJECT = "polypat"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)
"""Decorator for a plugin's hook implementations (``@hookimpl def polypat_register_patterns(): ...``)."""


@hookspec
def polypat_register_patterns():
    """Return a list of :class:`~polypat.descriptors.PatternDescriptor`.

    :func:`polypat.generate` calls ``factory()`` (no arguments) and then
    ``apply(base, *, boundary, hand, base_kind, **options) -> PolyMesh`` with the
    base mesh (:class:`~polypat.PolyMesh`, user units), ``boundary`` (``"complete"`` or
    ``"close"``), ``hand`` (``"right"`` or ``"left"``), ``base_kind`` (``"tri"``,
    ``"quad"``, ``"hex"`` or None) and the user's operator options (``attributes=``: base
    vertex attributes to carry); accept ``**options`` for those you ignore. The result must
    be a valid PolyMesh (:meth:`~polypat.PolyMesh.validate`; else a ``PluginError``) and
    should tag every vertex and face with its provenance (:mod:`polypat.provenance`: tile
    types, strips and symmetries are derived from it). ``metadata`` ``pattern``,
    ``operator``, ``base_kind`` are filled in where missing.
    """


@hookspec
def polypat_register_symmetries():
    """Return a list of :class:`~polypat.descriptors.SymmetryDescriptor`.

    ``factory()`` (no arguments) returns a generator object with the attributes
    ``element`` (``"vertex"``, ``"edge"`` or ``"face"``: what the centers index) and
    ``energy`` (registry name of the energy term enforcing it, e.g. ``"symmetry-axial"``),
    and the methods ``centers(mesh, *, strips=None, element=None, tile_type=None) ->
    (n,) int`` and ``pairs(mesh, centers, *, ring=True) -> (pairs (P, 2) int vertex
    indices, local_center (P,) int positions in centers)``; optional ``uses_strips = True``
    (``pairs`` then also gets ``strips=``) and ``strip_companion`` (another kind added with
    strips). Called by :func:`polypat.symmetry.configure` and ``suggest`` through
    :func:`polypat.symmetry.generator`, which checks all this (else a ``PluginError``); details in
    :mod:`polypat.symmetry`.
    """


@hookspec
def polypat_register_strip_generators():
    """Return a list of :class:`~polypat.descriptors.StripDescriptor` (see :mod:`polypat.strips`
    for the generator object ``factory()`` returns; its ``decompose`` must return a
    :class:`~polypat.strips.StripDecomposition` that :func:`polypat.strips.check` finds valid,
    else a ``PluginError``)."""


@hookspec
def polypat_register_energy_terms():
    """Return a list of :class:`~polypat.descriptors.EnergyTermDescriptor`.

    :func:`polypat.optimization.optimize` calls ``factory(problem, **options)`` once per run with
    the :class:`~polypat.optimization.Problem` (normalized frame: the mean edge is 1; convert
    user-frame lengths and points with ``problem.frame``) and the term's options from
    ``terms={name: options}`` / ``term_options=``; it must return an energy term
    (:class:`polypat.optimization.EnergyTerm`: ``groups``, ``update``, ``residuals`` with
    ``r`` (rows,) and ``J`` (rows, k) float arrays per group). Check the Jacobian with
    :func:`polypat.optimization.check_jacobian`.

    What a factory may use of the problem: ``problem.mesh`` (the pattern, normalized frame),
    ``problem.frame``, ``problem.reference`` (a :class:`~polypat.reference.ReferenceSurface` or
    None), ``problem.fixed_vertices`` (bool mask), ``problem.add_variables(name, init, ...)`` for
    auxiliary variables, ``problem.face_normals()`` (the shared normal block) and
    ``problem.vertex_cols(vertices)`` / ``problem.cols(name)`` in ``groups``. The layout is frozen
    after every term is built: a factory must not call ``problem.initial_x()`` or ``freeze()``
    (a ``PluginError`` naming the term says so).
    """


@hookspec
def polypat_register_solvers():
    """Return a list of :class:`~polypat.descriptors.SolverDescriptor`.

    :func:`polypat.optimization.optimize` (``solver=NAME``; pipeline ``[optimize] solver``) calls
    ``factory(**solver_options)`` and then ``solve(problem, *, iterations, tolerance,
    step_tolerance, callback, verbose)`` with the set-up :class:`~polypat.optimization.Problem`
    (``update``, ``linearize``, ``energy``, ``initial_x``); it must return a
    :class:`~polypat.optimization.SolverOutcome` whose ``history`` entries carry at least
    ``iteration``, ``energy``, ``planarity_max`` and ``step`` (what progress lines print;
    :func:`polypat.metrics.planarity` measures the faces) and call ``callback(entry)`` after
    each iteration, stopping when it returns True.
    """


@hookspec
def polypat_register_formats():
    """Return a list of :class:`~polypat.descriptors.FormatDescriptor` (``reader`` and ``writer``
    signatures are on the descriptor)."""


@hookspec
def polypat_register_surfaces():
    """Return a list of :class:`~polypat.descriptors.SurfaceDescriptor`.

    ``factory(**params)`` (``polypat.surface(name, **params)``, CLI ``--param k=v``) returns a
    :class:`polypat.surfaces.ParametricSurface`: subclass it (or ``HeightField``), set
    ``name``, ``description``, ``defaults`` (parameter -> default, metres) and implement
    ``domain`` and ``_map(u, v)`` with numpy functions that accept complex input.
    :func:`polypat.surfaces.get` checks the result (a finite domain; ``_map`` gives finite
    ``(x, y, z)`` of the parameters' shape on a 3 x 3 grid over it), else a ``PluginError``.
    """


@hookspec
def polypat_register_panel_writers():
    """Return a list of :class:`~polypat.descriptors.PanelWriterDescriptor`.

    ``factory()`` returns ``write(result, folder) -> list of paths``: the
    :class:`polypat.fabrication.PanelResult` (``result.panels`` outlines and figures in model units,
    ``result.schedule()`` rows and ``result.sheets`` in the display ``result.units``) written into
    ``folder``, a temporary folder that :func:`polypat.fabrication.write_panels` moves into place when
    every writer has finished. ``polypat panels`` runs every installed writer.
    """
