"""Cutting sheets: DXF (ezdxf) and SVG, one file per sheet.

Layers: ``CUT`` (each panel's cut path, a closed LWPOLYLINE: its outline, offset outwards by half
the kerf where there is one), ``ID`` (the panel ID as TEXT, to engrave) and ``SHEET`` (the sheet's
border, not to cut). Coordinates in the result's display units (``$INSUNITS`` says which).
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

#: DXF $INSUNITS codes
_INSUNITS = {"mm": 4, "cm": 5, "m": 6}


def _label(pl, label: str) -> tuple[tuple[float, float], float]:
    """Where the ID goes and its text height: the outline's centroid, or its pole of
    inaccessibility (shapely's polylabel, the point farthest inside) where that has more than
    1.25 times the room, and a height whose text box (0.6 of the height per
    character) fits in the circle of that distance, at most a fifth of the panel's smaller extent.
    The centroid put IDs across the edge of triangles and other pointed panels."""
    from shapely.geometry import Polygon
    from shapely.ops import polylabel

    poly = Polygon(pl.outline)
    span = np.ptp(pl.outline, axis=0)
    try:
        spot = polylabel(poly, tolerance=max(float(span.min()) / 50, 1e-9))
        r = float(poly.exterior.distance(spot))
        xy = (float(spot.x), float(spot.y))
        centre = poly.centroid
        rc = float(poly.exterior.distance(centre)) if poly.contains(centre) else 0.0
        if rc >= 0.8 * r:  # nearly as much room at the centroid: centred IDs read better
            xy, r = (float(centre.x), float(centre.y)), rc
    except Exception:  # a degenerate outline: its centroid
        xy, r = tuple(float(v) for v in pl.label), float(span.min()) / 4
    n = max(len(label), 1)
    fit = 0.9 * r / float(np.hypot(0.3 * n, 0.5))
    return xy, max(min(fit, 0.2 * float(span.min())), 1e-6)


def write_dxf(result, folder) -> list[Path]:
    """One DXF (R2010) per sheet, layers CUT, ID and SHEET, ``$INSUNITS`` the display units.

    Every sheet file is the same document but for its entities: the document (header, layer
    table, blocks, objects) is exported once as a template, and each sheet's entities, made by
    ezdxf in that document (their handles below the template's ``$HANDSEED``), are exported
    into its ENTITIES section. Saving a whole document costs about 20 ms whatever it holds, which for the 1,800
    sheets of 10,000 panels was 45 s; the shared template makes a sheet cost its entities only.
    """
    import io

    import ezdxf
    from ezdxf.enums import TextEntityAlignment
    from ezdxf.lldxf.tagwriter import TagWriter
    from ezdxf.tools.handle import HandleGenerator

    ids = result.panels.ids
    doc = ezdxf.new("R2010", setup=False)
    doc.header["$INSUNITS"] = _INSUNITS.get(result.units, 0)
    doc.layers.add("CUT", color=1)
    doc.layers.add("ID", color=5)
    doc.layers.add("SHEET", color=8)
    msp = doc.modelspace()
    # the template's $HANDSEED: past every handle the sheets' entities take (each sheet's start anew
    # or, where ezdxf keeps counting, one after the other)
    first = int(str(doc.entitydb.handles), 16)
    n_entities = sum(2 * len(sheet.items) + 1 for sheet in result.sheets)
    generator = doc.entitydb.handles
    doc.entitydb.handles = HandleGenerator("%X" % (first + n_entities + 16))
    buf = io.StringIO()
    doc.write(buf)
    template = buf.getvalue()
    doc.entitydb.handles = generator
    generator.reset("%X" % first)
    marker = "ENTITIES\n"
    head_end = template.index(marker, template.index("SECTION")) + len(marker)
    tail_start = template.index("  0\nENDSEC\n", head_end)
    head, tail = template[:head_end], template[tail_start:]
    out = []
    for sheet in result.sheets:
        msp.add_lwpolyline(
            [(0, 0), (sheet.width, 0), (sheet.width, sheet.height), (0, sheet.height)],
            close=True,
            dxfattribs={"layer": "SHEET"},
        )
        for pl in sheet.items:
            label = str(ids[pl.panel])
            msp.add_lwpolyline(pl.cut.tolist(), close=True, dxfattribs={"layer": "CUT"})
            xy, height = _label(pl, label)
            msp.add_text(label, height=height, dxfattribs={"layer": "ID"}).set_placement(
                xy, align=TextEntityAlignment.MIDDLE_CENTER
            )
        body = io.StringIO()
        writer = TagWriter(body, dxfversion=doc.dxfversion)
        for entity in msp:
            entity.export_dxf(writer)
        msp.delete_all_entities()
        path = Path(folder) / f"sheet_{sheet.index + 1:03d}.dxf"
        path.write_text(head + body.getvalue() + tail, encoding="utf-8")
        out.append(path)
    return out


def write_svg(result, folder) -> list[Path]:
    ids = result.panels.ids
    u = result.units
    out = []
    for sheet in result.sheets:
        W, H = sheet.width, sheet.height
        lines = [
            f'<svg xmlns="http://www.w3.org/2000/svg" width="{W:g}{u}" height="{H:g}{u}" '
            f'viewBox="0 0 {W:g} {H:g}">',
            f'<g id="SHEET"><rect x="0" y="0" width="{W:g}" height="{H:g}" fill="none" stroke="#888" '
            f'stroke-width="{max(W, H) / 2000:g}"/></g>',
            f'<g id="CUT" fill="#dde8f3" stroke="#c00" stroke-width="{max(W, H) / 2000:g}">',
        ]
        for pl in sheet.items:
            pts = " ".join(f"{x:.3f},{H - y:.3f}" for x, y in pl.cut)
            lines.append(f'<polygon data-id="{escape(str(ids[pl.panel]))}" points="{pts}"/>')
        lines.append("</g>")
        lines.append(
            '<g id="ID" fill="#024" font-family="sans-serif" text-anchor="middle" '
            'dominant-baseline="middle">'
        )
        for pl in sheet.items:
            label = str(ids[pl.panel])
            (x, y), height = _label(pl, label)
            lines.append(
                f'<text x="{x:.3f}" y="{H - y:.3f}" font-size="{height:.3f}">{escape(label)}</text>'
            )
        lines.append("</g></svg>")
        path = Path(folder) / f"sheet_{sheet.index + 1:03d}.svg"
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        out.append(path)
    return out
