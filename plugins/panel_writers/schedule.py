"""The panel schedule as CSV (``schedule.csv``, ``types.csv``) and JSON (``panels.json``)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from polypat.jsonutil import to_jsonable

_FIELDS = [
    "id",
    "tile_type",
    "type",
    "sides",
    "area",
    "perimeter",
    "largest_dimension",
    "rect_width",
    "rect_height",
    "shortest_edge",
    "min_angle",
    "max_angle",
    "flatness",
    "reference_vertex_max",
    "reference_center",
]


def _fmt(v):
    return f"{v:.6g}" if isinstance(v, float) else v


def columns(result) -> dict[str, list]:
    """The schedule as columns: header (lengths suffixed by the units, ``area_mm2``) -> one value per
    panel; per-edge figures as ``;``-joined text in the panel's edge order. The CSV's columns and
    the user strings / extras of the Rhino and glTF panels."""
    rows = result.schedule()
    fields = [f for f in _FIELDS if not rows or f in rows[0]]
    u = result.units
    plain = ("id", "tile_type", "type", "sides", "min_angle", "max_angle")
    out: dict[str, list] = {}
    for f in fields:
        out[f"area_{u}2" if f == "area" else (f if f in plain else f"{f}_{u}")] = [
            r[f] for r in rows
        ]
    out[f"edge_lengths_{u}"] = [";".join(f"{x['length']:.6g}" for x in r["edges"]) for r in rows]
    out["neighbors"] = [";".join(x["neighbor"] or "" for x in r["edges"]) for r in rows]
    out["folds_deg"] = [
        ";".join("" if x["fold"] is None else f"{x['fold']:.4f}" for x in r["edges"]) for r in rows
    ]
    return out


def write_csv(result, folder) -> list[Path]:
    cols = columns(result)
    path = Path(folder) / "schedule.csv"
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(list(cols))
        for row in zip(*cols.values()):
            w.writerow([_fmt(v) for v in row])
    tpath = Path(folder) / "types.csv"
    with open(tpath, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["type", "sides", "quantity", "representative", "members"])
        for t in result.type_table():
            w.writerow(
                [t["type"], t["sides"], t["quantity"], t["representative"], " ".join(t["members"])]
            )
    return [path, tpath]


def write_json(result, folder) -> list[Path]:
    ps = result.panels
    ids = ps.ids
    sheets = [
        {
            "sheet": s.index + 1,
            "width": s.width,
            "height": s.height,
            "panels": [
                {
                    "id": str(ids[p.panel]),
                    "angle_deg": float(np.degrees(p.angle)),
                    "offset": p.offset.tolist(),
                }
                for p in s.items
            ],
        }
        for s in result.sheets
    ]
    doc = {
        "summary": result.summary,
        "options": result.options,
        "types": result.type_table(),
        "schedule": result.schedule(),
        "sheets": sheets,
        "outlines": {
            "units": "model",
            "panels": [
                {
                    "id": str(ids[f]),
                    "outline": ps.polygon(f).tolist(),
                    "frame": ps.frames[f].tolist(),
                }
                for f in range(ps.n)
            ],
        },
    }
    path = Path(folder) / "panels.json"
    path.write_text(json.dumps(doc, default=to_jsonable, separators=(",", ":")), encoding="utf-8")
    return [path]


def write_usd(result, folder) -> list[Path]:
    from polypat.io import save

    path = Path(folder) / "panels.usda"
    save(path, result.mesh)
    return [path]
