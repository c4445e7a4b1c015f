"""``polypat panels RESULT -o DIR``: flat panels, IDs, schedule, distinct shapes and cutting sheets."""

from __future__ import annotations

import argparse
import sys

HELP = "flat panels of a planar pattern: IDs, schedule, distinct shapes, cutting sheets (DXF, SVG)"

DESCRIPTION = """\
Turn every face of a planarized pattern into a flat panel with a readable ID and write, into
the folder DIR:
  schedule.csv, types.csv   per panel: ID, tile type, shape type, sides, area, perimeter, largest
                            dimension, minimum bounding rectangle, shortest edge, corner angles,
                            flattening error, distance to the reference; per edge the neighbour's
                            ID and the fold angle
  panels.json               the same, the summary, the sheet placements, outlines and frames
  sheet_NNN.dxf / .svg      cutting sheets: layer CUT (closed polylines), ID (text), SHEET (border)
  panels.usda               the mesh with the IDs (primvars:polypat:panelId) and shape types
  panels.3dm                Rhino: closed polylines and planar surfaces, a layer per tile type,
                            the schedule's fields as user strings, colours by --color-by
  panels.glb                glTF: coloured panels and edges, IDs and fields in extras
Lengths are given and reported in --units (model units come from the file's metersPerUnit;
files without units are metres). Panels congruent within --tolerance (largest corner distance
after the best rigid fit) are one distinct shape. DIR is written whole or not at all.
Writers are plugins (polypat plugins lists them under panel_writer)."""

EPILOG = """\
examples:
  polypat panels planar.usda -o panels --reference surface.obj
  polypat panels planar.usda -o panels --sheet 3000x1500 --gap 8 --kerf 0.3 --tolerance 0.5
  polypat panels planar.usda -o panels --no-mirror --json"""


def register(subparsers) -> None:
    from . import add_json_flag, add_name_option, add_reference_options, add_up_axis_option

    p = subparsers.add_parser(
        "panels",
        help=HELP,
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("result", metavar="RESULT", help="planar pattern (USD, OBJ, OFF, PLY, ...)")
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="DIR",
        help="folder to write (new, or an earlier output)",
    )
    add_reference_options(p, "reference surface: the schedule gives each panel's distance to it")
    p.add_argument(
        "--units",
        dest="display_units",
        default="mm",
        choices=["mm", "cm", "m"],
        help="units of the schedule, the sheets and the length options (default mm)",
    )
    p.add_argument(
        "--sheet",
        default="2500x1250mm",
        metavar="WxH",
        help="sheet size, in --units unless it names its own (default 2500x1250mm)",
    )
    p.add_argument(
        "--gap",
        default="10mm",
        metavar="G",
        help="space between panels and to the sheet's edge (default 10mm)",
    )
    p.add_argument(
        "--kerf",
        default="0mm",
        metavar="K",
        help="cut width: cut paths offset outwards by half of it (default 0)",
    )
    p.add_argument(
        "--tolerance",
        default="1mm",
        metavar="T",
        help="congruence tolerance of the distinct shapes (default 1 mm)",
    )
    p.add_argument(
        "--no-mirror",
        action="store_true",
        help="mirror images are different panels (one-sided cladding)",
    )
    p.add_argument(
        "--max-flatness",
        metavar="F",
        help="refuse panels whose flattening error exceeds F (default 1 %% of the mean edge)",
    )
    p.add_argument(
        "--nesting",
        default="auto",
        choices=["auto", "rect", "shape"],
        help="bounding rectangles (rect), true-shape shelves (shape) or the better of both (auto)",
    )
    from ..io._panels import COLOR_BY

    p.add_argument(
        "--color-by",
        default="panel-type",
        choices=COLOR_BY,
        metavar="MODE",
        help="colours of panels.3dm and panels.glb: "
        + ", ".join(COLOR_BY)
        + " (default panel-type; closeness needs --reference)",
    )
    p.add_argument(
        "--format",
        metavar="F,..",
        help="only these panel writers (default all installed: dxf,svg,csv,json,usd,3dm,glb)",
    )
    add_name_option(p, "RESULT")
    add_up_axis_option(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..errors import naming
    from ..fabrication import panels, parse_length, parse_sheet
    from . import load_input, load_reference_input, print_json

    u = args.display_units
    sheet = parse_sheet(args.sheet, u)
    gap = parse_length(args.gap, u, "--gap")
    kerf = parse_length(args.kerf, u, "--kerf")
    tol = parse_length(args.tolerance, u, "--tolerance")
    flat = (
        None if args.max_flatness is None else parse_length(args.max_flatness, u, "--max-flatness")
    )
    formats = None if not args.format else [f.strip() for f in args.format.split(",") if f.strip()]
    if formats:
        from ..registry import get_registry

        for f in formats:
            get_registry().get("panel_writer", f)
    mesh = load_input(args.result, args)
    reference = load_reference_input(args)

    def progress(msg: str) -> None:
        print(f"polypat: {msg}", file=sys.stderr, flush=True)

    with naming(args.result, about="not flat panels"):
        res = panels(
            mesh,
            reference,
            units=u,
            sheet=sheet,
            gap=gap,
            kerf=kerf,
            tolerance=tol,
            mirror=not args.no_mirror,
            max_flatness=flat,
            nesting=args.nesting,
            color_by=args.color_by,
            progress=progress,
        )
    progress(f"writing {args.output} ({', '.join(formats) if formats else 'every panel writer'})")
    files = res.write(args.output, formats)
    if args.json:
        print_json(
            {
                **res.summary,
                "types": [{k: v for k, v in t.items() if k != "members"} for t in res.type_table()],
                "output": str(args.output),
                "files": [str(f) for f in files],
            }
        )
        return 0
    print(format_summary(res.summary, res.type_table()))
    print(f"wrote {args.output} ({len(files)} files)")
    return 0


def format_summary(s: dict, types: list[dict]) -> str:
    """Human-readable lines of a panels summary."""
    u = s["units"]
    n = s["nesting"]
    names = {"rect": "bounding rectangles", "shape": "true-shape shelves"}
    lines = [
        f"{s['n_panels']} panels ({s['n_tile_types']} tile types), {s['n_types']} distinct shapes within "
        f"{s['tolerance']:g} {u} ({'mirror images the same' if s['mirror'] else 'mirror images differ'})"
    ]
    for t in types[:12]:
        lines.append(
            f"  {t['type']:<6} {t['sides']:>2} sides  x {t['quantity']:<5} e.g. {t['representative']}"
        )
    if len(types) > 12:
        lines.append(f"  ... {len(types) - 12} more (types.csv)")
    lines.append(
        f"flattening error max {s['flatness_max']:.3g} {u} ({s['flatness_max_ratio']:.2e} mean edges); "
        f"mean edge {s['mean_edge']:.4g} {u}, shortest edge {s['shortest_edge']:.4g} {u}"
    )
    if "reference_vertex_max" in s:
        lines.append(
            f"distance to the reference: corners up to {s['reference_vertex_max']:.3g} {u} "
            f"({s['reference_vertex_max_ratio']:.2e} mean edges), centres up to "
            f"{s['reference_center_max']:.3g} {u}"
        )
    others = "; ".join(
        f"{names[k]}: {v['sheets']} sheets"
        for k, v in n.items()
        if k not in ("method", n["method"])
    )
    w, h = s["sheet"]
    lines.append(
        f"{s['n_sheets']} sheets {w:g} x {h:g} {u}, material use {100 * s['material_use']:.1f} % "
        f"({names[n['method']]}{'; ' + others if others else ''})"
    )
    return "\n".join(lines)
