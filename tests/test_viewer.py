"""The HTML viewer in a real headless Chromium (Debian's package; .ci/run installs it).

Checked through the page itself (its ``window.polypat`` state, real mouse clicks, pixels read from
the WebGL canvas), not by screenshot diffs; a screenshot of each page is kept in
``out/test-artifacts/`` for a person to look at. The live viewer (``--watch``) is followed during a
real optimization in a subprocess.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import polypat
from _surfaces import expand, lifted
from polypat import lattice
from polypat.io import save

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "out" / "test-artifacts"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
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


def _need_browser():
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("headless Chromium is missing (.ci/run installs Debian's chromium package)")
        pytest.skip("needs Debian's chromium package (apt-get install chromium)")
    return pytest.importorskip("playwright.sync_api")


@pytest.fixture(scope="module")
def browser():
    pw_api = _need_browser()
    with pw_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


class Page:
    """A page with its console errors collected."""

    def __init__(self, browser, url, size=(1100, 700)):
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.page = browser.new_page(viewport={"width": size[0], "height": size[1]})
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(url)

    def ready(self, timeout=60):
        self.page.wait_for_function(
            "window.polypat && window.polypat.ready", timeout=timeout * 1000
        )
        return self

    def js(self, expr):
        return self.page.evaluate(expr)

    def shot(self, name):
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        self.page.screenshot(path=str(ARTIFACTS / f"{name}.png"))


def _cli(*args, check=True):
    proc = subprocess.run(
        [sys.executable, "-m", "polypat", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """A (3,4,6,4)-like pattern (hexagons, squares, triangles) on a saddle, with panel ids, in mm."""
    d = tmp_path_factory.mktemp("view")
    mesh, (V, F) = lifted(expand(lattice.planar("hex", 5, 4)), "negative", grid=40)
    mesh = mesh.with_vertices(mesh.vertices * 1000.0)
    ids = np.array([f"P-{i:03d}" for i in range(mesh.n_faces)])
    mesh.face_data["polypat:panel_id"] = ids
    mesh.face_data["polypat:panel_type"] = np.arange(mesh.n_faces) % 5
    mesh.metadata["meters_per_unit"] = 0.001
    save(d / "result.usda", mesh)
    save(d / "reference.obj", polypat.PolyMesh(V * 1000.0, F))
    return d, mesh


def test_view_page_shows_every_panel_picks_ids_and_switches_colours(browser, result, tmp_path):
    d, mesh = result
    out = tmp_path / "result.html"
    line = _cli(
        "view", d / "result.usda", "--reference", d / "reference.obj", "-o", out, "--json"
    ).stdout
    info = json.loads(line)
    assert info["panels"] == mesh.n_faces and set(info["modes"]) >= {
        "planarity",
        "deviation",
        "tile-type",
        "panel-type",
        "symmetry",
    }
    html = out.read_text()
    assert not re.search(
        r"<script[^>]+src=|https?://(?!www\.w3\.org)", html
    )  # nothing from the network
    pg = Page(browser, out.as_uri()).ready()
    stats = pg.js("window.polypat.stats")
    assert stats["panels"] == mesh.n_faces
    assert stats["triangles"] == int(np.sum(mesh.face_counts - 2))
    # pick the centre of known panels with a real click: the info box names them
    for f in (0, mesh.n_faces // 2, mesh.n_faces - 1):
        x, y = pg.js(f"window.polypat.screenOf({f})")
        assert pg.js(f"window.polypat.pickAt({x}, {y})") == f
        pg.page.mouse.click(x, y)
        assert pg.page.get_attribute("#info", "data-panel") == f"P-{f:03d}"
        text = pg.page.inner_text("#info")
        assert f"P-{f:03d}" in text and "mm" in text and "deviation" in text
    # the colour at a panel's centre follows the mode; tile types: the palette's colours
    x, y = pg.js("window.polypat.screenOf(0)")
    drawn = {}
    for mode in ("planarity", "tile-type", "panel-type"):
        pg.js(f"window.polypat.setMode('{mode}')")
        assert pg.js("window.polypat.mode") == mode
        drawn[mode] = tuple(pg.js(f"window.polypat.pixelAt({x}, {y})"))
        assert pg.js("document.querySelector('#modes button.on').dataset.mode") == mode
    assert len(set(drawn.values())) == 3, drawn
    legend = pg.page.inner_text("#legend")
    assert "panel type" in legend and "type 4" in legend
    # the reference toggles and edges toggle without errors; fit frames the pattern again
    pg.page.click("#ghost")
    pg.page.click("#edges")
    pg.page.click("#fit")
    pg.shot("viewer-result")
    assert pg.errors == []
    # the page asked for nothing but itself (and data: URLs it made)
    assert [u for u in pg.requests if not u.startswith(("file:", "data:", "blob:"))] == []
    assert any(u == out.as_uri() for u in pg.requests)


def test_view_of_a_large_result_loads_and_turns(browser, tmp_path):
    """A 20,000-panel hex result: all drawn; load time and frame rate printed (measured, not asserted:
    benchmarks/bench_viewer.py keeps the figures)."""
    mesh, _ = lifted(lattice.planar("hex", 160, 125), "mixed", grid=20)
    assert mesh.n_faces == 20_000
    out = tmp_path / "large.html"
    polypat.view(mesh, out)
    t0 = time.perf_counter()
    pg = Page(browser, out.as_uri()).ready(timeout=120)
    wall = time.perf_counter() - t0
    stats = pg.js("window.polypat.stats")
    fps = pg.js("window.polypat.measureFps(1500)")
    print(
        f"\nviewer, 20,000 hexagons: page ready {wall:.2f} s (script {stats['loadMs'] / 1000:.2f} s), "
        f"{fps:.1f} frames/s turning, software renderer {stats['software']}"
    )
    assert stats["panels"] == 20_000 and fps > 0
    pg.shot("viewer-20k")
    assert pg.errors == []


@pytest.mark.parametrize("case", ["no-faces", "too-many", "not-html", "no-reference-for-deviation"])
def test_view_bad_input_is_a_one_line_error(result, tmp_path, case):
    d, mesh = result
    out = tmp_path / "v.html"
    if case == "no-faces":
        from pxr import Usd

        empty = tmp_path / "empty.usda"
        Usd.Stage.CreateNew(str(empty)).Save()
        args = ["view", empty, "-o", out]
    elif case == "too-many":
        args = ["view", d / "result.usda", "-o", out, "--max-faces", 10]
    elif case == "not-html":
        args = ["view", d / "result.usda", "-o", tmp_path / "v.png"]
    else:
        args = ["view", d / "result.usda", "-o", out, "--color", "deviation"]
    proc = _cli(*args, check=False)
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip()
    assert (
        err.startswith("polypat: error: ") and len(err.splitlines()) == 1 and "Traceback" not in err
    )
    assert not out.exists() and not list(tmp_path.glob(".v.html*"))


# ----------------------------------------------------------------------------- --watch


@pytest.fixture(scope="module")
def slow_run(tmp_path_factory):
    """A pattern that takes some 40 iterations to settle (each well over a frame)."""
    d = tmp_path_factory.mktemp("watch")
    mesh, (V, F) = lifted(lattice.planar("hex", 24, 24), "negative", grid=60)
    rng = np.random.default_rng(0)
    save(
        d / "pattern.usda",
        mesh.with_vertices(mesh.vertices + rng.normal(0, 0.08, mesh.vertices.shape)),
    )
    save(d / "reference.obj", polypat.PolyMesh(V, F))
    return d


def _start_watch(d, out, *extra):
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "polypat",
            "optimize",
            str(d / "pattern.usda"),
            "--reference",
            str(d / "reference.obj"),
            "-o",
            str(out),
            "--watch",
            *map(str, extra),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        m = re.search(r"watch the optimization at (http://127\.0\.0\.1:(\d+)/)", line)
        if m:
            return proc, m.group(1), int(m.group(2))
        if not line and proc.poll() is not None:
            break
    proc.kill()
    pytest.fail(f"no watch URL printed: {proc.stderr.read()[-2000:]}")


def _port_free(port):
    """Nobody listens on the port any more and a new server can take it (connections of the old one
    may linger in TIME_WAIT, which SO_REUSEADDR servers do not mind)."""
    with socket.socket() as c:
        c.settimeout(2)
        try:
            c.connect(("127.0.0.1", port))
            return False
        except ConnectionRefusedError:
            pass
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
            return True
        except OSError:
            return False


def test_watch_streams_iterates_then_the_result_and_releases_the_port(browser, slow_run, tmp_path):
    out = tmp_path / "planar.usda"
    proc, url, port = _start_watch(slow_run, out, "--watch-wait", 60, "--iterations", 60)
    try:
        pg = Page(browser, url).ready()
        pg.page.wait_for_function("window.polypat.finished", timeout=240_000)
        its = pg.js("window.polypat.iterates")
        proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 0
    assert len([i for i in its if not i["final"]]) >= 3 and its[-1]["final"], its
    steps = [i["iteration"] for i in its if not i["final"]]
    assert steps == sorted(steps)
    assert "finished" in pg.page.inner_text("#status")
    # the page keeps the result after the server is gone: picking still works
    x, y = pg.js("window.polypat.screenOf(3)")
    assert pg.js(f"window.polypat.pickAt({x}, {y})") == 3
    pg.shot("viewer-watch")
    assert pg.errors == []
    assert _port_free(port)


def test_watch_ctrl_c_exits_130_and_releases_the_port(slow_run, tmp_path):
    out = tmp_path / "planar.usda"
    proc, url, port = _start_watch(slow_run, out, "--iterations", 100000, "--tolerance", 1e-30)
    try:
        import urllib.request

        assert b"polypat viewer" in urllib.request.urlopen(url, timeout=10).read()
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130
    assert _port_free(port)
    assert not out.exists()


def test_watch_on_a_busy_port_is_a_one_line_error(slow_run, tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        proc = _cli(
            "optimize",
            slow_run / "pattern.usda",
            "--reference",
            slow_run / "reference.obj",
            "-o",
            tmp_path / "o.usda",
            "--watch",
            "--watch-port",
            port,
            check=False,
        )
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert (
        err[-1].startswith("polypat: error: ")
        and "port is in use" in err[-1]
        and "Traceback" not in proc.stderr
    )


def test_batch_page_rows_open_each_jobs_viewer(browser, tmp_path):
    """Each job of a batch writes its viewer page; the summary's rows link it; the page shows that
    job's mesh."""
    from polypat.batching import batch

    height = lambda x, y: 0.04 * (x**2 - y**2)  # noqa: E731
    save(tmp_path / "base.usda", lattice.lift(lattice.planar("hex", 3, 2), height))
    save(
        tmp_path / "reference.obj",
        lattice.lift(lattice.planar("tri", 12, 10, edge_length=0.7), height),
    )
    (tmp_path / "sweep.toml").write_text(
        '[input]\nbase = "base.usda"\nreference = "reference.obj"\n[pattern]\nname = "3.6.3.6"\n'
        "[optimize]\niterations = 2\n[output]\nusd = true\npng = true\nreport = true\n"
        '[sweep]\npattern = ["3.6.3.6", "4.6.12"]\n'
    )
    res = batch(tmp_path / "sweep.toml", tmp_path / "out", progress=False)
    assert res.count("ok") == 2
    index = (tmp_path / "out" / "index.html").read_text()
    links = re.findall(r'<a class="viewer" href="([^"]+)">open in 3D</a>', index)
    assert len(links) == 2
    for r, link in zip(res.results, links):
        page_file = tmp_path / "out" / link
        assert page_file.is_file() and link.startswith(f"{r.id}/")
        mesh = polypat.load(tmp_path / "out" / r.id / r.outputs["usd"])
        pg = Page(browser, page_file.as_uri()).ready()
        assert pg.js("window.polypat.stats.panels") == mesh.n_faces
        assert "deviation" in pg.js("window.polypat.modes")  # the job's reference came along
        assert pg.errors == []
    assert all(r.outputs["view"].endswith(".view.html") for r in res.results)


def test_panel_corner_angles_and_shortest_edge_known_answers():
    """Regular hexagons: 120 degrees, unit edges; an L-shaped hexagon: 90 and one reflex 270, in
    either orientation."""
    from polypat.viewer import _edges_and_corners

    short, lo, hi = _edges_and_corners(lattice.planar("hex", 3, 2))
    np.testing.assert_allclose(short, 1.0)
    np.testing.assert_allclose(lo, 120.0)
    np.testing.assert_allclose(hi, 120.0)
    V = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [1, 2, 0], [0, 2, 0]], float)
    for face in ([0, 1, 2, 3, 4, 5], [5, 4, 3, 2, 1, 0]):
        short, lo, hi = _edges_and_corners(polypat.PolyMesh(V, [face]))
        np.testing.assert_allclose([short[0], lo[0], hi[0]], [1.0, 90.0, 270.0])
