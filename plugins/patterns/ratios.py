"""Default vertex placements that make the tiles exactly regular on a regular planar base.

All values are per base face degree ``n`` and dimensionless (barycentric in the
face's centroid and corner vertices), so they work on any edge length. Derived
for a regular base of ``n``-gons (unit edges, inradius ``r = 1 / (2 tan(pi/n))``);
on singular faces (5- and 7-gons in a hex mesh) the same formulas give regular
5- / 7-based face tiles when the neighbours allow it.

truncate
    Cut points at ``x = 1 / (2 + 2 cos(pi/n))`` of the edge from each end: the
    ``2n``-gon then has equal sides ``1 - 2x = 2x cos(pi/n)``.
expand
    Corner point ``(1 - l) v + l c_f`` with ``l = 1 / (1 + cot(pi/n))``: the shrunk
    face's side ``1 - l`` equals the gap ``2 l r`` between neighbouring faces.
bevel
    Flag point ``w_c c_f + w_v v + w_n w`` (``w`` the neighbour along the flag's edge):
    side ``s = 2r / (1 + cot(pi/2n))`` of the regular ``2n``-gon, squares on the edges;
    ``w_c = s/2r``, ``w_v = 1/2 + s/2 - s/4r``, ``w_n = 1/2 - s/2 - s/4r``.
snub
    Corner point ``a_c c_f + a_v v + a_n w``: the tabulated exact values for n = 3, 4, 6
    (the only Euclidean snubs); other degrees use the dominant degree's values.
gyro
    Edge points at the centroids of the snub triangles, i.e. ``along`` of the edge from
    its end and ``sideways`` off it (hex: 5/14 and sqrt(3)/14), computed from the snub
    values of the same degree.
"""

from __future__ import annotations

import numpy as np

SQ3 = np.sqrt(3.0)
SQ2 = np.sqrt(2.0)


def truncate_ratio(n: int) -> float:
    return 1.0 / (2.0 + 2.0 * np.cos(np.pi / n))


def expand_ratio(n: int) -> float:
    return 1.0 / (1.0 + 1.0 / np.tan(np.pi / n))


def bevel_weights(n: int) -> tuple[float, float, float]:
    r = 1.0 / (2.0 * np.tan(np.pi / n))
    s = 2.0 * r / (1.0 + 1.0 / np.tan(np.pi / (2 * n)))
    return (s / (2 * r), 0.5 + s / 2 - s / (4 * r), 0.5 - s / 2 - s / (4 * r))


#: exact snub corner weights (a_c, a_v, a_n) for triangle, quad and hex bases
SNUB_WEIGHTS = {
    3: (3 / 7, 3 / 7, 1 / 7),
    4: ((SQ3 - 1) / 2, 0.5, (2 - SQ3) / 2),
    6: (2 / 7, 4 / 7, 1 / 7),
}


def snub_weights(n: int, fallback: int = 6) -> tuple[float, float, float]:
    return SNUB_WEIGHTS.get(n, SNUB_WEIGHTS[fallback if fallback in SNUB_WEIGHTS else 6])


def gyro_offset(n: int, fallback: int = 6) -> tuple[float, float]:
    """(along, sideways) of the gyro edge point from the snub weights of degree ``n``.

    On the unit edge v = (0, 0) -> w = (1, 0) between two regular ``n``-gons, the
    right-handed snub triangle at ``v`` has corners S(v, w) in the face above and
    S(w, v), S(v, x) in the face below; its centroid is (along, -sideways).
    """
    if n not in SNUB_WEIGHTS:
        n = fallback if fallback in SNUB_WEIGHTS else 6
    a_c, a_v, a_n = SNUB_WEIGHTS[n]
    r = 1.0 / (2.0 * np.tan(np.pi / n))
    v, w = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    c_up, c_dn = np.array([0.5, r]), np.array([0.5, -r])
    theta = np.pi - 2 * np.pi / n  # interior angle; the lower face continues v -> x
    x = np.array([np.cos(-theta), np.sin(-theta)])
    s1 = a_c * c_up + a_v * v + a_n * w
    s2 = a_c * c_dn + a_v * w + a_n * v
    s3 = a_c * c_dn + a_v * v + a_n * x
    t = (s1 + s2 + s3) / 3
    return float(t[0]), float(-t[1])


def dominant_degree(fdeg: np.ndarray, candidates=(6, 4, 3)) -> int:
    """The most common face degree among ``candidates`` (6 if none occurs)."""
    counts = {c: int(np.sum(fdeg == c)) for c in candidates}
    best = max(counts, key=lambda c: counts[c])
    return best if counts[best] else 6
