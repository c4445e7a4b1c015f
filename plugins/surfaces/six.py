"""Architectural "six": a vault swept along a spiral plan shaped like the numeral 6."""

from __future__ import annotations

import numpy as np

from polypat.errors import ConfigError
from polypat.surfaces import ParametricSurface


class SixShape(ParametricSurface):
    """A parabolic vault swept along an inward spiral (1.25 turns): a "6" in plan.

    Plan curve ``p(u) = R(u) (cos u, sin u)`` for ``0 <= u <= turns * 2 pi``
    with the radius shrinking linearly from ``R0`` (the tail) to ``R1`` (the
    loop); across it the section ``z = H(u) (1 - v^2)``, ``-1 <= v <= 1``,
    spans ``2 * half_width`` and rises from ``H0`` to ``H1``. The crown is
    synclastic where the plan turns towards the section's concave side and
    anticlastic on the outer side: positive, negative and transition regions.
    """

    name = "six"
    description = (
        "architectural six-like shape: parabolic vault swept along a 1.25-turn spiral plan (metres)"
    )
    defaults = {"R0": 18.0, "R1": 8.0, "half_width": 3.0, "H0": 3.0, "H1": 6.0, "turns": 1.25}

    def _setup(self):
        p = self.params
        if not (p["R0"] > 0 and p["R1"] > p["half_width"] > 0 and p["turns"] > 0):
            raise ConfigError("six shape needs R0 > 0, R1 > half_width > 0 and turns > 0")
        if p["turns"] > 1:
            gap = abs(p["R0"] - p["R1"]) / p["turns"]
            if gap <= 2 * p["half_width"]:
                raise ConfigError(
                    f"six shape arms overlap: radius drops {gap:.3g} m per turn, "
                    f"the vault is {2 * p['half_width']:.3g} m wide"
                )

    @property
    def domain(self):
        return (0.0, 2 * np.pi * self.params["turns"]), (-1.0, 1.0)

    def _map(self, u, v):
        p = self.params
        U = 2 * np.pi * p["turns"]
        R = p["R0"] + (p["R1"] - p["R0"]) * u / U
        dR = (p["R1"] - p["R0"]) / U
        cu, su = np.cos(u), np.sin(u)
        tx, ty = dR * cu - R * su, dR * su + R * cu
        n = np.sqrt(tx * tx + ty * ty)
        nx, ny = -ty / n, tx / n  # left normal of the plan curve
        H = p["H0"] + (p["H1"] - p["H0"]) * u / U
        w = p["half_width"]
        return R * cu + w * v * nx, R * su + w * v * ny, H * (1 - v * v)
