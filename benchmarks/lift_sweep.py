"""Exact periodic lifts of every pattern of ``polypat pattern --list`` at random curvatures.

Prints a Markdown table (the one in docs/guide/lifts.md): per pattern and (k1, k2), whether
an exact embedded lift was found, its planarity residual, convexity, corner-angle range,
edge-length ratio, and the verdicts. Usage: ``python benchmarks/lift_sweep.py [SEED]``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from polypat.analysis.exact import exact_lift
from polypat.analysis.lifting import Paraboloid
from polypat.patterns import list_patterns


def main(seed: int = 25) -> None:
    rng = np.random.default_rng(seed)
    names = list(dict.fromkeys(r["select"] for r in list_patterns()))
    print(
        "| pattern | k1, k2 | outcome | planarity | convex | corners (deg) | edge ratio | reason / verdict | s |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name in names:
        for sign in (1, -1):
            k2 = float(np.round(rng.uniform(0.2, 1.0), 2)) * sign
            k1 = 1.0
            t = time.perf_counter()
            try:
                r = exact_lift(name, Paraboloid(k1, k2))
            except Exception as exc:  # report, keep sweeping
                print(f"| {name} | {k1:g}, {k2:g} | error | | | | | {exc} | |")
                continue
            s = r.summary()
            dt = time.perf_counter() - t
            outcome = "exact lift" if r.ok else "no lift found"
            why = "; ".join(s["verdicts"] + ([] if r.ok else s["problems"])) or "-"
            why = why.replace("|", "/")
            if len(why) > 220:
                why = why[:217] + "..."
            print(
                f"| {name} | {k1:g}, {k2:g} | {outcome} | {s['residual']:.1e} | {'yes' if r.convex else 'no'} | "
                f"{s['min_corner_deg']:.0f}-{s['max_corner_deg']:.0f} | {s['edge_ratio']:.2f} | {why} | {dt:.1f} |",
                flush=True,
            )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 25)
