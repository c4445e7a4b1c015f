"""Benchmark of the symmetry regularizers: how much symmetry each kind delivers with the defaults.

On open freeform surfaces given as triangle meshes (a mixed-curvature roof, a hyperbolic
paraboloid, a monkey saddle, a bubble canopy in millimetres), a base is remeshed from the
triangle mesh (``polypat.make_base``), turned into a pattern (``polypat.generate``) and
optimized with the defaults (``polypat.optimize``) twice: without symmetry and with the kind's
symmetry configured as ``polypat optimize --symmetry KIND`` does. Per case it prints

* the kind's symmetry defect (mean edges; :mod:`polypat.metrics`) of the input, of the run
  without symmetry and of the run with it, and the ratio with / without:
  ``face`` on (3,4,6,4) and on the hexagons themselves (6.6.6): the hexagons' central defect
  (:func:`~polypat.metrics.central_defect`); ``vertex`` on (3,6,3,6): the vertex defect
  (:func:`~polypat.metrics.vertex_defect`); ``edge-midpoint`` on quads: the edge-midpoint
  defect (:func:`~polypat.metrics.edge_midpoint_defect`);
* for both runs: planarity max, closeness max (mean edges), min edge / mean edge, flipped
  faces, area kept (of the input's), iterations and seconds.

Run::

    python benchmarks/bench_symmetry.py                       # every case
    python benchmarks/bench_symmetry.py --cases roof --patterns 3.4.6.4
    python benchmarks/bench_symmetry.py --patterns 4.4.4.4 --align curvature   # quads along curvature lines
    python benchmarks/bench_symmetry.py --json figures.json   # the table as JSON too

The target (issue 19): with symmetry the defect is at most half that without and no more than
the input's, while planar (< 1e-3), healthy (min edge >= 0.3, no flips) and close (<= 0.05).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time


import polypat
from polypat import PolyMesh, metrics, symmetry
from polypat.optimization import DEFAULT_TERMS

#: pattern -> (base kind, base faces, symmetry kind, defect summary key)
PATTERNS = {
    "3.4.6.4": ("hex", 260, "face", "symmetry_hexagon_mean"),
    "6.6.6": ("hex", 700, "face", "symmetry_hexagon_mean"),
    "3.6.3.6": ("hex", 420, "vertex", "symmetry_vertex_mean"),
    "4.4.4.4": ("quad", 1300, "edge-midpoint", "symmetry_edge_midpoint_mean"),
}


def surfaces(folder: str) -> dict:
    """Name -> triangle-mesh reference file (written once into ``folder``)."""
    out = {}
    for name, params in (("roof", {}), ("hypar", {}), ("monkey-saddle", {})):
        path = os.path.join(folder, f"{name}.obj")
        if not os.path.exists(path):
            surf = polypat.surface("hyperbolic-paraboloid" if name == "hypar" else name, **params)
            m = surf.mesh(resolution=120)
            polypat.save(
                path, m.copy(vertex_data={})
            )  # the chart's (u, v): OBJ holds no such attribute
        out[name] = path
    path = os.path.join(folder, "canopy_mm.obj")
    if not os.path.exists(
        path
    ):  # a bubble canopy in millimetres: two tall narrow domes and a saddle
        m = polypat.surface(
            "roof",
            length=30.0,
            width=20.0,
            h1=7.0,
            h2=5.5,
            s1=4.0,
            s2=3.5,
            x1=-7.0,
            x2=6.0,
            y2=-2.0,
        ).mesh(resolution=120)
        polypat.save(path, PolyMesh(1000.0 * m.vertices, m.faces, name="canopy"))
    out["canopy-mm"] = path
    return out


def build(ref_path: str, pattern: str, folder: str, align: str | None = None) -> PolyMesh:
    """The pattern on the reference (cached in ``folder``); ``align`` is the quad base's
    ``make_base(..., align=)`` (``'curvature'``: along the principal directions)."""
    kind, faces, _, _ = PATTERNS[pattern]
    align = align if kind == "quad" else None
    stem = os.path.splitext(os.path.basename(ref_path))[0]
    suffix = f"_{align}" if align else ""
    path = os.path.join(folder, f"{stem}_{pattern}{suffix}.usda")
    if os.path.exists(path):
        return polypat.load(path)
    ref = polypat.load_reference(ref_path)
    base = polypat.make_base(ref, kind, faces=faces, **({"align": align} if align else {}))
    if pattern in ("6.6.6", "4.4.4.4"):
        pat = base
    else:
        try:
            pat = polypat.generate(base, pattern, reference=ref)
        except polypat.PatternError:  # complete tiles only would split it: close the boundary tiles
            pat = polypat.generate(base, pattern, reference=ref, boundary="close")
    polypat.save(path, pat)
    return pat


def symmetry_terms(pattern: PolyMesh, kind: str | None) -> list:
    """The terms of ``polypat optimize --symmetry KIND`` (defaults + the configuration's terms)."""
    terms = [(t, {}) for t in DEFAULT_TERMS]
    if kind:
        terms += symmetry.configure(pattern, kind).energy_terms()
    return terms


def run(pattern: PolyMesh, ref, kind: str | None, key: str, **options) -> dict:
    t0 = time.perf_counter()
    res = polypat.optimize(pattern, ref, terms=symmetry_terms(pattern, kind), **options)
    s = res.metrics.summary
    area = float(res.mesh.face_areas.sum() / pattern.face_areas.sum())
    return {
        "defect": s.get(key),
        "planarity_max": s["planarity_max"],
        "closeness_max": s.get("closeness_max"),
        "min_edge": s["min_edge_ratio"],
        "flips": int(s["n_flipped"]),
        "area": area,
        "iterations": res.iterations,
        "seconds": time.perf_counter() - t0,
        "fade": float(res.solver.get("regularizer_fade", 1.0)),
        "converged": res.converged,
    }


def healthy(r: dict) -> bool:
    return (
        r["planarity_max"] < 1e-3
        and r["min_edge"] >= 0.3
        and r["flips"] == 0
        and (r["closeness_max"] or 0) <= 0.05
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default="roof,hypar,monkey-saddle,canopy-mm")
    ap.add_argument("--patterns", default=",".join(PATTERNS))
    ap.add_argument(
        "--cache",
        default=os.path.join(tempfile.gettempdir(), "polypat_bench_symmetry"),
        help="folder for the reference meshes and patterns (built once)",
    )
    ap.add_argument("--json", metavar="OUT", help="also write the figures as JSON")
    ap.add_argument(
        "--weight",
        action="append",
        default=[],
        metavar="NAME=W",
        help="a weight for the symmetry runs (e.g. symmetry-axial=0.03); repeatable",
    )
    ap.add_argument(
        "--align",
        choices=("none", "curvature"),
        default="none",
        help="quad bases: the default field-aligned remesh (none) or along the principal "
        "curvature directions (curvature: make_base(..., align='curvature'))",
    )
    args = ap.parse_args(argv)
    os.makedirs(args.cache, exist_ok=True)
    refs = surfaces(args.cache)
    weights = {k: float(v) for k, v in (w.split("=", 1) for w in args.weight)}
    rows = []
    head = (
        f"{'case':14s} {'pattern':8s} {'kind':13s} {'verts':>5s} | {'defect in':>9s} {'none':>6s} {'sym':>6s} "
        f"{'ratio':>5s} | {'plan none/sym':>15s} | {'close none/sym':>13s} | {'minE':>9s} | {'flips':>5s} | "
        f"{'area':>9s} | {'it':>7s} | {'s':>9s} | ok"
    )
    print(head)
    print("-" * len(head))
    for case in args.cases.split(","):
        ref = polypat.load_reference(refs[case])
        for pname in args.patterns.split(","):
            _, _, kind, key = PATTERNS[pname]
            pat = build(refs[case], pname, args.cache, None if args.align == "none" else args.align)
            d0 = metrics.compute(pat, ref).summary.get(key)
            a = run(pat, ref, None, key)
            b = run(pat, ref, kind, key, weights=weights)
            ratio = b["defect"] / a["defect"] if a["defect"] else float("nan")
            ok = healthy(b) and ratio <= 0.5 and b["defect"] <= d0
            faded = "" if b["fade"] == 1 else f" (symmetry faded to {b['fade']:.2g}x)"
            rows.append(
                {
                    "case": case,
                    "pattern": pname,
                    "kind": kind,
                    "vertices": pat.n_vertices,
                    "defect_input": d0,
                    "none": a,
                    "symmetry": b,
                    "ratio": ratio,
                    "target_met": ok,
                }
            )
            print(
                f"{case:14s} {pname:8s} {kind:13s} {pat.n_vertices:5d} | {d0:9.3f} {a['defect']:6.3f} "
                f"{b['defect']:6.3f} {ratio:5.2f} | {a['planarity_max']:.1e}/{b['planarity_max']:.1e} | "
                f"{a['closeness_max']:.3f}/{b['closeness_max']:.3f} | {a['min_edge']:.2f}/{b['min_edge']:.2f} | "
                f"{a['flips']:2d}/{b['flips']:<2d} | {a['area']:.2f}/{b['area']:.2f} | "
                f"{a['iterations']:3d}/{b['iterations']:<3d} | {a['seconds']:4.0f}/{b['seconds']:<4.0f} | "
                f"{'yes' if ok else 'no'}{faded}",
                flush=True,
            )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
