"""``polypat sample NAME -o DIR``: a complete, runnable example for a paper figure.

Writes into DIR the reference surface (OBJ), the base mesh(es) (USD), one
pipeline config per variant of the figure (TOML, validated against
``schemas/config.schema.json``) and a README with the commands. The catalogue
below is the single source of the ``samples/`` folders of the repository.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .. import basemesh, surfaces
from ..errors import ConfigError, FormatError
from ..io import save
from ..io.atomic import atomic_write_text
from . import add_json_flag, print_json

HELP = (
    "write a runnable example (reference, base mesh, pipeline configs, README) for a paper figure"
)
DESCRIPTION = """\
Write a complete example for one of the paper's figures into DIR:
  reference_<surface>.obj   fine reference triangle mesh
  base_<kind>.usda          coarse base mesh on it
  <variant>.toml            pipeline configs (run with: polypat run DIR/<variant>.toml)
  README.md                 what it shows and the commands that rebuild it

--coarse writes a small, fast variant (fewer faces and iterations, for CI).

examples:
  polypat sample --list
  polypat sample fig17_cyclide_patterns -o fig17 && polypat run fig17/3464_face.toml"""


@dataclass(frozen=True)
class Variant:
    """One pipeline config of a sample."""

    base: str  # key into Sample.bases
    pattern: str
    symmetry: str | None = None
    strips: str | None = None
    weights: dict = field(default_factory=lambda: {"planarity": 1.0, "closeness": 0.1})
    note: str = ""
    symmetry_options: dict = field(default_factory=dict)  # [symmetry.options]
    iterations: tuple[int, int] | None = None  # full, coarse; default: the sample's
    reference: str | None = None  # key into Sample.surfaces; default: the base's surface
    options: dict = field(default_factory=dict)  # [optimize.options] (boundary, terms, ...)
    planar: bool = True  # False: the figure's point is that this run does not get planar (< 1e-2)


@dataclass(frozen=True)
class Fabrication:
    """The end of a sample: one variant's result checked and turned into panels.

    ``check`` and ``panels`` are the options of ``polypat check`` and ``polypat panels`` after the
    result (the reference is added); ``measured`` what ``polypat panels`` printed on the coarse run
    (shown in the README)."""

    variant: str
    check: tuple[str, ...] = ()
    panels: tuple[str, ...] = ()
    measured: str = ""
    note: str = ""


@dataclass(frozen=True)
class Sample:
    title: str
    summary: str
    surfaces: dict  # key -> (surface name, params)
    bases: dict  # key -> (surface key, kind, faces, coarse faces, align)
    variants: dict  # config stem -> Variant
    pending: str = ""
    iterations: tuple[int, int] = (40, 20)  # full, coarse
    figure: str = ""  # what the paper's figure shows
    fabrication: Fabrication | None = None  # polypat check + polypat panels on one variant's result
    resolution: tuple[int, int] = (160, 64)


_W = {"planarity": 1.0, "closeness": 0.1}
# section 7: planarity 5-10 for (4,6,12), self-intersection weight equal to the planarity weight;
# also where the default weights left folded (self-intersecting) faces (Figs. 4, 29 edge-midpoint)
_W5 = {"planarity": 5.0, "closeness": 0.1, "self-intersection": 5.0}
# symmetry pairs from the center's own vertices only: with the ring of vertices around each
# center (Figs. 13c, 16) the closed knot / cyclide patterns shrank off the surface (coarse knot
# (3,4,6,4) face: closeness 2.1 mean edges, 127 flipped faces; without: 0.011, none flipped)
_NO_RING = {"ring": False}
# stronger degeneracy terms (defaults 0.01) where the 12-gon / hexagon patterns collapsed short
# edges (coarse roof (4,6,12): min edge 0.047 -> 0.36 mean edges)
_EDGES = {"min-edge": 0.1, "edge-ratio": 0.05}
# section 7's upper planarity weight for the (4,8,8) knot runs with strip mirrors: with _W5 the
# 'straight' strips (octagon chains along the base diagonals) ended with 27 folded faces
# (coarse; with the variable Eq. 9 fan centres: min edge 0.04), with planarity 10 and no edge
# terms min edge 0.05; with both: all three pass
# Fig. 4 with the pattern's boundary free on a reference reaching beyond it, as tests/test_symmetry.py
# runs it: Eq. 11 at l_min = 0.8 keeps the open pattern from sliding into the flattest region and
# shrinking (with the default 0.5, measured there: mean edge halved, extent 10 -> 7.3 m)
_FREE_HP = {
    "boundary": "free",
    "terms": {
        "planarity": {},
        "closeness": {},
        "min-edge": {"l_min": 0.8},
        "edge-ratio": {},
        "self-intersection": {},
    },
}
_W10 = {"planarity": 10.0, "closeness": 0.1, "self-intersection": 10.0, **_EDGES}
# (4,8,8) bases: the quad lattice turned 45 degrees (basemesh align='diagonal'), so the squares
# face the octagons along the curvature lines (conjugate at any curvature). Truncating the
# curvature-line lattice puts the square-octagon edges across the base diagonals, whose conjugate
# directions flip side where the curvature is negative: planar squares there fold or leave the
# surface. Coarse, current optimizer: axis lattice closeness max 0.14-0.39 mean edges vs
# 0.01-0.06 diagonal, knot at 150 faces 48 flipped vs none; before the optimizer's variable
# Eq. 9 fan centres every (4,8,8) run on the axis lattice ended with flipped faces (cyclide
# 7-16, knot 60-123, also without symmetries and on 4x denser bases).
_488_NOTE = (
    "The quad base is the curvature-line lattice turned by 45 degrees (`polypat base "
    "--align diagonal`): each square tile then meets its four octagons along the "
    "curvature lines, which are conjugate directions at any curvature, so the planar "
    "pattern can stay on the surface; the octagons become non-convex hourglasses on the "
    "negatively curved inner side of the ring (paper, section 3.2). On the curvature-line "
    "lattice itself the square-octagon edges cross the base diagonals, whose conjugate "
    "directions flip side where the curvature is negative, so planar squares there fold "
    "or leave the surface: measured on the coarse runs, closeness max 0.14-0.39 mean "
    "edges instead of 0.01-0.06, 48 flipped faces on a 150-face knot base instead of "
    "none (before the optimizer's variable Eq. 9 fan centres every such run ended with "
    "flipped faces)."
)

#: what ``polypat panels`` printed on the coarse fig17 3464_face result (2026-12-25)
_FIG17_PANELS = """\
1800 panels (3 tile types), 494 distinct shapes within 2 mm (mirror images the same)
  T1      4 sides  x 2     e.g. A01-01
  T2      4 sides  x 4     e.g. A01-10
  T3      4 sides  x 4     e.g. A01-04
  ... 491 more (types.csv)
flattening error max 0.248 mm (2.57e-04 mean edges); mean edge 966.7 mm, shortest edge 446.4 mm
distance to the reference: corners up to 8.9 mm (9.21e-03 mean edges), centres up to 141 mm
114 sheets 6000 x 3210 mm, material use 71.8 % (true-shape shelves; bounding rectangles: 156 sheets)"""

SAMPLES: dict[str, Sample] = {
    "fig01_knot_3464": Sample(
        figure=(
            "Figure 1 shows three (3,4,6,4) patterns tiling a knot, each induced by a different "
            "strip decomposition and its affine symmetries."
        ),
        title="Fig. 1: (3,4,6,4) patterns on a knot",
        summary="Three (3,4,6,4) patterns on a tube around a trefoil torus knot, from one hex "
        "base and different symmetry choices.",
        surfaces={"knot": ("torus-knot", {})},
        bases={"hex": ("knot", "hex", 360, 150, None)},
        variants={
            "face": Variant("hex", "3.4.6.4", "face", "canonical", symmetry_options=_NO_RING),
            "vertex": Variant(
                "hex",
                "3.4.6.4",
                "vertex",
                "canonical",
                symmetry_options=_NO_RING,
                weights={"planarity": 1.0, "closeness": 0.5},
            ),
            "hexagons": Variant(
                "hex",
                "3.4.6.4",
                "face",
                "canonical",
                symmetry_options={**_NO_RING, "tile_type": "face-hexagon"},
            ),
        },
        pending="The paper's three solutions differ in their strip decompositions; the strip "
        "generators installed here are 'canonical', 'straight' and 'seed' (try them in "
        "symmetry.strips). On this pattern they give the same face pairs: its symmetries are "
        "the half-turns about the even faces' barycenters (`face`: squares and hexagons; "
        "`hexagons`: the hexagons only, the squares free) and about its vertices (valence 4). "
        "Edge-midpoint symmetry does not apply: every edge joins a square to a triangle or a "
        "hexagon (an earlier `edge_midpoint` config here found no pairs and ran without "
        "symmetry; such a config is now refused).",
    ),
    "fig04_bilinear_quads": Sample(
        figure=(
            "Figure 4 planarizes a quad mesh along the parameter lines of a bilinear surface: "
            "over-constrained with a smoothness regularizer (left), planar but chaotic without "
            "one (middle), regular with edge-midpoint symmetries (right)."
        ),
        title="Fig. 4: planar quads on a bilinear surface",
        summary="A quad mesh along the parameter lines (rulings) of a hyperbolic paraboloid, "
        "planarized as in Fig. 4: with edge-midpoint symmetries (right), without any "
        "regularizer (middle) and with polyline fairness (left), with the boundary on the "
        "patch's edges and, for the middle and right panels, free. The notes say what is "
        "and is not reproduced.",
        # hp_wide: the same surface z = 1.5 - 0.06 x y over 16 x 16 m, for a pattern with a free boundary
        surfaces={
            "hp": ("hyperbolic-paraboloid", {}),
            "hp_wide": (
                "hyperbolic-paraboloid",
                {
                    "length": 16.0,
                    "width": 16.0,
                    "z00": -2.34,
                    "z10": 5.34,
                    "z01": 5.34,
                    "z11": -2.34,
                },
            ),
        },
        bases={"quad": ("hp", "quad", 196, 144, None)},
        variants={
            "edge_midpoint": Variant("quad", "4.4.4.4", "edge-midpoint", weights={**_W5, **_EDGES}),
            "no_regularizer": Variant("quad", "4.4.4.4", "none", note="under-constrained"),
            "fairness": Variant(
                "quad",
                "4.4.4.4",
                "none",
                weights={**_W5, **_EDGES, "fairness": 0.01},
                note="polyline fairness (Tang et al. 2014)",
            ),
            "fairness_heavy": Variant(
                "quad",
                "4.4.4.4",
                "none",
                weights={**_W, "fairness": 1.0},
                planar=False,
                options={"solver_options": {"continuation": False}},
                note="polyline fairness weighted like planarity: over-constrained",
            ),
            "edge_midpoint_free": Variant(
                "quad",
                "4.4.4.4",
                "edge-midpoint",
                reference="hp_wide",
                weights={**_W, "symmetry-axial": 0.1},
                options=_FREE_HP,
                iterations=(150, 100),
            ),
            "no_regularizer_free": Variant(
                "quad",
                "4.4.4.4",
                "none",
                reference="hp_wide",
                weights=_W,
                options=_FREE_HP,
                iterations=(150, 100),
            ),
        },
        pending=(
            "Fig. 4 middle and right are reproduced by the `_free` variants: the pattern's "
            "boundary is free on a reference reaching beyond it. Without a regularizer the quads "
            "get planar and chaotic (full size: edge-midpoint pair defect max 0.91 / mean 0.29 "
            "mean edges, central symmetry max 0.79); with edge-midpoint symmetries planar and "
            "regular (0.044 / 0.008, central symmetry 0.004, closeness max 0.003). The grid does "
            "that by turning 45 degrees onto the principal directions, a conjugate net, and the "
            "pattern shrinks to 66 % of its area (mean edge 0.81x; the optimizer warns, and also "
            "that it weakened the symmetry term to 0.33x on the way). Polyline fairness at 0.01 - 0.1 does the same "
            "there (tests/test_symmetry.py: pair defect max 0.004 - 0.006). With the boundary on "
            "the patch's edges, the figure's setting and the first three variants', "
            "`edge_midpoint` gets planar but its quads are no more half-turn symmetric than "
            "without a regularizer (pair defect max 1.06 / mean 0.16 at full size; "
            "`no_regularizer` 1.53 / 0.26; the input 0.007): the symmetry term cannot hold with "
            "planar faces there and the optimizer weakens it (its warning; kept at weight 0.1 "
            "beside planarity 1, it stays at 0.99 / 0.14). Probably nothing can do better with "
            "that boundary: lifted onto a hyperbolic paraboloid z = c x y, a tiling by half-turns "
            "about edge midpoints is planar exactly when its one plan quadrilateral Q is "
            "(det[1, x, y, xy] = 0 at Q's corners, kept by translations and half-turns in plan), "
            "and a square along the rulings is far from that (det = -h^4 for side h) while the "
            "square turned by 45 degrees meets it. Fig. 4 left is `fairness_heavy`: polyline fairness "
            "weighted like planarity (both 1), at fixed weights as in the paper (solver option "
            "continuation off), keeps the quads as non-planar as they start (full size 1.06e-2, "
            "the input 1.05e-2; coarse 1.24e-2 and 1.23e-2), on the surface (closeness max "
            "0.023): straight rulings are perfectly fair, and planar quads would need bent "
            "polylines -- the paper's remark on ad-hoc regularizers at a high weight. With the "
            "optimizer's default continuation the regularizer is faded once planarity stalls "
            "(planar after 77 iterations, 0.39 mean edges off the surface). At the paper's "
            "regularizer weight (`fairness.toml`: 0.01, with the edge-midpoint variant's other "
            "weights) fairness planarizes this patch (full size 9.4e-4; 7.8e-4 at weight 0.1)."
        ),
    ),
    "fig17_cyclide_patterns": Sample(
        figure=(
            "Figure 17 shows a (3,4,6,4) pattern with face symmetries, a (3,6,3,6)* pattern with "
            "edge symmetries and a (4,8,8) pattern with face symmetries on a Dupin cyclide."
        ),
        title="Fig. 17: semi-regular patterns on a Dupin cyclide",
        summary="(3,4,6,4) with face symmetries, (3,6,3,6)* with edge symmetries and (4,8,8) "
        "with face symmetries on a ring Dupin cyclide (curvature-line chart, "
        "arc-length reparametrized).",
        surfaces={"cyclide": ("cyclide", {})},
        bases={
            "hex": ("cyclide", "hex", 300, 300, None),
            "quad": ("cyclide", "quad", 300, 120, "diagonal"),
        },
        variants={
            "3464_face": Variant("hex", "3.4.6.4", "face", symmetry_options=_NO_RING),
            "3636star_edge": Variant(
                "hex", "3.6.3.6*", "edge", weights={"planarity": 1.0, "closeness": 0.5}
            ),
            "488_face": Variant("quad", "4.8.8", "face", weights=_W5, symmetry_options=_NO_RING),
        },
        pending=_488_NOTE,
        fabrication=Fabrication(
            "3464_face",
            panels=("--sheet", "6000x3210", "--tolerance", "2", "--kerf", "3"),
            measured=_FIG17_PANELS,
            note="Sheets of 6000 x 3210 mm (jumbo glass; the largest hexagons are 2.4 m across), "
            "congruence within 2 mm, a 3 mm kerf. A Dupin cyclide has few symmetries that map "
            "the pattern onto itself, so most panels come in ones, twos and fours. The check "
            "fails the 20 mm deviation limit: the corners are within 8.9 mm of the surface, but "
            "a planar panel 2 m across sags up to 141 mm at its centre away from this curved "
            "surface (the gate measures corners and centres), and 17 squares near the inner "
            "ring are stretched 3.0 - 3.6 : 1 (limit 3); `--max-deviation 150mm --max-stretch 4` "
            "passes it, smaller panels (a finer base) get closer.",
        ),
    ),
    "fig23_freeform_patterns": Sample(
        figure=(
            "Figure 23 shows (3,4,6,4) face, (3,6,3,6) vertex and (4,6,12) face-symmetry patterns"
            " on a freeform surface; Figure 24 a (4,6,12) face and a (3^4,6)* vertex pattern on "
            "an architectural six shape (planarity weight 5 and 10 for the (4,6,12) patterns, "
            "section 7)."
        ),
        title="Figs. 23/24: patterns on a freeform roof and on the architectural six",
        summary="Fig. 23 on a roof with positive, negative and transition regions: (3,4,6,4) "
        "face, (3,6,3,6) vertex and (4,6,12) face symmetries. Fig. 24 on the six-like "
        "vault: (4,6,12) face and (3^4,6)* vertex symmetries.",
        surfaces={"roof": ("roof", {}), "six": ("six", {})},
        bases={"hex": ("roof", "hex", 300, 110, None), "six_hex": ("six", "hex", 300, 110, None)},
        variants={
            "3464_face": Variant("hex", "3.4.6.4", "face"),
            "3636_vertex": Variant("hex", "3.6.3.6", "vertex"),
            "4612_face": Variant(
                "hex",
                "4.6.12",
                "face",
                weights={**_W5, "min-edge": 0.1},
                symmetry_options=_NO_RING,
                iterations=(60, 30),
            ),
            "six_4612_face": Variant(
                "six_hex",
                "4.6.12",
                "face",
                symmetry_options=_NO_RING,
                weights={"planarity": 10.0, "closeness": 0.1, **_EDGES},
            ),
            "six_floret_vertex": Variant("six_hex", "3.3.3.3.6*", "vertex", iterations=(80, 40)),
        },
    ),
    "fig29_two_symmetries": Sample(
        figure=(
            "Figure 29 shows two patterns from different symmetries: face symmetries (left) and "
            "edge-midpoint symmetries (right)."
        ),
        title="Fig. 29: one base, two symmetries",
        summary="The same hexagonal base on the freeform roof planarized with face symmetries "
        "(with closeness of face barycenters, as in the paper) and with edge-midpoint "
        "symmetries.",
        surfaces={"roof": ("roof", {})},
        bases={"hex": ("roof", "hex", 220, 90, None)},
        variants={
            # with the ring pairs (Figs. 13c, 16): the open roof has no closed tube to shrink off, and
            # without them the hexagons turned into a chaos of sizes and near-quads (rendered; the
            # central-symmetry metric did not tell: mean 0.24 either way; closeness max 0.07 -> 0.14)
            "face": Variant(
                "hex",
                "6.6.6",
                "face",
                weights={"planarity": 1.0, "closeness-barycenter": 0.1, **_EDGES},
            ),
            "edge_midpoint": Variant("hex", "6.6.6", "edge-midpoint", weights=_W5),
        },
        pending="The paper does not name Fig. 29's surface; the freeform roof stands in.",
    ),
    "fig30_488_strips": Sample(
        figure=(
            "Figure 30 shows three strip decompositions of a (4,8,8) pattern on the knot model."
        ),
        title="Fig. 30: (4,8,8) on the knot with three strip decompositions",
        summary="A (4,8,8) pattern (truncated quads) on the knot tube with face symmetries "
        "induced by three different strip decompositions.",
        surfaces={"knot": ("torus-knot", {})},
        bases={"quad": ("knot", "quad", 650, 300, "diagonal")},
        variants={
            "canonical": Variant(
                "quad", "4.8.8", "face", "canonical", weights=_W10, symmetry_options=_NO_RING
            ),
            "straight": Variant(
                "quad", "4.8.8", "face", "straight", weights=_W10, symmetry_options=_NO_RING
            ),
            "seed": Variant(
                "quad", "4.8.8", "face", "seed:0:e1", weights=_W10, symmetry_options=_NO_RING
            ),
        },
        pending=_488_NOTE + " The strip decomposition decides the face-symmetry configuration "
        "(each strip face is also mirrored across its strip axis), so the three runs "
        "differ: 'canonical' runs all strips along the tube (octagon, square, octagon, ...), "
        "'straight' mixes those with octagon chains along the base diagonals, 'seed' grows "
        "them from one face. Base sizes: 300 / 650 faces asked (336 / 620 made, 8 / 10 "
        "lattice steps around the tube): at 150 (180 made, 6 steps around) the strip-mirror "
        "runs folded 30-50 faces before the optimizer's variable Eq. 9 fan centres (they pass "
        "with them; 300 passed with both), and the 'straight' generator returns an "
        "invalid decomposition "
        "on some diagonal lattices (asked 360, 400, 500, 550, 560 or 620 faces, and 600 "
        "with the full-size reference).",
    ),
}


def _measurements() -> dict:
    """The measured metrics of the sample configs (``sample_measurements.json``: its ``about``
    says how they were taken): ``{"coarse": {sample: {config: row}}, "full": ...}``."""
    return json.loads(
        resources.files(__package__).joinpath("sample_measurements.json").read_text("utf-8")
    )


# ----------------------------------------------------------------- TOML
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        if not v:
            return "{}"
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _toml_key(k: str) -> str:
    return k if k.replace("-", "").replace("_", "").isalnum() else json.dumps(k)


def to_toml(data: dict, header: str = "") -> str:
    """Write a two-level dict (scalars, then ``[sections]`` of scalars / inline tables) as TOML."""
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    for k, v in data.items():
        if not isinstance(v, dict):
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    for k, v in data.items():
        if isinstance(v, dict):
            lines += ["", f"[{k}]"] + [f"{_toml_key(a)} = {_toml_value(b)}" for a, b in v.items()]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- writing
def file_names(sample: Sample) -> tuple[dict, dict]:
    """Reference and base file names of a sample, by key."""
    refs = {k: f"reference_{k}.obj" for k in sample.surfaces}
    bases = {k: f"base_{k}.usda" for k in sample.bases}
    return refs, bases


def sample_configs(name: str, *, coarse: bool = False) -> dict[str, dict]:
    """The pipeline configs of sample ``name`` as dicts (config stem -> config)."""
    sample = _get(name)
    refs, bases = file_names(sample)
    out = {}
    for stem, var in sample.variants.items():
        surf_key = var.reference or sample.bases[var.base][0]
        cfg: dict = {
            "name": stem,
            "description": f"{sample.title} -- {stem.replace('_', ' ')}",
            "input": {"reference": refs[surf_key], "base": bases[var.base]},
            "pattern": {"name": var.pattern},
        }
        sym = {}
        if var.symmetry:
            sym["kind"] = var.symmetry
        if var.strips:
            sym["strips"] = var.strips
        if var.symmetry_options:
            sym["options"] = dict(var.symmetry_options)
        if sym:
            cfg["symmetry"] = sym
        weights = dict(var.weights)
        sname, params = sample.surfaces[surf_key]
        if not surfaces.get(sname, **params).closed and var.options.get("boundary") not in (
            "free",
            "fixed",
        ):
            # open surface: without it the pattern slides inwards and shrinks (HP: 10 m -> 5.8 m)
            weights.setdefault("boundary", 1.0)
        its = var.iterations or sample.iterations
        # no deviation band: the figures reproduce the paper's weighted closeness (coarse patterns
        # get planar only some way off the surface, Fig. 20; measured up to 0.70 mean edges)
        cfg["optimize"] = {
            "iterations": its[1 if coarse else 0],
            "weights": weights,
            "max_deviation": "none",
        }
        if var.options:
            cfg["optimize"]["options"] = dict(var.options)
        cfg["output"] = {
            "dir": "out",
            "name": stem,
            "usd": True,
            "png": True,
            "report": True,
            "render": {"color": "planarity", "view": "iso", "size": [800, 600]},
        }
        out[stem] = cfg
    return out


def readme(name: str, *, coarse: bool = False) -> str:
    """The README of sample ``name`` (``coarse``: the step-by-step inputs at the coarse sizes)."""
    sample = _get(name)
    refs, bases = file_names(sample)
    res = sample.resolution[1 if coarse else 0]
    first = next(iter(sample.variants))
    lines = [f"# {sample.title}", "", sample.summary, ""]
    if sample.figure:
        lines += [f"**Paper:** {sample.figure}", ""]
    lines += [
        "## Rebuild",
        "",
        "Full size (the paper-like example):",
        "",
        "```sh",
        f"polypat sample {name} -o {name}",
        f"polypat run {name}/{first}.toml",
        "```",
        "",
        "Coarse (fewer faces and iterations; what CI runs for every config, "
        "`tests/test_samples.py`):",
        "",
        "```sh",
        f"polypat sample {name} -o {name} --coarse",
    ]
    lines += [f"polypat run {name}/{stem}.toml" for stem in sample.variants]
    lines += [
        f"polypat metrics {name}/out/{first}.usda --reference {name}/"
        f"{refs[sample.bases[sample.variants[first].base][0]]} --json",
        "```",
        "",
        "`-o` names the folder (here: this one, when run from `samples/`). The inputs step by "
        f"step (what `polypat sample{' --coarse' if coarse else ''}` does):",
        "",
        "```sh",
    ]
    for key, (sname, params) in sample.surfaces.items():
        ps = "".join(f" --param {k}={v}" for k, v in params.items())
        lines.append(f"polypat surface {sname}{ps} --resolution {res} -o {refs[key]}")
    for key, (skey, kind, faces, cfaces, align) in sample.bases.items():
        sname, params = sample.surfaces[skey]
        ps = "".join(f" --param {k}={v}" for k, v in params.items())
        al = f" --align {align}" if align else ""
        lines.append(
            f"polypat base {sname}{ps} --kind {kind} --faces {cfaces if coarse else faces}{al} "
            f"-o {bases[key]}"
        )
    lines += [
        "```",
        "",
        "## Variants",
        "",
        "| config | base | pattern | symmetry | strips | weights |",
        "|---|---|---|---|---|---|",
    ]
    for stem, v in sample.variants.items():
        sym = (v.symmetry or "-") + "".join(
            f", {k}={_toml_value(x)}" for k, x in v.symmetry_options.items()
        )
        w = ", ".join(f"{k} {x:g}" for k, x in v.weights.items())
        w += "".join(f"; {k} {_toml_value(x)}" for k, x in v.options.items())
        base = bases[v.base] + (f" on {refs[v.reference]}" if v.reference else "")
        lines.append(f"| `{stem}.toml` | {base} | {v.pattern} | {sym} | {v.strips or '-'} | {w} |")
    lines += [
        "",
        "Each run writes `out/<variant>.usda`, a PNG render, a 3D viewer page "
        f"(`out/{first}.view.html`: open it in a browser, no network needed, to turn the result "
        "around and colour it by planarity, deviation, symmetry or tile type) and a JSON report. Planarity "
        "< 1e-2 (max vertex distance to the face's PCA plane / mean edge) is the paper's "
        "tolerance.",
    ]
    measured = _measurements()
    if name in measured["coarse"]:
        lines += [
            "",
            "## Measured (coarse)",
            "",
            "`polypat metrics` on the coarse outputs (lengths in mean edges; time of "
            "`polypat run`, noisy: a 2-core machine shared with other jobs). CI asserts "
            "planarity < 1e-2, no flipped or self-intersecting faces, min edge > 0.1 and "
            "closeness max < 1; 'xfail' rows do not reach that yet and are kept as expected "
            "failures."
            + (
                ""
                if all(v.planar for v in sample.variants.values())
                else " A run the figure shows over-constrained passes when it stays above "
                "1e-2 with the other checks met."
            ),
            "",
        ]
        lines += _measured_table(measured["coarse"][name], sample)
    if name in measured["full"]:
        lines += [
            "",
            "## Measured (full size, one run, not checked by CI)",
            "",
            "The same metrics after `polypat sample` without `--coarse` (more faces and "
            "iterations); 'ok' means the CI checks above would pass.",
            "",
        ]
        lines += _measured_table(measured["full"][name], sample, ci=False)
    if sample.fabrication is not None:
        fab = sample.fabrication
        lines += [
            "",
            "## Fabrication",
            "",
            f"The coarse `{fab.variant}` result checked in real units and turned into panels a "
            "fabricator can cut: flat outlines with IDs, the schedule (`schedule.csv`, "
            "`types.csv`, `panels.json`), nested cutting sheets (`sheet_NNN.dxf` / `.svg`) and "
            "the panels for Rhino and glTF viewers (`panels.3dm`, `panels.glb`; see "
            "docs/guide/panels.md):",
            "",
            "```sh",
            *fabrication_commands(name),
            "```",
            "",
            "`polypat panels` printed (coarse; the list of types shortened):",
            "",
            "```text",
            fab.measured,
            "```",
            "",
            "The first cutting sheet (layer CUT red, IDs to engrave):",
            "",
            f"![cutting sheet 1]({fab.variant}-panels/sheet_001.svg)",
        ]
        if fab.note:
            lines += ["", fab.note]
    if sample.pending:
        lines += ["", "## Notes", "", sample.pending]
    return "\n".join(lines) + "\n"


def fabrication_commands(name: str) -> list[str]:
    """The README's ``polypat check`` and ``polypat panels`` command lines of sample ``name``."""
    sample = _get(name)
    fab = sample.fabrication
    if fab is None:
        return []
    v = sample.variants[fab.variant]
    refs, _ = file_names(sample)
    ref = f"{name}/{refs[v.reference or sample.bases[v.base][0]]}"
    result = f"{name}/out/{fab.variant}.usda"
    return [
        " ".join(["polypat", "check", result, "--reference", ref, *fab.check]),
        " ".join(
            [
                "polypat",
                "panels",
                result,
                "-o",
                f"{name}/{fab.variant}-panels",
                "--reference",
                ref,
                *fab.panels,
            ]
        ),
    ]


def _measured_table(rows: dict, sample: Sample, ci: bool = True) -> list[str]:
    """Markdown rows of measured metrics (config -> row of ``_measurements()``) of ``sample``'s configs; a
    config the figure shows over-constrained (``Variant.planar`` False) passes above 1e-2."""
    out = [
        "| config | planarity max | min edge | closeness max / mean | flipped | self-int. | time |"
        + (" CI |" if ci else " ok |"),
        "|---|---|---|---|---|---|---|---|",
    ]
    for stem, (pl, me, cmax, cmean, fl, si, t) in rows.items():
        planar_ok = pl < 1e-2 if sample.variants[stem].planar else pl > 1e-2
        ok = planar_ok and fl == 0 and si == 0 and me > 0.1 and cmax < 1.0
        verdict = ("pass" if ok else "xfail") if ci else ("yes" if ok else "no")
        out.append(
            f"| `{stem}` | {pl:.1e} | {me:.2f} | {cmax:.2f} / {cmean:.2f} | {fl} | {si} | "
            f"{t:.0f} s | {verdict} |"
        )
    return out


def _get(name: str) -> Sample:
    if name not in SAMPLES:
        raise ConfigError(f"unknown sample {name!r}; samples: {', '.join(SAMPLES)}")
    return SAMPLES[name]


def write_sample(
    name: str, out_dir, *, coarse: bool = False, meshes: bool = True, progress=None
) -> dict:
    """Write sample ``name`` into ``out_dir`` (created if missing).

    Returns a dict of what was written (files, base reports).
    """
    sample = _get(name)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise FormatError("exists and is not a folder", path=out)
    out.mkdir(parents=True, exist_ok=True)
    refs, bases = file_names(sample)
    written: dict = {"sample": name, "dir": str(out), "files": [], "bases": {}}
    say = progress or (lambda msg: None)
    if meshes:
        res = sample.resolution[1 if coarse else 0]
        surf_objs = {}
        for key, (sname, params) in sample.surfaces.items():
            surf = surfaces.get(sname, **params)
            surf_objs[key] = surf
            say(f"reference {sname} ({res})")
            save(out / refs[key], surf.mesh(res).copy(vertex_data={}))
            written["files"].append(refs[key])
        for key, (skey, kind, faces, cfaces, align) in sample.bases.items():
            say(f"base {key}: {kind} on {sample.surfaces[skey][0]}")
            base = basemesh.parametric_base(
                surf_objs[skey], kind, faces=cfaces if coarse else faces, align=align
            )
            save(out / bases[key], base)
            written["files"].append(bases[key])
            written["bases"][key] = base.metadata["base"]
    header = (
        "polypat pipeline config, written by 'polypat sample {}'{}\nrun: polypat run {{}}".format(
            name, " --coarse" if coarse else ""
        )
    )
    for stem, cfg in sample_configs(name, coarse=coarse).items():
        atomic_write_text(out / f"{stem}.toml", to_toml(cfg, header.format(f"{stem}.toml")))
        written["files"].append(f"{stem}.toml")
    atomic_write_text(out / "README.md", readme(name, coarse=coarse))
    written["files"].append("README.md")
    return written


# -------------------------------------------------------------------- CLI
def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sample",
        help=HELP,
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("name", metavar="NAME", nargs="?", help="sample name (see --list)")
    p.add_argument(
        "-o", "--output", metavar="DIR", help="folder to write into (created if missing)"
    )
    p.add_argument("--coarse", action="store_true", help="small and fast variant (CI)")
    p.add_argument(
        "--configs-only", action="store_true", help="write only the configs and README, no meshes"
    )
    p.add_argument("--list", action="store_true", help="list the samples")
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> int:
    if args.list:
        if args.json:
            print_json(
                [
                    {"name": n, "title": s.title, "variants": list(s.variants)}
                    for n, s in SAMPLES.items()
                ]
            )
            return 0
        for n, s in SAMPLES.items():
            print(f"{n:26s} {s.title}")
        return 0
    if not args.name:
        raise ConfigError("give a sample NAME (or --list)")
    if not args.output:
        raise ConfigError("give the output folder with -o DIR")
    info = write_sample(
        args.name,
        args.output,
        coarse=args.coarse,
        meshes=not args.configs_only,
        progress=lambda m: print(f"polypat: {m}", file=sys.stderr),
    )
    if args.json:
        print_json(info)
        return 0
    first = next(iter(SAMPLES[args.name].variants))
    print(
        f"wrote {len(info['files'])} files to {args.output}; run: polypat run {Path(args.output) / (first + '.toml')}"
    )
    return 0
