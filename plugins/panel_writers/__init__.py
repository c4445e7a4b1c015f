"""Built-in panel writers of ``polypat panels``: cutting sheets (DXF, SVG), the schedule (CSV, JSON)
and the panels as models (USD, Rhino .3dm, glTF .glb).

Registered through the ``polypat`` entry-point group like a third-party panel writer.
"""

from __future__ import annotations

from polypat import hookimpl
from polypat.descriptors import PanelWriterDescriptor


def _dxf():
    from .sheets import write_dxf

    return write_dxf


def _svg():
    from .sheets import write_svg

    return write_svg


def _csv():
    from .schedule import write_csv

    return write_csv


def _json():
    from .schedule import write_json

    return write_json


def _usd():
    from .schedule import write_usd

    return write_usd


def _3dm():
    from .models import write_3dm

    return write_3dm


def _glb():
    from .models import write_glb

    return write_glb


@hookimpl
def polypat_register_panel_writers():
    return [
        PanelWriterDescriptor(
            name="dxf",
            description="cutting sheets: one DXF per sheet, layers CUT (closed "
            "polylines) and ID (engraved text)",
            factory=_dxf,
            extensions=(".dxf",),
        ),
        PanelWriterDescriptor(
            name="svg",
            description="cutting sheets as SVG (the DXF's CUT and ID layers)",
            factory=_svg,
            extensions=(".svg",),
        ),
        PanelWriterDescriptor(
            name="csv",
            description="panel schedule and distinct shapes as CSV",
            factory=_csv,
            extensions=(".csv",),
        ),
        PanelWriterDescriptor(
            name="json",
            description="panels.json: summary, schedule, types, sheet placements, "
            "outlines and frames",
            factory=_json,
            extensions=(".json",),
        ),
        PanelWriterDescriptor(
            name="usd",
            description="panels.usda: the mesh with the panel IDs and shape types "
            "as uniform primvars",
            factory=_usd,
            extensions=(".usda",),
        ),
        PanelWriterDescriptor(
            name="3dm",
            description="panels.3dm (Rhino): closed polylines and planar surfaces on "
            "tile-type layers, the schedule's fields as user strings",
            factory=_3dm,
            extensions=(".3dm",),
        ),
        PanelWriterDescriptor(
            name="glb",
            description="panels.glb (glTF): coloured panels, edges, the IDs and the "
            "schedule's fields in extras",
            factory=_glb,
            extensions=(".glb",),
        ),
    ]
