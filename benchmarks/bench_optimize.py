"""Benchmark of the guided-projection optimizer (prints figures; not a timed test).

For hex and quad patterns of about 400, 7,000 and 50,000 vertices on one mixed-curvature
height field (the same surface shape at three resolutions), report:

* time until the max face planarity (max vertex distance to the PCA plane / mean edge)
  first drops below 1e-3, counted from the call of ``optimize`` (setup included: reference
  structures, sparsity pattern) and over the iterations alone; total time, iterations;
* libigl's ``planarize_quad_mesh`` time doubles as a yardstick of the machine's speed of the
  day (same code, same input: 262 s on 2026-12-16, 142-147 s on 2026-12-17);
* the average time per iteration split into closest point (term updates), assembly,
  factorization (+ back substitution) and energy evaluations;
* final quality: planarity, min edge / mean edge, closeness max and mean (/ mean edge),
  flipped and self-intersecting faces;
* libigl's ``planarize_quad_mesh`` on the same quad meshes (time, planarity, min edge,
  distance to the surface) side by side;
* one factorization of the reduced 7,000-vertex system with each sparse backend.

Run::

    python benchmarks/bench_optimize.py                    # all sizes (50k takes minutes)
    python benchmarks/bench_optimize.py --sizes 400,7000   # the quick ones
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from polypat import lattice
from polypat.metrics import compute
from polypat.optimization import optimize
from polypat.reference import ReferenceSurface

# pattern size parameter per kind and target vertex count
SIZES = {
    "hex": {400: 13, 7000: 58, 50000: 157},
    "quad": {400: 19, 7000: 83, 50000: 223},
}


def height(x, y, R):
    """Mixed curvature: a monkey-saddle term on a bowl (positive, negative and flat regions)."""
    return 0.15 * (x**3 / R - 3 * x * y * y / R + x * x + y * y) / R


def height_grid(R: float, n: int):
    t = np.linspace(-1.3 * R, 1.3 * R, n)
    X, Y = np.meshgrid(t, t)
    V = np.c_[X.ravel(), Y.ravel(), height(X.ravel(), Y.ravel(), R)]
    i = np.arange(n - 1)
    I, J = np.meshgrid(i, i)
    a = (J * n + I).ravel()
    F = np.r_[np.c_[a, a + 1, a + n + 1], np.c_[a, a + n + 1, a + n]]
    return V, F


def case(kind: str, target: int, grid: int):
    m = lattice.planar(kind, SIZES[kind][target], SIZES[kind][target])
    R = float(np.abs(m.vertices[:, :2]).max())
    m = lattice.lift(m, lambda x, y: height(x, y, R))
    return m, height_grid(R, grid)


def run_ours(m, ref, iterations: int):
    t0 = time.perf_counter()
    res = optimize(m, ref, iterations=iterations)
    total = time.perf_counter() - t0
    h = res.history
    reach = None
    acc = 0.0
    for e in h:
        acc += e["time"]
        if e["planarity_max"] < 1e-3:
            reach = acc
            break
    n = max(len(h), 1)
    split = {
        k: sum(e["timing"][k] for e in h) / n
        for k in ("closest_point", "assembly", "factorization", "energy")
    }
    s = res.metrics.summary
    return {
        "iterations": res.iterations,
        "converged": res.converged,
        "message": res.message,
        "time_total": total,
        "time_to_1e-3": reach,
        "setup": total - sum(e["time"] for e in h),
        "time_to_1e-3_with_setup": None
        if reach is None
        else reach + total - sum(e["time"] for e in h),
        "per_iteration": split,
        "per_iteration_total": sum(e["time"] for e in h) / n,
        "planarity_max": s["planarity_max"],
        "min_edge": s["min_edge_ratio"],
        "closeness_max": s["closeness_max"],
        "closeness_mean": s["closeness_mean"],
        "flipped": s["n_flipped"],
        "self_intersecting": s["n_self_intersecting"],
        "final_planarity_weight": res.solver["final_weights"].get("planarity"),
        "warnings": res.warnings,
    }


def run_igl(m, ref):
    import igl

    F = m.faces_of_degree(4)
    t0 = time.perf_counter()
    V = igl.planarize_quad_mesh(
        np.ascontiguousarray(m.vertices), np.ascontiguousarray(F), 100, 0.005
    )
    t = time.perf_counter() - t0
    s = compute(m.with_vertices(V), ReferenceSurface(ref)).summary
    return {
        "time_total": t,
        "planarity_max": s["planarity_max"],
        "min_edge": s["min_edge_ratio"],
        "closeness_max": s["closeness_max"],
        "closeness_mean": s["closeness_mean"],
        "flipped": s["n_flipped"],
        "self_intersecting": s["n_self_intersecting"],
    }


def backends(m, ref):
    """One factorization + solve of the reduced system with each backend (7,000-vertex case)."""
    from polypat import get_registry
    from polypat.optimization import Frame, Problem
    from polypat.optimization.api import DEFAULT_TERMS, _reference_surface
    from polypat_plugins.solvers.assembly import SchurAssembly
    from polypat.errors import OptimizationError
    from polypat_plugins.solvers.backends import BACKENDS, make_backend

    fr = Frame.for_mesh(m)
    p = Problem(m, _reference_surface(ref, fr), fr)
    reg = get_registry()
    for name in DEFAULT_TERMS:
        d = reg.get("energy", name)
        p.add_term(d.factory(p), d.default_weight)
    p.setup()
    x = p.initial_x()
    p.update(x)
    asm = SchurAssembly(p)
    rs, Js, _ = p.linearize_groups(x, 1e-3, None)
    S, rhs, _ = asm.assemble(rs, Js, 1e-3)
    A, U = asm.matrix(S), asm.upper_csc(S)
    out = {"unknowns": int(asm.nk), "nonzeros": int(A.nnz)}
    for b in BACKENDS:
        be = make_backend(b)
        times = []
        try:
            for _ in range(2):
                t0 = time.perf_counter()
                be.solve(A, rhs, upper=U, pattern=id(asm))
                times.append(time.perf_counter() - t0)
        except OptimizationError as exc:  # an optional backend that is not installed
            out[b] = {"skipped": str(exc)}
            continue
        out[b] = {"first": times[0], "again_same_pattern": times[1]}
    return out


def fmt(x, spec):
    return "-" if x is None else format(x, spec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--sizes", default="400,7000,50000", help="target vertex counts (400, 7000, 50000)"
    )
    ap.add_argument("--kinds", default="hex,quad")
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument(
        "--grid",
        type=int,
        default=0,
        help="reference height-field grid (n x n vertices); default 3 sqrt(pattern vertices), 60..500",
    )
    ap.add_argument(
        "--igl-max", type=int, default=7000, help="run libigl only up to this size (it is slow)"
    )
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",") if s]
    kinds = [k for k in args.kinds.split(",") if k]
    print(
        f"polypat optimizer benchmark: {os.cpu_count()} logical CPUs, load average "
        f"{', '.join(f'{v:.1f}' for v in os.getloadavg())} (timings are noisy on a loaded machine)"
    )
    # one tiny run first: plugin loading and first-call imports are paid once per process (the
    # CLI pays them too); printed separately so the first case's setup is comparable to the rest
    t0 = time.perf_counter()
    # (a pattern reaching the reference's edge: the boundary term's curve search imports scipy.spatial)
    wm, wref = case("hex", 400, 60)
    optimize(wm, wref, iterations=1)
    print(
        f"process warm-up (plugin registry, first imports and calls): {time.perf_counter() - t0:.2f} s"
    )
    results = []
    for kind in kinds:
        for size in sizes:
            grid = args.grid or int(np.clip(3 * np.sqrt(size), 60, 500))
            m, ref = case(kind, size, grid)
            row = {
                "kind": kind,
                "target": size,
                "vertices": m.n_vertices,
                "faces": m.n_faces,
                "reference_triangles": int(len(ref[1])),
                "initial_planarity": compute(m).summary["planarity_max"],
            }
            row["polypat"] = run_ours(m, ref, args.iterations)
            if kind == "quad" and size <= args.igl_max:
                row["libigl"] = run_igl(m, ref)
            if size == 7000 and kind == "hex":
                row["backends"] = backends(m, ref)
            results.append(row)
            _print_row(row)
            sys.stdout.flush()
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2, default=float)
    return 0


def _print_row(row):
    o = row["polypat"]
    it = o["per_iteration"]
    print(
        f"\n{row['kind']} ~{row['target']}: {row['vertices']} vertices, {row['faces']} faces, "
        f"initial planarity {row['initial_planarity']:.2e}, reference {row['reference_triangles']} triangles"
    )
    print(
        f"  polypat : to planarity<1e-3 {fmt(o['time_to_1e-3_with_setup'], '.2f')} s with setup "
        f"({fmt(o['time_to_1e-3'], '.2f')} s of iterations), total {o['time_total']:.2f} s "
        f"(setup {o['setup']:.2f} s), {o['iterations']} iterations, {o['message']}"
    )
    print(
        f"            per iteration {o['per_iteration_total'] * 1e3:.0f} ms = closest point "
        f"{it['closest_point'] * 1e3:.0f} + assembly {it['assembly'] * 1e3:.0f} + factorization "
        f"{it['factorization'] * 1e3:.0f} + energy {it['energy'] * 1e3:.0f} ms"
    )
    print(
        f"            planarity {o['planarity_max']:.2e}, min edge {o['min_edge']:.3f}, closeness max "
        f"{o['closeness_max']:.4f} mean {o['closeness_mean']:.4f}, flipped {o['flipped']}, "
        f"self-intersecting {o['self_intersecting']}, planarity weight at the end {o['final_planarity_weight']}"
    )
    if "libigl" in row:
        g = row["libigl"]
        print(
            f"  libigl  : planarize_quad_mesh(100 iterations, threshold 0.005) {g['time_total']:.2f} s, "
            f"planarity {g['planarity_max']:.2e}, min edge {g['min_edge']:.3f}, closeness max "
            f"{g['closeness_max']:.4f} mean {g['closeness_mean']:.4f}, flipped {g['flipped']}, "
            f"self-intersecting {g['self_intersecting']}"
        )
    if "backends" in row:
        b = row["backends"]
        parts = ", ".join(
            f"{k} not installed"
            if "skipped" in v
            else f"{k} {v['first']:.2f}/{v['again_same_pattern']:.2f} s"
            for k, v in b.items()
            if isinstance(v, dict)
        )
        print(
            f"  backends ({b['unknowns']} unknowns, {b['nonzeros']} non-zeros; first / same pattern again): {parts}"
        )


if __name__ == "__main__":
    sys.exit(main())
