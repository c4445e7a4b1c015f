"""End-to-end figures on an unseen-style set: six open freeform triangle surfaces in m, mm, cm and ft
(tests/_unseen.py: a hyperbolic paraboloid, a bubble canopy, a creased station roof, a wavy hall
shell, a saddle-bowl, a twisted strip with a fold) and four patterns (6.6.6, 3.4.6.4, 4.6.12,
4.8.8), each run through the CLI with its defaults: ``polypat base REF --units U --kind K --faces N``,
``polypat pattern``, ``polypat optimize --json``. Prints one row per run: vertices, converged,
max planarity, closeness max (result's mean edges) and the largest deviation in mm, min edge /
mean edge, flipped and self-intersecting faces, iterations, seconds, and the bounds that failed
(with the number of regions where planarity was not reached inside the band).

Acceptance (issue #19): planarity < 1e-3, closeness within the band (0.05 mean edges by default),
min edge >= 0.3 (or 0.75 x the input's where that is shorter; counted apart), no flipped or self-intersecting
faces; or a clear infeasibility report naming the region.

Run::

    python benchmarks/bench_unseen.py                      # all 24 runs, 120 base faces
    python benchmarks/bench_unseen.py --faces 400 --surfaces hypar-m,twisted-strip-mm
    python benchmarks/bench_unseen.py --extra=--max-deviation=none   # the same without a band
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from _unseen import PATTERNS, SURFACES, pipeline, row, table  # noqa: E402

from polypat.cli import main as cli  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--surfaces", default=",".join(SURFACES), help="comma-separated; default all six"
    )
    ap.add_argument(
        "--patterns", default=",".join(PATTERNS), help="comma-separated; default all four"
    )
    ap.add_argument(
        "--faces", type=int, default=120, help="base faces (polypat base --faces; default 120)"
    )
    ap.add_argument(
        "--extra",
        action="append",
        default=[],
        help="further polypat optimize arguments, e.g. --extra=--max-deviation=0.1e",
    )
    ap.add_argument(
        "--keep", metavar="DIR", help="keep the meshes in DIR (default: a temporary folder)"
    )
    args = ap.parse_args(argv)
    print(
        f"polypat unseen-set benchmark: {os.cpu_count()} logical CPUs, load average "
        f"{', '.join(f'{v:.1f}' for v in os.getloadavg())}; base faces {args.faces}; optimize {args.extra or 'defaults'}"
    )
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.keep or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for s in args.surfaces.split(","):
            for p in args.patterns.split(","):
                t0 = time.perf_counter()
                rep = pipeline(cli, folder, s, p, faces=args.faces, extra=args.extra)
                rows.append(row(s, p, rep))
                bad = {k: v for k, v in rep["exit"].items() if v}
                print(
                    table(rows[-1:]).splitlines()[1]
                    + (f"  exit codes {bad}" if bad else "")
                    + f"  ({time.perf_counter() - t0:.1f} s with base and pattern)",
                    flush=True,
                )
    print()
    print(table(rows))
    ok = [
        r
        for r in rows
        if r["converged"]
        and r["planarity"] < 1e-3
        and not set(r["failed"]) & {"band", "min_edge"}
        and r["min_edge"] >= 0.3
        and not r["flipped"]
        and not r["self_intersecting"]
    ]
    short = [
        r
        for r in rows
        if r not in ok and r["converged"] and r["min_edge"] < 0.3 and "min_edge" not in r["failed"]
    ]  # above the floor min(0.3, 0.75 x the input's shortest)
    reported = [r for r in rows if r not in ok and r not in short and r["regions"]]
    rest = [r for r in rows if r not in ok and r not in short and r not in reported]
    print(
        f"\n{len(ok)} of {len(rows)} runs converge and meet planarity, band, min edge >= 0.3 and no flips; "
        f"{len(short)} converge with min edge below 0.3 but above the floor min(0.3, 0.75 x the input's "
        f"shortest edge); {len(reported)} report the regions where planarity was not reached inside the band; "
        f"{len(rest)} neither"
        + (
            ": "
            + ", ".join(f"{r['surface']} {r['pattern']} ({','.join(r['failed'])})" for r in rest)
            if rest
            else ""
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
