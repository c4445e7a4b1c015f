"""Shared bits of the comparison regularizers."""

from __future__ import annotations

from polypat.optimization import EnergyTerm


class Regularizer(EnergyTerm):
    """Base: keeps the problem and the initial (normalized) vertex positions."""

    default_weight = 0.01
    units = "length"
    role = "regularizer"

    def __init__(self, problem):
        self.problem = problem
        self.mesh = problem.mesh
        self.V0 = problem.mesh.vertices.copy()
        self._sv = None

    def _V(self, x):
        return self.problem.vertices_of(x)
