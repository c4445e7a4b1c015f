"""Torus of revolution (closed, genus 1), charted by its curvature lines."""

from __future__ import annotations

import numpy as np

from polypat.errors import ConfigError
from polypat.surfaces import ParametricSurface, PrincipalCurvatures


class Torus(ParametricSurface):
    """``X(u, v) = ((R + r cos v) cos u, (R + r cos v) sin u, r sin v)``, both periodic.

    ``u`` runs around the axis (z), ``v`` around the tube; the parameter lines
    are the principal curvature lines.
    """

    name = "torus"
    description = "torus of revolution, radii R (axis to tube centre) and r (tube), metres"
    defaults = {"R": 8.0, "r": 3.0}
    periodic = (True, True)
    curvature_chart = True

    def _setup(self):
        R, r = self.params["R"], self.params["r"]
        if not 0 < r < R:
            raise ConfigError(f"torus needs 0 < r < R, got R={R}, r={r}")

    @property
    def domain(self):
        return (0.0, 2 * np.pi), (0.0, 2 * np.pi)

    def _map(self, u, v):
        R, r = self.params["R"], self.params["r"]
        w = R + r * np.cos(v)
        return w * np.cos(u), w * np.sin(u), r * np.sin(v)

    def principal_curvatures(self, u, v) -> PrincipalCurvatures:
        """Closed form: ``-cos v / (R + r cos v)`` along ``u``, ``-1/r`` along ``v``."""
        R, r = self.params["R"], self.params["r"]
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        ku = -np.cos(v) / (R + r * np.cos(v))
        kv = np.full_like(ku, -1.0 / r)
        du = np.stack([-np.sin(u), np.cos(u), np.zeros_like(u)], -1)
        dv = np.stack([-np.sin(v) * np.cos(u), -np.sin(v) * np.sin(u), np.cos(v)], -1)
        first = (ku >= kv)[..., None]
        one, zero = np.ones_like(u), np.zeros_like(u)
        uvu, uvv = np.stack([one, zero], -1), np.stack([zero, one], -1)
        return PrincipalCurvatures(
            np.maximum(ku, kv),
            np.minimum(ku, kv),
            np.where(first, du, dv),
            np.where(first, dv, du),
            np.where(first, uvu, uvv),
            np.where(first, uvv, uvu),
        )
