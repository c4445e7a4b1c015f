"""``polypat view RESULT -o view.html``: a self-contained HTML viewer of a result."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import PolypatError
from ..io.atomic import atomic_path
from ..io.guard import check_outputs
from ..viewer import COLOR_MODES, MAX_FACES, page
from . import (
    add_json_flag,
    add_name_option,
    add_reference_options,
    add_up_axis_option,
    load_input,
    load_reference_input,
    print_json,
)

HELP = "write a self-contained HTML viewer of a result (turn it around, colour modes, panel info)"

DESCRIPTION = """\
Write one HTML file that opens from disk in any browser, with no network: the panels with
their edges, coloured by planarity, deviation from the reference (with --reference),
central-symmetry defect, tile type or panel type (after 'polypat panels'), with a legend in
the colours of 'polypat render'; hover or click a panel for its ID and metrics (lengths in mm
when the file records its units); the reference ghosted (toggle); orbit (left drag), pan
(right drag), zoom (wheel) and a 'fit' button. three.js is inside the page."""

EPILOG = """\
examples:
  polypat view planar.usda -o planar.html
  polypat view planar.usda --reference surface.obj -o planar.html --color deviation
  polypat optimize p.usda --reference s.obj -o out.usda --watch     # the same page, live"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "view",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("mesh", metavar="RESULT", help="mesh file (USD, OBJ, OFF, PLY, ...)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.html", help="HTML file to write")
    p.add_argument(
        "--color",
        choices=COLOR_MODES,
        default=None,
        help="colour mode shown first (default planarity; the page switches between all that apply)",
    )
    add_reference_options(
        p, "reference surface mesh (shown ghosted; enables the deviation colours)"
    )
    p.add_argument("--title", help="page title (default: the file name)")
    p.add_argument(
        "--max-faces",
        type=int,
        default=MAX_FACES,
        metavar="N",
        help=f"refuse meshes with more faces (default {MAX_FACES:,})",
    )
    add_name_option(p, "RESULT")
    add_up_axis_option(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    if Path(args.output).suffix.lower() not in (".html", ".htm"):
        raise PolypatError(
            "the viewer is written as HTML: give a .html file name", path=args.output
        )
    check_outputs([("-o", args.output)], [("RESULT", args.mesh), ("--reference", args.reference)])
    mesh = load_input(args.mesh, args)
    if args.color == "deviation" and not args.reference:
        raise PolypatError("--color deviation needs --reference REF")
    reference = load_reference_input(args)
    try:
        pg = page(
            mesh,
            reference=reference,
            title=args.title or Path(args.mesh).name,
            color=args.color,
            max_faces=args.max_faces,
        )
    except PolypatError as exc:
        raise PolypatError(exc.reason, path=args.mesh) from None

    out = Path(args.output)
    if not out.parent.exists():
        raise PolypatError("the folder does not exist", path=out)
    with atomic_path(out, suffix=".html") as tmp:
        Path(tmp).write_text(pg.html, encoding="utf-8")
    info = {
        "output": str(out),
        "panels": pg.header["n_faces"],
        "modes": pg.modes,
        "bytes": out.stat().st_size,
        "reference": bool(reference is not None),
    }
    if args.json:
        print_json(info)
    else:
        print(
            f"wrote {out} ({pg.header['n_faces']:,} panels, {out.stat().st_size / 1e6:.1f} MB; "
            f"colours: {', '.join(pg.modes)})"
        )
    return 0
