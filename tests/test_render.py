"""The built-in renderer: determinism, heat-map correctness, a stored reference image."""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from polypat import PolyMesh, lattice, load
from polypat.errors import PolypatError
from polypat.metrics import planarity
from polypat.render import _DARK, _NEUTRAL, _TINT, heat_colors, project, render

DATA = Path(__file__).parent / "data"
REFERENCE_IMAGE = DATA / "render_quad_iso.png"


def bumpy_quads(nx=5, ny=4) -> PolyMesh:
    """A quad lattice on a wavy surface: non-planar quads whose planarity varies per face."""
    return lattice.lift(
        lattice.planar("quad", nx, ny),
        lambda x, y: 0.35 * np.sin(1.3 * x) * np.cos(0.9 * y) + 0.05 * x * y,
    )


def png_bytes(img: Image.Image) -> bytes:
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue()


def test_same_input_same_bytes(tmp_path):
    mesh = bumpy_quads()
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    render(mesh, a, size=(160, 120), title="t")
    render(bumpy_quads(), b, size=(160, 120), title="t")
    assert a.read_bytes() == b.read_bytes()
    assert Image.open(a).size == (160, 120)
    # a different mesh gives a different picture
    moved = mesh.with_vertices(mesh.vertices * [1, 1, 2])
    assert png_bytes(render(moved, None, size=(160, 120), title="t")) != a.read_bytes()


def test_georeferenced_mesh_renders_as_at_the_origin():
    """Embree traces in float32: a mesh at x ~ 5e5, y ~ 5e6 (0.5 m float32 steps) must be
    traced in its own frame, or its panels come out as slivers and holes."""
    mesh = bumpy_quads()
    far = mesh.with_vertices(mesh.vertices + [500000.0, 5000000.0, 120.0])
    kw = dict(size=(160, 120), shading="flat", edges=False, supersample=1, legend=False)
    a = np.asarray(render(mesh, None, **kw)).astype(int)
    b = np.asarray(render(far, None, **kw)).astype(int)
    assert (np.abs(a - b).max(axis=2) > 1).mean() < 0.002


@pytest.mark.parametrize("view", ["top", "iso"])
def test_heat_map_pixel_matches_face_metric(view):
    mesh = bumpy_quads()
    plan = planarity(mesh)
    assert np.ptp(plan) > 1e-3  # the faces really differ
    img = render(mesh, None, size=(240, 180), view=view, shading="flat", edges=False, supersample=1)
    x0, y0, vw, vh = img.info["polypat:viewport"]
    scale = img.info["polypat:scale"]
    assert scale.vmin == 0 and scale.vmax == pytest.approx(max(plan.max(), 1e-2))
    expected = heat_colors(plan, 0.0, max(plan.max(), 1e-2)).astype(int)
    pix = np.asarray(img).astype(int)
    xy = project(mesh, mesh.face_centroids, view=view, viewport=(vw, vh))
    checked = 0
    for f, (x, y) in enumerate(xy):
        c = pix[y0 + int(y), x0 + int(x)]
        # the centroid of a quad on this surface is seen on that quad (no occlusion here)
        assert np.abs(c - expected[f]).max() <= 1, (f, c, expected[f])
        checked += 1
    assert checked == mesh.n_faces
    # and the colours really distinguish faces: the worst face is not the best face's colour
    assert np.abs(expected[plan.argmax()] - expected[plan.argmin()]).max() > 30


def test_lambert_keeps_face_hue():
    """Shaded panel = k * base + t * (white - base): darkened and/or tinted, same hue."""
    mesh = bumpy_quads()
    img = render(mesh, None, size=(240, 180), view="top", edges=False, supersample=1)
    x0, y0, vw, vh = img.info["polypat:viewport"]
    pix = np.asarray(img).astype(float)
    expected = heat_colors(planarity(mesh), 0.0, max(planarity(mesh).max(), 1e-2)).astype(float)
    xy = project(mesh, mesh.face_centroids, view="top", viewport=(vw, vh))
    for f, (x, y) in enumerate(xy):
        c = pix[y0 + int(y), x0 + int(x)]
        A = np.stack([expected[f], 255.0 - expected[f]], axis=1)
        (k, t), *_ = np.linalg.lstsq(A, c, rcond=None)
        assert _DARK - 1e-6 <= k <= 1.0 + 1e-6 and -1e-6 <= t <= _TINT + 1e-6, (f, k, t)
        assert np.abs(A @ [k, t] - c).max() <= 1.5


def cylinder_quads(n_around=16, n_up=4) -> PolyMesh:
    """Half a cylinder of planar quads, open towards the iso camera."""
    th = np.linspace(-0.5 * np.pi, 0.5 * np.pi, n_around + 1)
    z = np.linspace(0.0, 2.0, n_up + 1)
    T, Z = np.meshgrid(th, z, indexing="ij")
    V = np.stack(
        [
            np.cos(T).ravel() * 0.7071 + np.sin(T).ravel() * 0.7071,
            np.sin(T).ravel() * 0.7071 - np.cos(T).ravel() * 0.7071,
            Z.ravel(),
        ],
        axis=1,
    )
    idx = np.arange(V.shape[0]).reshape(n_around + 1, n_up + 1)
    F = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], axis=-1).reshape(-1, 4)
    return PolyMesh(V, F)


def test_planar_result_shows_its_form():
    """All panels planar = all the darkest heat-map colour; the shading must still tell the
    panels facing the light from those turned away, without going black."""
    mesh = cylinder_quads()
    assert planarity(mesh).max() < 1e-9
    img = render(mesh, None, size=(320, 240), view="iso", edges=False, supersample=1)
    x0, y0, vw, vh = img.info["polypat:viewport"]
    pix = np.asarray(img).astype(float)
    xy = project(mesh, mesh.face_centroids, view="iso", viewport=(vw, vh))
    seen = (mesh.face_normals @ np.array([1.0, -1.0, 0.9])) > 0.2  # facing the camera
    lum = np.array([pix[y0 + int(y), x0 + int(x)] @ [0.299, 0.587, 0.114] for x, y in xy[seen]])
    # the base colour (68, 1, 84) has luminance 30: a multiply-only shade spans about 12 .. 30
    assert lum.min() > 20
    assert lum.max() - lum.min() > 30


def test_edges_are_drawn_between_panels():
    mesh = lattice.planar("quad", 3, 3)
    plain = np.asarray(render(mesh, None, color="none", view="top", size=(200, 200), edges=False))
    lined = np.asarray(render(mesh, None, color="none", view="top", size=(200, 200)))
    dark = (lined.sum(axis=2) < 300) & (plain.sum(axis=2) >= 300)
    # 4 + 4 grid lines of a 3x3 quad grid, each ~ 1 pixel wide and ~ the viewport wide
    assert dark.sum() > 8 * 100
    assert dark.sum() < 8 * 200 * 3


def test_categorical_colours_and_legend():
    base = lattice.planar("hex", 3, 2)
    kinds = np.array(["face-hexagon", "vertex-triangle"] * 3)
    mesh = base.copy(face_data={"polypat:tile_type": kinds})
    img = render(
        mesh,
        None,
        color="tile-type",
        view="top",
        size=(300, 200),
        shading="flat",
        edges=False,
        supersample=1,
    )
    scale = img.info["polypat:scale"]
    assert [c[0] for c in scale.categories] == ["face-hexagon", "vertex-triangle"]
    assert scale.merit == "2 tile types"
    x0, y0, vw, vh = img.info["polypat:viewport"]
    xy = project(mesh, mesh.face_centroids, view="top", viewport=(vw, vh))
    pix = np.asarray(img)
    colours = {tuple(pix[y0 + int(y), x0 + int(x)]) for x, y in xy}
    assert colours == {scale.categories[0][1], scale.categories[1][1]}
    # untagged meshes: tile type falls back to the face degree
    from polypat import generate

    untagged = generate(base, "3.4.6.4").copy(face_data={})
    scale = render(untagged, None, color="tile-type", size=(200, 150)).info["polypat:scale"]
    assert [c[0] for c in scale.categories] == ["triangle", "quad", "hexagon"]
    assert scale.label == "tile type (face degree)"
    # strips with -1 (no strip) -> grey, others coloured
    strips = np.array([0, 0, 1, 1, -1, 2])
    img = render(
        base.copy(face_data={"polypat:strip": strips}), None, color="strips", size=(200, 150)
    )
    assert img.info["polypat:scale"].merit == "3 strips"


def test_values_and_closeness_and_errors(tmp_path):
    mesh = bumpy_quads(3, 3)
    img = render(mesh, None, values=np.arange(mesh.n_faces, dtype=float), size=(120, 90))
    assert img.info["polypat:scale"].vmax == mesh.n_faces - 1
    flat = lattice.planar("tri", 8, 8)
    img = render(mesh, None, color="closeness", reference=flat, size=(120, 90))
    assert img.info["polypat:scale"].label == "closeness"
    with pytest.raises(PolypatError, match="closeness"):
        render(mesh, None, color="closeness")
    with pytest.raises(PolypatError, match="choose one of"):
        render(mesh, None, color="rainbow")
    with pytest.raises(PolypatError, match="iso, top, front, side"):
        render(mesh, None, view="below")
    with pytest.raises(PolypatError, match="folder"):
        render(mesh, tmp_path / "missing" / "x.png")


def test_matches_stored_reference_image():
    """Image regression: the same scene as the stored PNG, within a small tolerance
    (font rasterization and float rounding may differ a little between platforms).
    Regenerate with POLYPAT_UPDATE_IMAGES=1 after an intended change and look at it."""
    img = render(bumpy_quads(), None, size=(160, 120), title="quads")
    if os.environ.get("POLYPAT_UPDATE_IMAGES") == "1":
        img.save(REFERENCE_IMAGE)
    ref = np.asarray(Image.open(REFERENCE_IMAGE).convert("RGB")).astype(int)
    got = np.asarray(img).astype(int)
    assert got.shape == ref.shape
    diff = np.abs(got - ref).max(axis=2)
    # the mesh itself must match closely; the text (font rasterization varies between
    # Pillow / FreeType versions) only roughly
    x0, y0, vw, vh = img.info["polypat:viewport"]
    view = np.zeros(diff.shape, dtype=bool)
    view[y0 : y0 + vh, x0 : x0 + vw] = True
    assert diff[view].mean() < 1.0
    assert (diff[view] > 24).mean() < 0.005
    assert diff[~view].mean() < 12.0
    # the tolerance is meaningful: a different view fails it
    other = np.asarray(
        render(bumpy_quads(), None, size=(160, 120), title="quads", view="top")
    ).astype(int)
    assert np.abs(other - ref).max(axis=2).mean() > 4.0


def test_symmetry_colouring_greys_untagged_faces():
    base = lattice.planar("hex", 3, 2)
    kinds = np.array(["face", "", "face", "", "vertex", ""])
    img = render(
        base.copy(face_data={"polypat:symmetry": kinds}),
        None,
        color="symmetry",
        view="top",
        size=(300, 200),
        shading="flat",
        edges=False,
        supersample=1,
    )
    scale = img.info["polypat:scale"]
    assert [c[0] for c in scale.categories] == ["face", "vertex"]
    x0, y0, vw, vh = img.info["polypat:viewport"]
    xy = project(base, base.face_centroids, view="top", viewport=(vw, vh))
    pix = np.asarray(img)
    grey = tuple(int(v) for v in _NEUTRAL)
    for k, (x, y) in zip(kinds, xy):
        c = tuple(int(v) for v in pix[y0 + int(y), x0 + int(x)])
        assert c == (grey if k == "" else dict(scale.categories)[k])


def test_cli_render(tmp_path, capsys):
    from polypat.cli import main
    from polypat.io import save

    mesh_file = tmp_path / "m.obj"
    save(mesh_file, bumpy_quads(3, 2))
    out = tmp_path / "m.png"
    assert (
        main(
            [
                "render",
                str(mesh_file),
                "-o",
                str(out),
                "--size",
                "200x150",
                "--view",
                "top",
                "--json",
            ]
        )
        == 0
    )
    info = json.loads(capsys.readouterr().out)
    assert Image.open(out).size == (200, 150)
    assert info["merit"].startswith("max planarity ")
    # same bytes as the Python API with the same arguments
    assert out.read_bytes() == png_bytes(
        render(load(mesh_file), None, size=(200, 150), view="top", title="m.obj")
    )
    assert main(["render", str(mesh_file), "-o", str(out), "--color", "closeness"]) == 2
    assert "--color closeness needs --reference" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:  # argparse usage error
        main(["render", str(mesh_file), "-o", str(out), "--size", "big"])
    assert exc.value.code == 2
    assert "expected WIDTHxHEIGHT like 800x600, got 'big'" in capsys.readouterr().err


def test_legend_and_header_fit_the_image():
    """Long category names and a long title at thumbnail size: nothing runs off the right
    edge (texts shrink, then get cut), and the header stays above the mesh viewport."""
    base = lattice.planar("hex", 3, 2)
    kinds = np.array(["face-hexagon", "vertex-triangle", "a-very-long-tile-type-name"] * 2)
    mesh = base.copy(face_data={"polypat:tile_type": kinds})
    for size in ((240, 180), (160, 120), (800, 600)):
        img = render(
            mesh,
            None,
            color="tile-type",
            view="top",
            size=size,
            title="a long title that does not fit into a thumbnail header " * 2,
        )
        pix = np.asarray(img).astype(int)
        W, H = size
        bg = np.abs(pix - 250).max(axis=2) <= 2
        margin = max(2, round(H / 32) // 3)
        assert bg[:, W - margin :].all(), size  # right margin untouched
        x0, y0, vw, vh = img.info["polypat:viewport"]
        assert y0 > 0 and not bg[:y0].all()  # a header band with text in it
        legend = ~bg[y0:, x0 + vw :]
        assert legend.sum() > 50  # swatches and names are there
        # the mesh fills its viewport sensibly (the legend does not eat the picture)
        assert vw >= 0.6 * W


def test_non_convex_panel_is_drawn_inside_its_outline():
    """A star-shaped decagon seen from the top covers its own area, not its fan's."""
    ang = np.pi / 2 + np.arange(10) * np.pi / 5
    r = np.where(np.arange(10) % 2 == 0, 1.0, 0.4)
    p = np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)
    # the first corner is a tip: its fan covers the gaps between the other tips
    mesh = PolyMesh(np.c_[p, np.zeros(10)], [list(range(10))])
    img = render(
        mesh,
        None,
        color="none",
        view="top",
        size=(400, 400),
        shading="flat",
        edges=False,
        supersample=1,
        legend=False,
    )
    x0, y0, vw, vh = img.info["polypat:viewport"]
    grey = np.all(np.asarray(img)[y0 : y0 + vh, x0 : x0 + vw] == _NEUTRAL, axis=2)
    q = np.roll(p, -1, axis=0)
    area = 0.5 * abs(np.sum(p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]))
    px_area = project(mesh, [[0, 0, 0], [1, 0, 0]], view="top", viewport=(vw, vh))
    px_per_unit = px_area[1, 0] - px_area[0, 0]
    assert grey.sum() == pytest.approx(area * px_per_unit**2, rel=0.02)
    # the fan of the same polygon covers clearly more
    fan, _ = mesh.triangulate()
    A = p[fan]
    fan_area = (
        0.5
        * np.abs(
            (A[:, 1, 0] - A[:, 0, 0]) * (A[:, 2, 1] - A[:, 0, 1])
            - (A[:, 1, 1] - A[:, 0, 1]) * (A[:, 2, 0] - A[:, 0, 0])
        ).sum()
    )
    assert fan_area > 1.2 * area


def test_a_y_up_mesh_renders_upright_with_up_y():
    # OBJ, PLY, OFF and STL carry no up axis: a Y-up model rendered as Z-up lies on its side
    mesh = bumpy_quads()
    X = mesh.vertices
    y_up = mesh.with_vertices(np.c_[X[:, 0], X[:, 2], -X[:, 1]])  # the same model, Y up
    kw = dict(size=(160, 120), title="t")
    upright = png_bytes(render(mesh, None, **kw))
    assert png_bytes(render(y_up, None, up="y", **kw)) == upright
    assert png_bytes(render(y_up, None, **kw)) != upright
    P = project(y_up, y_up.vertices[:3], viewport=(160, 100), up="y")
    np.testing.assert_allclose(P, project(mesh, X[:3], viewport=(160, 100)))
    with pytest.raises(PolypatError, match="unknown up axis 'x'"):
        render(mesh, None, up="x", **kw)
