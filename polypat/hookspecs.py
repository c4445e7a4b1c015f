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

Hooks take no arguments and are called once, when the registry is built;
the core indexes the results by name and rejects duplicates.
"""

from __future__ import annotations

import pluggy

__all__ = ["hookspec", "hookimpl", "PROJECT"]

PROJECT = "polypat"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def polypat_register_patterns():
    """Return a list of :class:`~polypat.descriptors.PatternDescriptor`.

    ``factory(**options)`` must return an object with
    ``apply(base: PolyMesh, **options) -> PolyMesh`` that tags every output
    vertex and face with its provenance (see :mod:`polypat.provenance`).
    """


@hookspec
def polypat_register_symmetries():
    """Return a list of :class:`~polypat.descriptors.SymmetryDescriptor`."""


@hookspec
def polypat_register_strip_generators():
    """Return a list of :class:`~polypat.descriptors.StripDescriptor`."""


@hookspec
def polypat_register_energy_terms():
    """Return a list of :class:`~polypat.descriptors.EnergyTermDescriptor`.

    ``factory(problem, **options)`` must return an energy term
    (see :class:`polypat.optimize.EnergyTerm`).
    """


@hookspec
def polypat_register_solvers():
    """Return a list of :class:`~polypat.descriptors.SolverDescriptor`."""


@hookspec
def polypat_register_formats():
    """Return a list of :class:`~polypat.descriptors.FormatDescriptor`."""


@hookspec
def polypat_register_surfaces():
    """Return a list of :class:`~polypat.descriptors.SurfaceDescriptor`."""
