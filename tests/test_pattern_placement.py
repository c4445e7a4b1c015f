"""Every operator's default placement pinned to closed forms on a regular planar base.

test_patterns.py checks that primal tiles are regular and dual tiles congruent; a uniform but
wrong placement of a dual passes that. Here the complete tiles' distinct edge lengths (relative to
the longest) and corner angles must be the tiling's own, worked out by hand (unit base edges):

- join, rhombille: rhombi of the base's vertex-centroid-vertex-centroid, one length, 60 / 120 degrees.
- ortho, deltoidal trihexagonal: kites centroid - edge midpoint - vertex - edge midpoint; from a hexagon's
  centroid the inradius sqrt(3)/2, from a midpoint to its vertex 1/2: ratio 1/sqrt(3); 60, 90, 120.
- meta, kisrhombille: triangles centroid - midpoint - vertex: 1/2, sqrt(3)/2, 1; 30, 60, 90.
- kis on triangles, triakis: centroid to corners 1/sqrt(3) against the side 1; 30, 30, 120.
- kis on squares, tetrakis: half diagonal 1/sqrt(2) against the side; 45, 45, 90.
- gyro on hexagons, floret: pentagons with two side lengths at 2 : 1; corners 60 and 120.
- gyro on squares, Cairo: four sides of one length and one of sqrt(3) - 1; 90 and 120.
- the primal operators: one edge length, the corner angles of their regular polygons.
"""

import numpy as np
import pytest

from polypat import generate, lattice
from polypat.provenance import TILE_TYPE

SQ3, SQ2 = np.sqrt(3.0), np.sqrt(2.0)

CASES = [
    # base, operator, distinct edge lengths / longest, distinct corner angles (degrees)
    ("hex", "join", [1.0], [60, 120]),
    ("tri", "join", [1.0], [60, 120]),
    ("hex", "ortho", [1 / SQ3, 1.0], [60, 90, 120]),
    ("tri", "ortho", [1 / SQ3, 1.0], [60, 90, 120]),
    ("hex", "meta", [0.5, SQ3 / 2, 1.0], [30, 60, 90]),
    ("tri", "meta", [0.5, SQ3 / 2, 1.0], [30, 60, 90]),
    ("tri", "kis", [1 / SQ3, 1.0], [30, 120]),
    ("quad", "kis", [1 / SQ2, 1.0], [45, 90]),
    ("hex", "gyro", [0.5, 1.0], [60, 120]),
    ("tri", "gyro", [0.5, 1.0], [60, 120]),
    ("quad", "gyro", [SQ3 - 1, 1.0], [90, 120]),
    ("hex", "snub", [1.0], [60, 120]),
    ("tri", "snub", [1.0], [60, 120]),
    ("quad", "snub", [1.0], [60, 90]),
    ("hex", "ambo", [1.0], [60, 120]),
    ("hex", "truncate", [1.0], [60, 150]),
    ("quad", "truncate", [1.0], [90, 135]),
    ("hex", "expand", [1.0], [60, 90, 120]),
    ("hex", "bevel", [1.0], [90, 120, 150]),
]


def _distinct(values, tol):
    v = np.sort(np.asarray(values, float))
    keep = np.r_[True, np.diff(v) > tol]
    return v[keep]


@pytest.mark.parametrize("kind, op, lengths, angles", CASES, ids=[f"{k}-{o}" for k, o, *_ in CASES])
def test_default_placement_has_the_tilings_edge_lengths_and_angles(kind, op, lengths, angles):
    out = generate(lattice.planar(kind, 4, 4), op)
    tiles = out.face_data[TILE_TYPE].astype(str)
    complete = ~np.char.startswith(tiles, "boundary-")
    faces = [f for f, keep in zip(out.faces, complete) if keep]
    assert len(faces) > 10
    V = out.vertices
    L, A = [], []
    for f in faces:
        P = V[f]
        a, b = np.roll(P, 1, axis=0) - P, np.roll(P, -1, axis=0) - P
        L.append(np.linalg.norm(b, axis=1))
        cos = np.einsum("ij,ij->i", a, b) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1)
        A.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    L, A = np.concatenate(L), np.concatenate(A)
    got_L = _distinct(L / L.max(), 1e-9)
    got_A = _distinct(A, 1e-6)
    assert got_L.shape == (len(lengths),) and np.allclose(got_L, lengths, rtol=0, atol=1e-12), got_L
    assert got_A.shape == (len(angles),) and np.allclose(got_A, angles, rtol=0, atol=1e-9), got_A
