"""polypat's built-in plugins (installed as the ``polypat_plugins`` package).

Each subpackage is one plugin, registered through the ``polypat`` entry-point
group exactly as a third-party plugin would be (see ``pyproject.toml``):

patterns   pattern operators (identity, dual, ambo, truncate, expand, bevel, snub, ...)
strips     strip decompositions
symmetry   symmetry generators (vertex, edge-midpoint, face, edge, tangential)
energies   optimizer energy terms (planarity, closeness, degeneracy, symmetry, comparison regularizers)
solvers    optimization solvers (guided projection)
surfaces   parametric reference surfaces

The core (``polypat``) never imports these modules; only the registry loads them.
"""
