"""Rebuild the viewer's vendored three.js bundle (``assets/three.bundle.min.js``) from npm.

The viewer page must open from disk with no network, so three.js is shipped inside polypat: the
parts the viewer uses (``assets/three.entry.js``) of the pinned npm release, tree-shaken and
minified by esbuild into one classic script that defines the global ``THREE``. Run this only to
change the pinned version (needs node and npm; it downloads from the npm registry):

    python -m polypat.viewer.vendor            # writes assets/three.bundle.min.js and the licence
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

THREE_VERSION = "0.188.0"
ESBUILD_VERSION = "0.25"
ASSETS = Path(__file__).resolve().parent / "assets"


def build(out_dir: Path = ASSETS) -> Path:
    """Download three and esbuild into a temporary folder, bundle, copy the result and licence."""
    npm = shutil.which("npm")
    if npm is None:
        raise SystemExit("polypat.viewer.vendor: needs npm (Node.js)")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        subprocess.run([npm, "init", "-y"], cwd=work, check=True, capture_output=True)
        subprocess.run(
            [
                npm,
                "install",
                "--no-audit",
                "--no-fund",
                f"three@{THREE_VERSION}",
                f"esbuild@{ESBUILD_VERSION}",
            ],
            cwd=work,
            check=True,
        )
        shutil.copy(ASSETS / "three.entry.js", work / "entry.js")
        subprocess.run(
            [
                str(work / "node_modules" / ".bin" / "esbuild"),
                "entry.js",
                "--bundle",
                "--minify",
                "--format=iife",
                "--global-name=THREE",
                "--legal-comments=none",
                "--outfile=three.bundle.min.js",
            ],
            cwd=work,
            check=True,
        )
        out_dir.mkdir(parents=True, exist_ok=True)
        shutil.copy(work / "three.bundle.min.js", out_dir / "three.bundle.min.js")
        shutil.copy(work / "node_modules" / "three" / "LICENSE", out_dir / "LICENSE.three.txt")
    return out_dir / "three.bundle.min.js"


if __name__ == "__main__":
    print(build())
    sys.exit(0)
