"""Corner arithmetic shared by the pair generators (vectorized)."""

from __future__ import annotations

import numpy as np


def advance(mesh, corners: np.ndarray, k) -> np.ndarray:
    """The corner ``k`` steps further along the face of each corner (k may be an array)."""
    corners = np.asarray(corners, dtype=np.int64)
    f = mesh.corner_face[corners]
    n = mesh.face_counts[f]
    return mesh.face_offsets[f] + (mesh.corner_position[corners] + np.asarray(k)) % n


def walk_pairs(
    mesh, ca: np.ndarray, cb: np.ndarray, center: np.ndarray, ks, reverse_b: bool = False
):
    """Pair vertex ``advance(ca, k)`` with ``advance(cb, +-k)`` for each k in ``ks`` (same-degree faces only).

    ``ks`` is a function of the face degree n returning the step list.
    Returns (pairs (P, 2), center (P,)).
    """
    ca, cb, center = (np.asarray(a, dtype=np.int64) for a in (ca, cb, center))
    ok = (ca >= 0) & (cb >= 0)
    ca, cb, center = ca[ok], cb[ok], center[ok]
    na = mesh.face_counts[mesh.corner_face[ca]]
    nb = mesh.face_counts[mesh.corner_face[cb]]
    same = na == nb
    ca, cb, center, n = ca[same], cb[same], center[same], na[same]
    P, C = [], []
    for deg in np.unique(n):
        s = n == deg
        for k in ks(int(deg)):
            a = mesh.face_indices[advance(mesh, ca[s], k)]
            b = mesh.face_indices[advance(mesh, cb[s], -k if reverse_b else k)]
            P.append(np.stack([a, b], 1))
            C.append(center[s])
    if not P:
        return np.zeros((0, 2), np.int64), np.zeros(0, np.int64)
    return np.concatenate(P), np.concatenate(C)


def unique_pairs(pairs, center):
    """Drop self-pairs and duplicates (per center, order-insensitive).

    ``pairs`` and ``center`` may be arrays or lists of arrays (concatenated; empty lists allowed).
    """
    if isinstance(pairs, list):
        pairs = np.concatenate(pairs) if pairs else np.zeros((0, 2), np.int64)
        center = np.concatenate(center) if center else np.zeros(0, np.int64)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    center = np.asarray(center, dtype=np.int64)
    keep = pairs[:, 0] != pairs[:, 1]
    pairs, center = pairs[keep], center[keep]
    if not len(pairs):
        return pairs, center
    lo, hi = pairs.min(1), pairs.max(1)
    key = np.stack([center, lo, hi], 1)
    _, first = np.unique(key, axis=0, return_index=True)
    first = np.sort(first)
    return pairs[first], center[first]
