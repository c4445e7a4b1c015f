"""The viewer page in headless Chromium: page size, load time and frame rate by panel count.

Writes viewer pages of lifted hexagon patterns (5,000, 20,000 and 80,000 panels by default), opens
each from disk in Debian's headless Chromium (through playwright, as tests/test_viewer.py does),
and prints per page: the HTML size, the time from navigation to the first drawn frame, the page
script's own time split into its steps (base64 decode, panel geometry, edges and reference,
colours, first frame), and the frames per second while the camera turns for 3 s.

Headless Chromium has no GPU here: WebGL runs on SwiftShader, a CPU rasterizer, so the frame rate
is a floor for what a desktop browser with a graphics card shows. The issue's target (loaded under
2 s, above 30 frames/s for 20,000 panels) is about such a desktop.

    python benchmarks/bench_viewer.py                 # 5k, 20k, 80k panels
    python benchmarks/bench_viewer.py --panels 20000  # one size
    python benchmarks/bench_viewer.py --json
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-gpu-sandbox",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]


def hex_result(panels: int):
    """A hexagon pattern of about ``panels`` faces on a wavy surface (not planar: the planarity
    colours vary)."""
    from polypat import lattice

    nx = int(round(np.sqrt(panels * 1.28)))
    ny = max(1, int(round(panels / nx)))
    mesh = lattice.planar("hex", nx, ny)
    V = mesh.vertices.copy()
    span = np.ptp(V[:, :2], axis=0).max()
    V[:, 2] = 0.08 * span * np.sin(4 * V[:, 0] / span) * np.cos(3 * V[:, 1] / span)
    return mesh.with_vertices(V)


def measure(browser, mesh, folder: Path, turn_ms: int = 3000) -> dict:
    import polypat

    out = folder / f"view-{mesh.n_faces}.html"
    t0 = time.perf_counter()
    polypat.view(mesh, out)
    write_s = time.perf_counter() - t0
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    t0 = time.perf_counter()
    page.goto(out.as_uri())
    page.wait_for_function("window.polypat && window.polypat.ready", timeout=600_000)
    ready_s = time.perf_counter() - t0
    stats = page.evaluate("window.polypat.stats")
    fps = page.evaluate(f"window.polypat.measureFps({turn_ms})")
    page.close()
    return {
        "panels": mesh.n_faces,
        "triangles": stats["triangles"],
        "html_mb": out.stat().st_size / 1e6,
        "write_s": write_s,
        "ready_s": ready_s,
        "script_s": stats["loadMs"] / 1000,
        "phases_ms": stats.get("phases", {}),
        "fps": fps,
        "software_renderer": stats["software"],
        "errors": errors,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--panels", type=int, nargs="*", default=[5000, 20000, 80000])
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args(argv)
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        print(
            "bench_viewer: needs Debian's chromium package (apt-get install chromium)",
            file=sys.stderr,
        )
        return 2
    from playwright.sync_api import sync_playwright

    rows = []
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=ARGS)
        for n in args.panels:
            rows.append(measure(browser, hex_result(n), Path(tmp)))
        browser.close()
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print("viewer in headless Chromium (SwiftShader: CPU rendering, no GPU)")
    print(
        f"{'panels':>8} {'HTML MB':>8} {'write s':>8} {'ready s':>8} {'script s':>9} {'fps':>6}  script steps (ms)"
    )
    for r in rows:
        steps = ", ".join(f"{k} {v:.0f}" for k, v in r["phases_ms"].items())
        print(
            f"{r['panels']:>8,} {r['html_mb']:>8.1f} {r['write_s']:>8.2f} {r['ready_s']:>8.2f} "
            f"{r['script_s']:>9.2f} {r['fps']:>6.1f}  {steps}"
        )
        if r["errors"]:
            print(f"         page errors: {r['errors']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
