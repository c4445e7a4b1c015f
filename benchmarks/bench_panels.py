"""``polypat.panels`` on about 10,000 panels: schedule + distinct types + DXF sheets (issue 18: < 10 s).

    python benchmarks/bench_panels.py [--hex 42] [--nesting auto|rect|shape] [--repeat 1] [--all-formats]

A flat (3,4,6,4) pattern of a ``--hex`` x ``--hex`` hexagonal lattice (42: 10,038 panels, 1 m
edges) with every vertex moved at random in the plane by up to 5 % of an edge: the panels stay
planar and no two are congruent within the 1 mm tolerance, the worst case for the grouping
(the unmoved lattice has 3 types). Prints the wall time of each stage and the total of
``panels()`` (flattening, IDs, types, nesting) plus the schedule rows and the DXF sheets written
(the CSV and the other writers with ``--all-formats``), and the process's CPU time (the wall time
on a loaded machine is longer: waiting for a core). In-process: the interpreter's start and
imports are not counted (about 1-2 s for ``polypat panels`` on the command line).

Timings depend on the machine's load (2 shared cores here): quote them as such.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def pattern(n: int, jitter: float = 0.05):
    from polypat import generate, lattice

    p = generate(lattice.planar("hex", n, n), "3.4.6.4")
    rng = np.random.default_rng(18)
    V = p.vertices.copy()
    V[:, :2] += rng.uniform(-jitter, jitter, (len(V), 2))
    p = p.with_vertices(V)
    p.metadata["meters_per_unit"] = 1.0
    return p


def run_once(mesh, nesting: str, formats: list[str] | None) -> dict:
    import polypat

    stages: dict[str, float] = {}
    t0 = time.perf_counter()
    c0 = time.process_time()
    last = [t0]

    def progress(msg: str) -> None:  # stage boundaries from the progress messages
        now = time.perf_counter()
        stages[msg.split(":")[0][:40]] = now - last[0]
        last[0] = now

    res = polypat.panels(mesh, sheet=(3000.0, 1500.0), nesting=nesting, progress=progress)
    t_panels = time.perf_counter() - t0
    t1 = time.perf_counter()
    rows = res.schedule()
    t_schedule = time.perf_counter() - t1
    with tempfile.TemporaryDirectory() as tmp:
        t2 = time.perf_counter()
        res.write(Path(tmp) / "out", formats)
        t_write = time.perf_counter() - t2
    return {
        "panels": res.summary["n_panels"],
        "types": res.summary["n_types"],
        "sheets": res.summary["n_sheets"],
        "material_use": res.summary["material_use"],
        "method": res.summary["nesting"]["method"],
        "t_panels": t_panels,
        "t_schedule": t_schedule,
        "t_write": t_write,
        "total": t_panels + t_schedule + t_write,
        "cpu": time.process_time() - c0,
        "rows": len(rows),
        "stages": stages,
    }


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--hex", type=int, default=42, help="hex lattice size (42: about 10,000 panels)"
    )
    ap.add_argument("--nesting", default="auto", choices=["auto", "rect", "shape"])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument(
        "--all-formats", action="store_true", help="every panel writer, not only dxf and csv"
    )
    args = ap.parse_args()
    mesh = pattern(args.hex)
    formats = None if args.all_formats else ["dxf", "csv"]
    runs = [run_once(mesh, args.nesting, formats) for _ in range(args.repeat)]
    r = runs[-1]
    print(
        f"{r['panels']} panels, {r['types']} distinct types, {r['sheets']} sheets 3000 x 1500 mm "
        f"({r['method']}, material use {100 * r['material_use']:.1f} %)"
    )
    for name, t in r["stages"].items():
        print(f"  until '{name}': {t:.2f} s")
    totals = [x["total"] for x in runs]
    print(
        f"panels() {r['t_panels']:.2f} s, schedule rows {r['t_schedule']:.2f} s, writing "
        f"{'all formats' if formats is None else ' + '.join(formats)} {r['t_write']:.2f} s"
    )
    print(
        f"total: fastest {min(totals):.2f} s, median {statistics.median(totals):.2f} s over {len(runs)} run(s) "
        f"(goal < 10 s); CPU time of this process {min(x['cpu'] for x in runs):.2f} s (wall time above it: "
        "waiting for a core on a loaded machine)"
    )


if __name__ == "__main__":
    main()
