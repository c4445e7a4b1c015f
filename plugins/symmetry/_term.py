"""Shared machinery of the symmetry energy terms: configuration lookup and axis normals."""

from __future__ import annotations

import numpy as np

from polypat.errors import ConfigError
from polypat.optimization import EnergyTerm
from polypat.registry import get_registry
from polypat.symmetry import SymmetryConfig, center_vertices, from_mesh


def flag(value, what: str) -> bool:
    """True or False, or a ConfigError naming the option (the string "false" is true to bool())."""
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(f"{what} must be true or false, got {value!r}")
    return bool(value)


def _unit(X: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(X, axis=-1, keepdims=True)
    return X / np.where(n > 1e-300, n, 1.0)


class SymmetryTermBase(EnergyTerm):
    """Base of the symmetry terms: resolves the configuration and the center points.

    Options
    -------
    config : SymmetryConfig, optional
        The pairs; default: ``problem.mesh.metadata['symmetry']`` restricted to the
        kinds this term enforces.
    euclidean : bool, optional
        Override the configuration's Euclidean flag.
    """

    default_weight = 0.01
    units = "length"
    role = "regularizer"
    #: the generator attribute ``energy`` that selects kinds for this term
    energy_name = ""

    def __init__(
        self, problem, *, config: SymmetryConfig | None = None, euclidean: bool | None = None
    ):
        mesh = problem.mesh
        if config is None:
            stored = from_mesh(mesh)
            if stored is None:
                raise ConfigError(
                    f"energy term {self.name!r} needs symmetry pairs: pass config= or configure the "
                    "pattern's symmetries first (polypat.symmetry.configure / --symmetry)"
                )

            reg = get_registry()
            mine = [k for k in stored.kinds if reg.get("symmetry", k).factory().energy == self.name]
            config = stored.select(mine)
        if config.pairs.size and config.pairs.max() >= mesh.n_vertices:
            raise ConfigError(
                f"energy term {self.name!r}: symmetry pairs reference vertices out of range"
            )
        self.config = config
        self.euclidean = (
            bool(config.euclidean)
            if euclidean is None
            else flag(euclidean, f"{self.name}: euclidean")
        )
        self.mesh = mesh
        self.pairs = config.pairs.astype(np.int64).reshape(-1, 2)
        self.pc = config.pair_center.astype(np.int64)
        self.cidx, self.cw = center_vertices(mesh, config.center_element, config.center_index)
        self._hit = None

    # -------------------------------------------------------------- helpers
    def centers_at(self, V: np.ndarray) -> np.ndarray:
        return np.einsum("km,kmd->kd", self.cw, V[self.cidx])

    def mesh_normals_at_centers(self, V: np.ndarray) -> np.ndarray:
        """Normals of the current mesh at the centers (face normal / mean of incident faces)."""
        m = self.mesh.with_vertices(V)
        fn = m.face_normals
        el, ix = self.config.center_element, self.config.center_index
        out = np.zeros((len(ix), 3))
        f = el == 2
        out[f] = fn[ix[f]]
        e = el == 1
        if e.any():
            ef = m.edge_faces[ix[e]]
            out[e] = np.where(ef[:, :1] >= 0, fn[np.maximum(ef[:, 0], 0)], 0) + np.where(
                ef[:, 1:] >= 0, fn[np.maximum(ef[:, 1], 0)], 0
            )
        v = el == 0
        if v.any():
            vn = m.vertex_normals
            out[v] = vn[ix[v]]
        return _unit(out)

    def reference_normals(self, problem, V: np.ndarray) -> np.ndarray:
        """``n_k*``: the reference normal at the closest point to each center (mesh normal without a reference)."""
        mn = self.mesh_normals_at_centers(V)
        if problem.reference is None or not len(mn):
            return mn
        C = self.centers_at(V)
        self._hit = problem.reference.closest(C, hint=self._hit)
        n = _unit(np.asarray(self._hit.normals, dtype=float))
        # orient like the previous estimate (at the start: like the pattern). The sign enters the
        # axis gauge a_k . n_k* = 1, so it must not follow a face that is about to flip.
        prev = getattr(self, "_n_prev", None)
        ref_dir = mn if prev is None or prev.shape != n.shape else prev
        s = np.sign(np.einsum("ij,ij->i", n, ref_dir))
        n = n * np.where(s == 0, 1.0, s)[:, None]
        self._n_prev = n
        return n

    def info(self) -> dict:
        return {
            **super().info(),
            "centers": int(self.config.n_centers),
            "pairs": int(len(self.pairs)),
            "kinds": list(self.config.kinds),
            "euclidean": self.euclidean,
        }
