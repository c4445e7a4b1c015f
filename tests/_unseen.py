"""Open freeform triangle surfaces made by no one here, in mixed units, for end-to-end runs of the
CLI with its defaults (base -> pattern -> optimize): tests/test_band.py runs a few,
benchmarks/bench_unseen.py all of them and prints the table.

Each surface is a function ``(n) -> (V, F)`` on an ``n x n`` grid (triangulated), with its units.
"""

from __future__ import annotations

import numpy as np


def _grid(n: int, x0, x1, y0, y1):
    s, t = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    i = np.arange(n - 1)
    I, J = np.meshgrid(i, i)
    a = (J * n + I).ravel()
    F = np.r_[np.c_[a, a + 1, a + n + 1], np.c_[a, a + n + 1, a + n]]
    return s.ravel(), t.ravel(), F


def hypar_m(n=80):
    """Hyperbolic paraboloid, 12 m x 12 m, metres (negative curvature)."""
    x, y, F = _grid(n, -6, 6, -6, 6)
    return np.c_[x, y, (x * x - y * y) / 16.0], F


def bubble_canopy_mm(n=80):
    """Three overlapping bubbles over a 20 m x 14 m plan, millimetres (positive curvature, saddles
    between the bubbles)."""
    x, y, F = _grid(n, -10000, 10000, -7000, 7000)
    z = np.zeros_like(x)
    for cx, cy, r, h in (
        (-5000, -1500, 6000, 3000),
        (4000, 2000, 5500, 2600),
        (1000, -4000, 4000, 1800),
    ):
        z += h * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (r * r))
    return np.c_[x, y, z], F


def creased_station_roof_cm(n=81):
    """A station roof folded along its ridge (a crease at x = 0), gently sagging along the
    platforms, 30 m x 20 m, centimetres."""
    x, y, F = _grid(n, -1500, 1500, -1000, 1000)
    z = 600 - 0.22 * np.abs(x) + 0.00008 * y * y - 0.00004 * x * x
    return np.c_[x, y, z], F


def wavy_hall_ft(n=80):
    """A wavy concert-hall shell, 80 ft x 60 ft, feet (waves on a dome: mixed curvature)."""
    x, y, F = _grid(n, -40, 40, -30, 30)
    z = 18 - 0.004 * (x * x + 1.4 * y * y) + 2.2 * np.sin(x / 7.0) * np.cos(y / 9.0)
    return np.c_[x, y, z], F


def saddle_bowl_m(n=80):
    """A monkey-saddle term on a bowl: positive, negative and flat regions, 10 m across, metres."""
    x, y, F = _grid(n, -5, 5, -5, 5)
    z = 0.06 * (x**3 / 5 - 3 * x * y * y / 5) + 0.05 * (x * x + y * y)
    return np.c_[x, y, z], F


def twisted_strip_mm(n=80):
    """A twisted strip (helicoid piece, 90 degrees of twist over 24 m, 8 m wide) with a crease
    where its two halves meet at a fold line across the strip, millimetres."""
    u, v, F = _grid(n, -4000, 4000, -12000, 12000)
    t = np.pi / 2 * v / 24000
    fold = 900 * (1 - np.abs(v) / 12000)  # a ridge across the strip at v = 0
    return np.c_[u * np.cos(t), v, u * np.sin(t) + fold], F


#: name -> (maker, units of the file)
SURFACES = {
    "hypar-m": (hypar_m, "m"),
    "bubble-canopy-mm": (bubble_canopy_mm, "mm"),
    "creased-station-roof-cm": (creased_station_roof_cm, "cm"),
    "wavy-hall-ft": (wavy_hall_ft, "ft"),
    "saddle-bowl-m": (saddle_bowl_m, "m"),
    "twisted-strip-mm": (twisted_strip_mm, "mm"),
}

#: pattern -> base kind it is made from ("6.6.6": the hex base itself)
PATTERNS = {"6.6.6": "hex", "3.4.6.4": "hex", "4.6.12": "hex", "4.8.8": "quad"}


def write_obj(path, V, F) -> None:
    with open(path, "w") as fh:
        fh.write("".join(f"v {a:.9g} {b:.9g} {c:.9g}\n" for a, b, c in V))
        fh.write("".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in F))


def pipeline(main, folder, surface: str, pattern: str, faces: int = 120, extra=()) -> dict:
    """Run ``polypat base``, ``pattern`` and ``optimize`` (``main`` is :func:`polypat.cli.main`) with
    their defaults on ``surface``; returns the optimize report (``--json``) plus ``exit`` codes."""
    import contextlib
    import io
    import json

    make, units = SURFACES[surface]
    ref = folder / f"{surface}.obj"
    if not ref.exists():
        write_obj(ref, *make())
    kind = PATTERNS[pattern]
    base = folder / f"{surface}-{kind}-{faces}.usda"
    codes = {}
    if not base.exists():
        codes["base"] = _quiet(
            main,
            [
                "base",
                str(ref),
                "--units",
                units,
                "--kind",
                kind,
                "--faces",
                str(faces),
                "-o",
                str(base),
            ],
        )
    pat = base if pattern == "6.6.6" else folder / f"{surface}-{pattern}-{faces}.usda"
    if pattern != "6.6.6" and not pat.exists():
        codes["pattern"] = _quiet(
            main, ["pattern", str(base), "--pattern", pattern, "-o", str(pat)]
        )
    out = folder / f"{surface}-{pattern}-{faces}-opt.usda"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        codes["optimize"] = main(
            ["optimize", str(pat), "--reference", str(ref), "-o", str(out), "--json", "-q", *extra]
        )
    report = json.loads(buf.getvalue())
    report["exit"] = codes
    return report


def _quiet(main, argv) -> int:
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return main(argv)


def row(surface: str, pattern: str, report: dict) -> dict:
    """The figures of one run (lengths / mean edge; deviation also in mm; hexsym: the hexagons'
    mean central-symmetry defect, :func:`polypat.metrics.central_defect`)."""
    s, h = report["metrics"], report.get("health", {})
    band = h.get("bounds", {}).get("band", {})
    inf = h.get("infeasible")
    return {
        "surface": surface,
        "pattern": pattern,
        "vertices": s["n_vertices"],
        "converged": report["converged"],
        "planarity": s["planarity_max"],
        "closeness_max": s["closeness_max"],
        "deviation": band.get("value_length"),
        "min_edge": s["min_edge_ratio"],
        "min_edge_input": report.get("initial_metrics", {}).get("min_edge_ratio", float("nan")),
        "hex_defect": s.get("symmetry_hexagon_mean", float("nan")),
        "hex_defect_input": report.get("initial_metrics", {}).get(
            "symmetry_hexagon_mean", float("nan")
        ),
        "flipped": s["n_flipped"] + s.get("n_flipped_vs_input", 0),
        "self_intersecting": s["n_self_intersecting"],
        "iterations": report["iterations"],
        "failed": h.get("failed", []),
        "regions": len(inf["regions"]) if inf else 0,
        "time": report["time"],
    }


def table(rows) -> str:
    head = (
        f"{'surface':24s} {'pattern':8s} {'verts':>5s} {'conv':>4s} {'planarity':>9s} {'close/e':>7s} "
        f"{'deviation':>12s} {'minedge':>7s} {'(input)':>7s} {'flip':>4s} {'selfx':>5s} {'hexsym':>6s} "
        f"{'(input)':>7s} {'iter':>4s} {'time':>5s}  failed"
    )
    lines = [head]
    for r in rows:
        lines.append(
            f"{r['surface']:24s} {r['pattern']:8s} {r['vertices']:5d} {'yes' if r['converged'] else 'no':>4s} "
            f"{r['planarity']:9.2e} {r['closeness_max']:7.4f} {str(r['deviation']):>12s} "
            f"{r['min_edge']:7.3f} {r['min_edge_input']:7.3f} {r['flipped']:4d} {r['self_intersecting']:5d} "
            f"{r['hex_defect']:6.3f} {r['hex_defect_input']:7.3f} "
            f"{r['iterations']:4d} "
            f"{r['time']:5.1f}  {','.join(r['failed']) or '-'}"
            + (f" ({r['regions']} infeasible regions)" if r["regions"] else "")
        )
    return "\n".join(lines)
