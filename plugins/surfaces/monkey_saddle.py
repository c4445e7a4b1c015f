"""Monkey saddle ``z = a (x^3 - 3 x y^2)``: three valleys, a flat umbilic at the origin."""

from __future__ import annotations

from polypat.errors import ConfigError
from polypat.surfaces import HeightField


class MonkeySaddle(HeightField):
    """Height field over ``[-size/2, size/2]^2`` with ``z(size/2, 0) = height``."""

    name = "monkey-saddle"
    description = (
        "monkey saddle z = a (x^3 - 3xy^2) over a size x size square, z(size/2, 0) = height"
    )
    defaults = {"size": 10.0, "height": 2.0}

    def _setup(self):
        if self.params["size"] <= 0:
            raise ConfigError("monkey saddle size must be positive")
        self._a = self.params["height"] / (self.params["size"] / 2) ** 3

    @property
    def domain(self):
        s = self.params["size"] / 2
        return (-s, s), (-s, s)

    def height(self, x, y):
        return self._a * (x**3 - 3 * x * y**2)

    def height_derivatives(self, x, y):
        a = self._a
        return (3 * a * (x * x - y * y), -6 * a * x * y, 6 * a * x, -6 * a * y, -6 * a * x)
