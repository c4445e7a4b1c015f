"""Behaviours that had no test: Ctrl-C exits 130, PNG bytes across processes, Dask with worker
processes (``--scheduler local:N``), and the solver's ``reuse_factorization`` option."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import polypat
from _surfaces import lifted
from polypat import lattice
from polypat.io import save


def _cli(*args, **kw):
    return subprocess.Popen(
        [sys.executable, "-m", "polypat", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


@pytest.fixture(scope="module")
def saddle(tmp_path_factory):
    d = tmp_path_factory.mktemp("saddle")
    mesh, (V, F) = lifted(lattice.planar("hex", 24, 24), "negative", grid=60)
    rng = np.random.default_rng(0)
    save(
        d / "pattern.usda",
        mesh.with_vertices(mesh.vertices + rng.normal(0, 0.08, mesh.vertices.shape)),
    )
    save(d / "reference.obj", polypat.PolyMesh(V, F))
    return d


def test_ctrl_c_exits_130_and_leaves_no_output(saddle, tmp_path):
    out = tmp_path / "planar.usda"
    proc = _cli(
        "optimize",
        saddle / "pattern.usda",
        "--reference",
        saddle / "reference.obj",
        "-o",
        out,
        "--iterations",
        100000,
        "--tolerance",
        1e-30,
    )
    try:
        # wait until it is iterating (its progress line on stderr), then Ctrl-C
        deadline = time.monotonic() + 60
        first = ""
        while time.monotonic() < deadline and not first:
            first = proc.stderr.readline()
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, (proc.returncode, first, err[-2000:])
    assert "Traceback" not in err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no temporary left behind


def test_render_gives_the_same_png_bytes_in_separate_processes(saddle, tmp_path):
    outs = [tmp_path / f"{k}.png" for k in range(2)]
    procs = [
        _cli(
            "render",
            saddle / "pattern.usda",
            "--reference",
            saddle / "reference.obj",
            "-o",
            o,
            "--color",
            "planarity",
        )
        for o in outs
    ]
    for p in procs:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    a, b = (o.read_bytes() for o in outs)
    assert a[:8] == b"\x89PNG\r\n\x1a\n" and len(a) > 1000
    assert a == b


def test_reuse_factorization_solves_with_pcg_and_reaches_the_same_result():
    mesh, ref = lifted(lattice.planar("hex", 6, 6), "negative", grid=40)
    rng = np.random.default_rng(0)
    mesh = mesh.with_vertices(mesh.vertices + rng.normal(0, 0.05, mesh.vertices.shape))
    plain = polypat.optimize(mesh, ref)
    reused = polypat.optimize(
        mesh, ref, solver_options={"reuse_factorization": 3, "reuse_min_unknowns": 0}
    )
    sp, sr = plain.to_dict()["solver"], reused.to_dict()["solver"]
    assert sp["pcg_solves"] == 0
    assert sr["pcg_solves"] >= 1 and sr["pcg_iterations"] >= sr["pcg_solves"]
    assert sr["factorizations"] < sp["factorizations"]
    # the same outcome (this small free patch shrinks: with the deviation band neither is converged)
    assert plain.converged == reused.converged and plain.metrics.planarity.max() < 1e-3
    assert reused.metrics.planarity.max() < 1e-3
    assert np.abs(reused.mesh.vertices - plain.mesh.vertices).max() < 1e-3 * mesh.mean_edge_length


def test_dask_local_worker_processes_equal_serial(tmp_path):
    pytest.importorskip("dask.distributed")
    from test_batch import SWEEP, height  # the batch tests' sweep: 6 jobs

    from polypat.batching import batch

    d = tmp_path / "in"
    d.mkdir()
    save(d / "base.usda", lattice.lift(lattice.planar("hex", 3, 2), height))
    save(d / "reference.obj", lattice.lift(lattice.planar("tri", 12, 10, edge_length=0.7), height))
    (d / "sweep.toml").write_text(SWEEP)
    serial = batch(d / "sweep.toml", tmp_path / "serial", progress=False)
    res = batch(d / "sweep.toml", tmp_path / "dask", scheduler="local:2", progress=False)
    assert res.count("ok") == 6, [r.error for r in res.results]
    assert [r.id for r in res.results] == [r.id for r in serial.results]
    assert {r.id: r.metrics for r in res.results} == {r.id: r.metrics for r in serial.results}
    for r in res.results:
        a = polypat.load(tmp_path / "dask" / r.id / r.outputs["usd"]).vertices
        b = polypat.load(tmp_path / "serial" / r.id / r.outputs["usd"]).vertices
        np.testing.assert_array_equal(a, b)


def _kill_sweep() -> str:
    """The batch tests' sweep with 4 jobs that each run 12 iterations (a second or more, not milliseconds)."""
    from test_batch import SWEEP

    out = SWEEP.replace(
        "iterations = 3\n",
        "iterations = 12\noptions = { tolerance = 1e-30, step_tolerance = 1e-30 }\n",
    ).replace('pattern = ["3.6.3.6", "3.4.6.4", "4.6.12"]', 'pattern = ["3.6.3.6", "3.4.6.4"]')
    assert out.count("iterations = 12") == 1 and '"4.6.12"]' not in out
    return out


def _dask_workers() -> list:
    """The worker processes of a ``local:N`` cluster this test process started (spawned children,
    titled ``dask worker [ADDRESS]``)."""
    import psutil

    out = []
    for p in psutil.Process().children(recursive=True):
        try:
            cmd = " ".join(p.cmdline())
            if cmd.startswith("dask worker") or "spawn_main" in cmd:  # retitled once it runs
                out.append(p)
        except psutil.Error:
            pass
    return out


@pytest.mark.slow
def test_dask_local_worker_killed_mid_run_the_batch_still_finishes(tmp_path):
    """A worker process of ``--scheduler local:2`` killed (SIGKILL) while it runs a job: the batch
    returns a result for every job, the others finish ok, and the killed job is either retried on
    another worker (ok) or reported failed with the worker's death in its error."""
    pytest.importorskip("dask.distributed")
    psutil = pytest.importorskip("psutil")
    import threading

    from test_batch import height

    from polypat.batching import JOB_FILE, batch

    d = tmp_path / "in"
    d.mkdir()
    save(d / "base.usda", lattice.lift(lattice.planar("hex", 4, 3), height))
    save(d / "reference.obj", lattice.lift(lattice.planar("tri", 12, 10, edge_length=0.7), height))
    (d / "sweep.toml").write_text(_kill_sweep())
    out = tmp_path / "out"
    box: dict = {}

    def run():
        try:
            box["res"] = batch(d / "sweep.toml", out, scheduler="local:2", progress=False)
        except BaseException as exc:  # noqa: BLE001 - reported below
            box["exc"] = exc

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    killed = None
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and killed is None and worker.is_alive():
        # a job is running once its folder exists without its job.json
        running = (
            [p for p in out.glob("*/") if p.is_dir() and not (p / JOB_FILE).exists()]
            if out.is_dir()
            else []
        )
        workers = _dask_workers()
        if running and len(workers) >= 2:  # 4 jobs on 2 workers: both are busy now
            time.sleep(0.3)
            try:
                workers[0].kill()
                killed = workers[0].pid
            except psutil.Error:
                pass
        time.sleep(0.1)
    worker.join(timeout=300)
    assert not worker.is_alive(), "the batch hung after a worker was killed"
    assert killed is not None, "no worker process was seen running a job"
    assert not psutil.pid_exists(killed) or psutil.Process(killed).status() == psutil.STATUS_ZOMBIE
    assert "exc" not in box, repr(box.get("exc"))
    res = box["res"]
    assert len(res.results) == 4 and len({r.id for r in res.results}) == 4
    failed = [r for r in res.results if r.status != "ok"]
    assert len(failed) <= 1, [(r.id, r.status, r.error) for r in res.results]
    for r in failed:
        assert r.status == "failed" and "worker" in (r.error or "").lower(), r.error
    for r in res.results:
        if r.status == "ok":
            assert (out / r.id / r.outputs["usd"]).is_file()
