"""Batch throughput: the same sweep serially, with --jobs 2 (processes) and on a local Dask cluster.

    python benchmarks/bench_batch.py [--grid 6] [--iterations 20] [--dask]

Builds the acceptance sweep (a hex base on a saddle reference surface, 3 patterns
(3.6.3.6, 3.4.6.4, 4.6.12) x 2 symmetry kinds (none, face) = 6 jobs), runs it from scratch each way
(resume off) and prints jobs per second and the speed-up over serial. The ratio
is bounded by the cores that are free; on a busy machine the numbers are noisy, so
a pure-Python CPU-bound control (the same work in 1 vs 2 processes) is measured too:
it shows the parallelism the machine actually offers at that moment.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import textwrap
import time
from pathlib import Path

from polypat import lattice
from polypat.batching import batch
from polypat.io import save

SWEEP = """
[input]
base = "base.usda"
reference = "reference.obj"

[pattern]
name = "3.4.6.4"

[optimize]
iterations = {iterations}

[output]
png = true
render = {{ size = [640, 480] }}

[sweep]
pattern = ["3.6.3.6", "3.4.6.4", "4.6.12"]
symmetry = ["none", "face"]
"""


def make_inputs(folder: Path, grid: int, iterations: int) -> Path:
    def height(x, y):
        return 0.02 * (x**2 - y**2)

    save(folder / "base.usda", lattice.lift(lattice.planar("hex", grid, grid), height))
    save(
        folder / "reference.obj",
        lattice.lift(lattice.planar("tri", 4 * grid, 4 * grid, edge_length=0.6), height),
    )
    cfg = folder / "sweep.toml"
    cfg.write_text(textwrap.dedent(SWEEP.format(iterations=iterations)))
    return cfg


def timed(label: str, cfg: Path, out: Path, **kw) -> float:
    t0 = time.perf_counter()
    res = batch(cfg, out, resume=False, progress=False, **kw)
    dt = time.perf_counter() - t0
    assert res.n_failed == 0, [r.error for r in res.results if r.error]
    n = len(res.results)
    print(f"{label:<22} {n} jobs in {dt:6.2f} s  ({n / dt:5.2f} jobs/s)")
    return dt


def _burn(_) -> float:
    x = 0
    for i in range(2_000_000):
        x += i * i
    return x


def control_ratio(n: int = 4) -> float:
    """Speed-up of 2 processes over 1 on pure CPU work: what the machine offers right now."""
    from concurrent.futures import ProcessPoolExecutor

    t0 = time.perf_counter()
    for i in range(n):
        _burn(i)
    serial = time.perf_counter() - t0
    with ProcessPoolExecutor(2) as pool:
        list(pool.map(_burn, range(2)))  # start the workers
        t0 = time.perf_counter()
        list(pool.map(_burn, range(n)))
        two = time.perf_counter() - t0
    return serial / two


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--grid", type=int, default=6, help="hex base size (grid x grid faces)")
    ap.add_argument("--iterations", type=int, default=20)
    ap.add_argument(
        "--dask", action="store_true", help="also run on a local Dask cluster (local:2)"
    )
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        cfg = make_inputs(d, args.grid, args.iterations)
        print(
            f"sweep: 6 jobs, hex {args.grid}x{args.grid} base, {args.iterations} iterations, "
            f"{os.cpu_count()} cores"
        )
        serial = timed("serial (--jobs 1)", cfg, d / "serial")
        two = timed("processes (--jobs 2)", cfg, d / "jobs2", jobs=2)
        print(
            f"speed-up --jobs 2 vs serial: {serial / two:.2f}x "
            f"(CPU-bound control on this machine now: {control_ratio():.2f}x)"
        )
        if args.dask:
            dsk = timed("dask (local:2)", cfg, d / "dask", scheduler="local:2")
            print(f"speed-up dask local:2 vs serial: {serial / dsk:.2f}x")


if __name__ == "__main__":
    main()
