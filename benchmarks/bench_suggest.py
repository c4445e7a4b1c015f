"""``polypat symmetry suggest`` wall time, one fresh process per run, as a user runs it.

    python benchmarks/bench_suggest.py [--sizes 300,1900] [--repeat 3] [--keep DIR]

Makes the roof reference surface, hex bases of about 300 and 1,900 faces and a quad base of
about 650 / 5,000 faces, the (4,6,12), (3^4,6), (3,4,6,4) patterns on the hex bases and (4,8,8)
on the quad ones (~1,500 and ~10,000 pattern faces), then times

    polypat symmetry suggest PATTERN --reference roof.obj --json

``--repeat`` times each and prints the fastest and the median, with the pattern's face count.
Each run pays the process start (imports, ~1-2 s) and reading the USD file; the rest is the
section-3 survival table of the pattern (polypat.analysis.survival.pattern_invariants, which
does not depend on the mesh's size) and the generators' centers and pairs on the mesh.

The numbers depend on the machine's load (other processes on its 2 cores); to compare two
versions, run this for both back to back (e.g. the old one with PYTHONPATH pointing at its
checkout): the subprocesses inherit the environment.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HEX_PATTERNS = ("4.6.12", "3^4.6", "3.4.6.4")


def polypat(*args, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "polypat", *args],
        cwd=cwd,
        check=True,
        capture_output=True,
        text=True,
    )


def make_inputs(folder: Path, hex_faces: int) -> list[tuple[str, Path]]:
    """Patterns ``(label, path)`` on bases of about ``hex_faces`` hex / ``2.6 hex_faces`` quad faces."""
    if not (folder / "roof.obj").exists():
        polypat("surface", "roof", "-o", "roof.obj", cwd=folder)
    quad_faces = int(round(2.6 * hex_faces))
    out = []
    for kind, faces, patterns in (
        ("hex", hex_faces, HEX_PATTERNS),
        ("quad", quad_faces, ("4.8.8",)),
    ):
        base = folder / f"base_{kind}_{faces}.usda"
        if not base.exists():
            polypat(
                "base", "roof", "--kind", kind, "--faces", str(faces), "-o", base.name, cwd=folder
            )
        for p in patterns:
            path = folder / f"p_{p}_{faces}.usda"
            if not path.exists():
                polypat("pattern", base.name, "--pattern", p, "-o", path.name, cwd=folder)
            out.append((p, path))
    return out


def face_count(path: Path) -> int:
    import polypat as pp

    return pp.load(path).n_faces


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="300,1900", help="hex base face counts (default 300,1900)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--keep",
        metavar="DIR",
        help="make (or reuse) the inputs in DIR instead of a temporary folder",
    )
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",") if s]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.keep or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        print(f"python {sys.executable}, PYTHONPATH={os.environ.get('PYTHONPATH', '')!r}")
        print(f"{'pattern':8s} {'faces':>7s} {'fastest':>8s} {'median':>8s}")
        for hex_faces in sizes:
            for label, path in make_inputs(folder, hex_faces):
                times = []
                for _ in range(max(args.repeat, 1)):
                    t0 = time.perf_counter()
                    polypat(
                        "symmetry",
                        "suggest",
                        path.name,
                        "--reference",
                        "roof.obj",
                        "--json",
                        cwd=folder,
                    )
                    times.append(time.perf_counter() - t0)
                print(
                    f"{label:8s} {face_count(path):7d} {min(times):7.2f}s {statistics.median(times):7.2f}s",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
