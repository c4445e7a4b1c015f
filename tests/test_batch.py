"""Batches: sweeps, summaries with thumbnails, resume after interruption, processes and Dask."""

from __future__ import annotations

import csv
import json
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from polypat import lattice
from polypat.batching import JOB_FILE, THUMBNAIL_SIZE, batch, expand
from polypat.errors import ConfigError
from polypat.io import save

# 3 patterns x 2 symmetry kinds = 6 jobs, generated from one hex base on a saddle surface
SWEEP = """
[input]
base = "base.usda"
reference = "reference.obj"

[pattern]
name = "3.6.3.6"

[optimize]
iterations = 3
weights = { closeness = 0.5 }

[output]
usd = true
png = false
report = true

[sweep]
pattern = ["3.6.3.6", "3.4.6.4", "4.6.12"]
symmetry = ["none", "face"]
"""


def height(x, y):
    return 0.04 * (x**2 - y**2)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    save(d / "base.usda", lattice.lift(lattice.planar("hex", 3, 2), height))
    save(d / "reference.obj", lattice.lift(lattice.planar("tri", 12, 10, edge_length=0.7), height))
    (d / "sweep.toml").write_text(textwrap.dedent(SWEEP))
    return d


@pytest.fixture(scope="module")
def serial(inputs, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    return batch(inputs / "sweep.toml", out, progress=False)


def metrics_by_id(res):
    return {r.id: r.metrics for r in res.results}


def test_sweep_gives_six_results_with_summary_and_thumbnails(serial):
    res = serial
    assert len(res.results) == 6 and res.count("ok") == 6, [r.error for r in res.results]
    assert len({r.id for r in res.results}) == 6
    assert {(r.params["pattern"], r.params["symmetry"]) for r in res.results} == {
        (p, s) for p in ("3.6.3.6", "3.4.6.4", "4.6.12") for s in ("none", "face")
    }
    rows = list(csv.DictReader(open(res.summary["csv"])))
    assert [r["job"] for r in rows] == [r.id for r in res.results]
    html = res.summary["html"].read_text()
    summary = json.loads(res.summary["json"].read_text())
    # 3 iterations converge none of them: counted as such, not as ok (their status stays "ok")
    assert summary["counts"] == {
        "ok": 0,
        "not converged": 6,
        "skipped": 0,
        "failed": 0,
        "not run": 0,
    }
    assert summary["not_converged"] == 6
    assert [r.status for r in res.results] == ["ok"] * 6 and [r["converged"] for r in rows] == [
        "False"
    ] * 6
    degrees = set()
    for r, row in zip(res.results, rows):
        job_dir = res.out_dir / r.id
        report = json.loads((job_dir / r.outputs["report"]).read_text())
        # the summary's numbers are the job's own metrics
        assert float(row["planarity_max"]) == pytest.approx(
            report["metrics"]["planarity_max"], rel=1e-12
        )
        assert float(row["closeness_max"]) == pytest.approx(
            report["metrics"]["closeness_max"], rel=1e-12
        )
        assert report["config"]["symmetry"]["kind"] == r.params["symmetry"]
        assert report["config"]["pattern"]["name"] == r.params["pattern"] == row["pattern"]
        assert report["mesh"]["pattern"] == r.params["pattern"]
        degrees.add(json.dumps(report["mesh"]["degrees"], sort_keys=True))
        if r.params["symmetry"] == "face":
            assert report["symmetry"]["centers"] > 0
        thumb = job_dir / r.outputs["thumbnail"]
        assert Image.open(thumb).size == THUMBNAIL_SIZE
        assert f'src="{r.id}/thumbnail.png"' in html
    # the optimizer did something, and the parameters matter
    assert max(r.metrics["planarity_max"] for r in res.results) < 0.05
    assert len(degrees) == 3  # three different patterns were made
    for p in ("3.4.6.4", "4.6.12"):
        sym = {
            r.params["symmetry"]: r.metrics["symmetry_max"]
            for r in res.results
            if r.params["pattern"] == p
        }
        assert sym["none"] != sym["face"]


def test_summary_headers_appear_once(serial):
    """A swept pattern is the "pattern" column: the page and the CSV show no second one."""
    import re

    html = serial.summary["html"].read_text()
    heads = re.findall(r"<th>(.*?)</th>", html)
    assert heads.count("pattern") == 1 and "symmetry" in heads
    assert len(heads) == len(set(heads)), heads
    header = next(csv.reader(open(serial.summary["csv"])))
    assert (
        len(header) == len(set(header))
        and "param:pattern" not in header
        and "param:symmetry" in header
    )


def test_weight_and_iteration_sweeps_expand_to_a_grid(inputs, tmp_path):
    cfg = tmp_path / "grid.toml"
    cfg.write_text(
        textwrap.dedent(SWEEP)
        .split("[sweep]")[0]
        .replace("base.usda", str(inputs / "base.usda"))
        .replace("reference.obj", str(inputs / "reference.obj"))
        + "[sweep]\nweights = [{closeness = 0.1}, {planarity = 2.0}]\niterations = [1, 5]\n"
    )
    jobs = expand(cfg)
    assert [j.id for j in jobs] == [
        "grid__closeness0.1__it1",
        "grid__closeness0.1__it5",
        "grid__planarity2__it1",
        "grid__planarity2__it5",
    ]
    # sweep weights are merged into the config's weights
    assert jobs[0].config.data["optimize"]["weights"] == {"closeness": 0.1}
    assert jobs[2].config.data["optimize"]["weights"] == {"closeness": 0.5, "planarity": 2.0}
    assert [j.config.data["optimize"]["iterations"] for j in jobs] == [1, 5, 1, 5]
    assert "sweep" not in jobs[0].config.data
    assert len({j.input_hash for j in jobs}) == 4


def test_interrupted_batch_resumes_with_only_the_rest(inputs, serial, tmp_path, monkeypatch):
    """Kill half way (an interrupt after three jobs), re-run: only the other three run."""
    import polypat.pipeline

    real_run = polypat.pipeline.run
    calls = []

    def interrupted(*args, **kw):
        if len(calls) == 3:
            raise KeyboardInterrupt  # what Ctrl-C / a kill does to a serial batch
        calls.append(1)
        return real_run(*args, **kw)

    monkeypatch.setattr(polypat.pipeline, "run", interrupted)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        batch(inputs / "sweep.toml", out, progress=False)
    done = sorted(p.parent.name for p in out.glob(f"*/{JOB_FILE}"))
    assert len(done) == 3
    # the summary of the interrupted batch shows what finished and what did not run
    partial = json.loads((out / "summary.json").read_text())
    assert partial["counts"] == {
        "ok": 0,
        "not converged": 3,
        "skipped": 0,
        "failed": 0,
        "not run": 3,
    }
    monkeypatch.setattr(polypat.pipeline, "run", real_run)
    stamps = {d: (out / d / JOB_FILE).stat().st_mtime_ns for d in done}
    res = batch(inputs / "sweep.toml", out, progress=False)
    assert res.count("skipped") == 3 and res.count("ok") == 3
    assert sorted(r.id for r in res.results if r.status == "skipped") == done
    assert {d: (out / d / JOB_FILE).stat().st_mtime_ns for d in done} == stamps
    assert metrics_by_id(res) == metrics_by_id(serial)
    # a third run has nothing left to do
    assert batch(inputs / "sweep.toml", out, progress=False).count("skipped") == 6


def test_upgraded_plugin_reruns(inputs, tmp_path):
    # before: a job run with a plugin at 1.0 was skipped after the upgrade to 2.0. Two real
    # installations of a (tiny) third-party plugin distribution, each on its own path, and a
    # fresh polypat process per run, as a user upgrading with pip would have.
    import os
    import subprocess
    import sys

    for name in ("base.usda", "reference.obj"):
        shutil.copy(inputs / name, tmp_path / name)
    (tmp_path / "job.toml").write_text(textwrap.dedent(SWEEP).split("[sweep]")[0])  # one job
    for version in ("1.0", "2.0"):
        site = tmp_path / f"site{version}"
        info = site / f"pp_versioned-{version}.dist-info"
        info.mkdir(parents=True)
        (info / "METADATA").write_text(
            f"Metadata-Version: 2.1\nName: pp-versioned\nVersion: {version}\n"
        )
        (info / "entry_points.txt").write_text("[polypat]\nversioned = pp_versioned\n")
        (site / "pp_versioned.py").write_text(
            "from polypat import hookimpl\n\n@hookimpl\n"
            "def polypat_register_patterns():\n    return []\n"
        )

    def run(version):
        env = {
            **os.environ,
            "POLYPAT_DISABLE_PLUGIN_AUTOLOAD": "0",
            "PYTHONPATH": os.pathsep.join([str(tmp_path / f"site{version}"), *sys.path]),
        }
        p = subprocess.run(
            [
                sys.executable,
                "-m",
                "polypat",
                "batch",
                str(tmp_path / "job.toml"),
                "-o",
                str(tmp_path / "out"),
                "--json",
            ],
            env=env,
            capture_output=True,
            text=True,
        )
        assert p.returncode == 0, p.stderr
        return json.loads(p.stdout)["counts"]

    fresh, reused = (
        {"ok": 0, "not converged": 1, "skipped": 0, "failed": 0, "not run": 0},
        {"ok": 0, "not converged": 0, "skipped": 1, "failed": 0, "not run": 0},
    )
    assert run("1.0") == fresh
    assert run("1.0") == reused
    assert run("2.0") == fresh  # the plugin changed: run again
    assert run("2.0") == reused


def test_changed_inputs_rerun(inputs, serial, tmp_path):
    work = tmp_path / "in"
    shutil.copytree(inputs, work)
    out = tmp_path / "out"
    assert batch(work / "sweep.toml", out, progress=False).count("ok") == 6
    (work / "sweep.toml").write_text(
        textwrap.dedent(SWEEP).replace("iterations = 3", "iterations = 2")
    )
    assert batch(work / "sweep.toml", out, progress=False).count("ok") == 6  # config changed
    assert batch(work / "sweep.toml", out, progress=False).count("skipped") == 6
    save(
        work / "reference.obj",
        lattice.lift(
            lattice.planar("tri", 12, 10, edge_length=0.7), lambda x, y: 1.1 * height(x, y)
        ),
    )
    assert batch(work / "sweep.toml", out, progress=False).count("ok") == 6  # an input file changed


def test_failing_job_does_not_stop_the_others(inputs, tmp_path, capsys):
    from polypat.cli import main

    cfgs = tmp_path / "configs"
    cfgs.mkdir()
    for name in ("base.usda", "reference.obj"):
        shutil.copy(inputs / name, cfgs / name)
    (cfgs / "broken.usda").write_text("#usda 1.0\nthis is not usd\n")
    good = textwrap.dedent(SWEEP).split("[sweep]")[0]
    (cfgs / "a_good.toml").write_text(good)
    # a finished-pattern input is read only when the job runs: it fails then, not at validation
    (cfgs / "b_broken.toml").write_text(
        '[input]\npattern = "broken.usda"\nreference = "reference.obj"\n'
        "[optimize]\niterations = 1\n"
    )
    (cfgs / "c_good.toml").write_text(good.replace("iterations = 3", "iterations = 1"))
    out = tmp_path / "out"
    code = main(["batch", str(cfgs), "-o", str(out), "-q", "--json"])
    assert code == 1
    summary = json.loads(capsys.readouterr().out)
    status = {j["id"]: j["status"] for j in summary["jobs"]}
    assert status == {"a_good": "ok", "b_broken": "failed", "c_good": "ok"}
    err = next(j["error"] for j in summary["jobs"] if j["id"] == "b_broken")
    assert "broken.usda" in err
    assert 'class="failed"' in (out / "index.html").read_text()
    # fix the file: only the failed job runs again
    shutil.copy(inputs / "base.usda", cfgs / "broken.usda")
    res = batch(cfgs, out, progress=False)
    assert {r.id: r.status for r in res.results} == {
        "a_good": "skipped",
        "b_broken": "ok",
        "c_good": "skipped",
    }


def test_unreadable_base_mesh_fails_its_job_only(inputs, tmp_path):
    # a folder of models with an empty one: validation must not stop the batch
    for name in ("base.usda", "reference.obj"):
        shutil.copy(inputs / name, tmp_path / name)
    (tmp_path / "empty.usda").write_bytes(b"")
    good = textwrap.dedent(SWEEP).split("[sweep]")[0].replace("iterations = 3", "iterations = 1")
    (tmp_path / "a_good.toml").write_text(good)
    (tmp_path / "b_empty.toml").write_text(
        good.replace('base = "base.usda"', 'base = "empty.usda"')
    )
    res = batch(tmp_path, tmp_path / "out", progress=False)
    assert {r.id: r.status for r in res.results} == {"a_good": "ok", "b_empty": "failed"}
    assert res["b_empty"].error.endswith(
        "input.base: " + str(tmp_path / "empty.usda") + ": empty file"
    )
    assert json.loads((tmp_path / "out" / "b_empty" / JOB_FILE).read_text())["status"] == "failed"


def test_invalid_sweep_fails_before_any_job(inputs, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        textwrap.dedent(SWEEP)
        .replace('"face"]', '"sideways"]')
        .replace('base = "', f'base = "{inputs}/')
        .replace('reference = "', f'reference = "{inputs}/')
    )
    with pytest.raises(
        ConfigError, match=r"sweep.symmetry: unknown symmetry 'sideways'; allowed values: none, "
    ):
        batch(bad, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()
    with pytest.raises(ConfigError, match="no such config"):
        expand([tmp_path / "missing.toml"])


def test_process_pool_equals_serial(inputs, serial, tmp_path):
    res = batch(inputs / "sweep.toml", tmp_path / "out", jobs=2, progress=False)
    assert res.count("ok") == 6
    assert metrics_by_id(res) == metrics_by_id(serial)


def test_interrupted_process_pool_stops_its_workers(inputs, serial, tmp_path, monkeypatch):
    """Ctrl-C in the main process of a -j 2 batch: queued jobs are cancelled, workers stopped
    (before: the pool waited for every queued job, and could hang on a worker's queue lock)."""
    import multiprocessing as mp

    import polypat.batching as pb

    real = pb.JobResult.from_dict
    calls = []

    def interrupted(d):
        calls.append(1)
        raise KeyboardInterrupt  # arrives while the first result is being recorded

    monkeypatch.setattr(pb.JobResult, "from_dict", staticmethod(interrupted))
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        batch(inputs / "sweep.toml", out, jobs=2, progress=False)
    assert calls == [1]
    assert not [c for c in mp.active_children() if "Process" in type(c).__name__ and c.is_alive()]
    assert (
        len(list(out.glob(f"*/{JOB_FILE}"))) < 6
    )  # the queued jobs did not all run after the interrupt
    monkeypatch.setattr(pb.JobResult, "from_dict", real)
    res = batch(inputs / "sweep.toml", out, jobs=2, progress=False)
    assert res.count("ok") + res.count("skipped") == 6
    assert metrics_by_id(res) == metrics_by_id(serial)


def test_dask_cluster_equals_serial(inputs, serial, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=False,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        res = batch(inputs / "sweep.toml", tmp_path / "out", scheduler=address, progress=False)
    assert res.count("ok") == 6, [r.error for r in res.results]
    assert [r.id for r in res.results] == [r.id for r in serial.results]
    assert metrics_by_id(res) == metrics_by_id(serial)
    from polypat.io import load

    for r in res.results:
        a = load(tmp_path / "out" / r.id / r.outputs["usd"])
        b = load(serial.out_dir / r.id / r.outputs["usd"])
        np.testing.assert_array_equal(a.vertices, b.vertices)
        # and the pictures are the same bytes
        assert (tmp_path / "out" / r.id / "thumbnail.png").read_bytes() == (
            serial.out_dir / r.id / "thumbnail.png"
        ).read_bytes()


def test_progress_bar_with_eta(inputs, serial, capsys, tmp_path):
    # a copy of the serial run's folder: its summary stays that run's for the other tests, in
    # any order (mutmut runs them fastest first)
    out = shutil.copytree(serial.out_dir, tmp_path / "again")
    batch(inputs / "sweep.toml", out, progress=True)  # all skipped: instant
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 6
    assert err[-1].startswith("[########################] 6/6 100%") and "ETA" in err[-1]


@pytest.mark.parametrize(
    "scheduler, message",
    [
        ("local:zero", "expected local:N with N a positive number"),
        ("somehost:8786", "expected tcp://HOST:PORT"),
    ],
)
def test_bad_scheduler_fails_before_any_job(inputs, tmp_path, scheduler, message):
    with pytest.raises(ConfigError, match=message):
        batch(inputs / "sweep.toml", tmp_path / "out", scheduler=scheduler, progress=False)
    assert not (tmp_path / "out").exists()


def test_sigterm_unwinds_like_ctrl_c_and_writes_the_summary(inputs, tmp_path):
    # a scheduler's or CI's kill: before, the process died at once, with no summary written (and
    # with --jobs N its worker processes ran on, holding its stdout and stderr open); now it unwinds
    # like Ctrl-C (the same path stops the workers)
    import signal
    import subprocess
    import sys
    import time

    cfg = tmp_path / "long.toml"
    cfg.write_text(
        textwrap.dedent(SWEEP)
        .split("[sweep]")[0]
        .replace("iterations = 3", "iterations = 10000\noptions = { tolerance = 1e-30 }")
        .replace('"base.usda"', f'"{inputs / "base.usda"}"')
        .replace('"reference.obj"', f'"{inputs / "reference.obj"}"')
        + "[sweep]\niterations = [10000, 10001]\n"
    )
    out = tmp_path / "out"
    # -X faulthandler: a process still running 20 s after the signal is sent SIGABRT, and the
    # tracebacks of its threads go into the failure message (a hang seen in CI, 1 in ~6 runs under load)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-X",
            "faulthandler",
            "-m",
            "polypat",
            "batch",
            str(cfg),
            "-o",
            str(out),
            "-q",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 30
        while not (out / "long__it10000").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        try:
            _, err = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGABRT)
            _, err = proc.communicate(timeout=10)
            pytest.fail(f"no exit 20 s after SIGTERM; the process's threads:\n{err[-8000:]}")
    finally:
        proc.kill()
    assert proc.returncode == 143 and err.strip().endswith("polypat: terminated"), (
        proc.returncode,
        err[-2000:],
    )
    summary = json.loads((out / "summary.json").read_text())
    assert [j["status"] for j in summary["jobs"]] == ["not run"] * 2


def test_not_converged_jobs_are_counted_apart_and_strict_exits_4(inputs, tmp_path, capsys):
    # before: the summary line counted an unconverged job as "ok" and batch had no --strict
    from polypat.cli import main

    cfgs = tmp_path / "configs"
    cfgs.mkdir()
    for name in ("base.usda", "reference.obj"):
        shutil.copy(inputs / name, cfgs / name)
    good = textwrap.dedent(SWEEP).split("[sweep]")[0]
    (cfgs / "a_unconverged.toml").write_text(good.replace("iterations = 3", "iterations = 0"))
    (cfgs / "b_plain.toml").write_text(good.replace("iterations = 3", "enabled = false"))
    out = tmp_path / "out"
    assert main(["batch", str(cfgs), "-o", str(out), "-q"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith("batch: 2 jobs (1 ok, 1 not converged, 0 skipped, 0 failed) in ")
    assert (
        main(["batch", str(cfgs), "-o", str(out), "-q", "--strict"]) == 4
    )  # a reused result counts too
    assert (
        "(0 ok, 2 skipped (1 not converged), 0 failed)" in capsys.readouterr().out
    )  # says why it is 4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"] == {
        "ok": 0,
        "not converged": 0,
        "skipped": 2,
        "failed": 0,
        "not run": 0,
    }
    assert summary["not_converged"] == 1
    assert [j["status"] for j in summary["jobs"]] == ["skipped", "skipped"]


_SIGNAL_IN_IMPORT = """
import os, signal, sys, time
sys.path.insert(0, sys.argv[1])
from polypat.cli import Terminated, _raise_terminated
signal.signal(signal.SIGTERM, _raise_terminated)
try:
    import slow_module  # sends itself SIGTERM half-way through its import
    time.sleep(5)
except Terminated:
    print("terminated after the import" if sys.modules.get("slow_module") and slow_module.DONE else "inside")
"""


_SIGNAL_IN_LONG_IMPORT = """
import os, signal, sys, time
sys.path.insert(0, sys.argv[1])
import polypat.cli as cli
cli._IMPORT_MAX_DEFER = 0.3
signal.signal(signal.SIGTERM, cli._raise_terminated)
t0 = time.monotonic()
try:
    import endless_module  # sends itself SIGTERM, then takes 20 s
except cli.Terminated:
    print(f"terminated inside the import after {time.monotonic() - t0:.1f} s")
"""


def test_a_signal_is_not_held_back_for_ever_by_a_long_import(tmp_path):
    import subprocess
    import sys

    (tmp_path / "endless_module.py").write_text(
        "import os, signal, time\nos.kill(os.getpid(), signal.SIGTERM)\ntime.sleep(20)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", _SIGNAL_IN_LONG_IMPORT, str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    words = out.stdout.split()
    assert out.stdout.startswith("terminated inside the import"), (
        out.returncode,
        out.stdout,
        out.stderr[-1000:],
    )
    assert 0.2 < float(words[-2]) < 3.0


def test_a_signal_during_an_import_is_delivered_after_it(tmp_path):
    # an import unwound half-way leaves native extensions registered twice on the next import:
    # nanobind (libigl) then aborted the process instead of the clean-up (the SIGTERM test, once in CI)
    import subprocess
    import sys

    (tmp_path / "slow_module.py").write_text(
        "import os, signal, time\nos.kill(os.getpid(), signal.SIGTERM)\ntime.sleep(0.2)\nDONE = True\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", _SIGNAL_IN_IMPORT, str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.stdout.strip() == "terminated after the import", (
        out.returncode,
        out.stdout,
        out.stderr[-1000:],
    )


_LOST_SIGNAL = """
import os, signal, sys, time
import polypat.cli as cli
cli._Watchdog.first, cli._Watchdog.again = 0.3, 0.9
calls = []
def swallowing(signum, frame):  # a handler whose exception got lost (or one that never raised)
    calls.append(time.monotonic())
    if sys.argv[1] == "raised":
        cli._watchdog.raised_at = time.monotonic()
signal.signal(signal.SIGTERM, swallowing)
cli._watchdog.start()
t0 = time.monotonic()
os.kill(os.getpid(), signal.SIGTERM)
while len(calls) < 2 and time.monotonic() - t0 < 10:
    time.sleep(0.01)
cli._watchdog.stop()
n = len(calls)
time.sleep(1.5)  # stopped: nothing more is delivered
print(n, len(calls), round(calls[1] - calls[0], 1) if n > 1 else None)
"""


@pytest.mark.parametrize("mode, gap", [("never", 0.3), ("raised", 0.9)])
def test_a_signal_that_did_not_end_the_command_is_delivered_again(mode, gap):
    # a batch that received SIGTERM during its optimizer loop ran on (CI, ~1 in 6 runs under load)
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", _LOST_SIGNAL, mode], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr[-2000:]
    n, total, seconds = out.stdout.split()
    assert n == total == "2" and abs(float(seconds) - gap) < 0.25, out.stdout


def test_editing_a_weights_sweep_keeps_the_other_jobs(inputs, tmp_path):
    """Before, weight jobs were named by list position (w0, w1): inserting a value renamed the later
    jobs, re-ran them and overwrote the old folders with other results."""
    cfg = tmp_path / "grid.toml"
    head = (
        textwrap.dedent(SWEEP)
        .split("[sweep]")[0]
        .replace("base.usda", str(inputs / "base.usda"))
        .replace("reference.obj", str(inputs / "reference.obj"))
    )
    cfg.write_text(head + "[sweep]\nweights = [{closeness = 0.1}, {closeness = 0.5}]\n")
    before = {j.id: j.input_hash for j in expand(cfg)}
    cfg.write_text(
        head + "[sweep]\nweights = [{closeness = 0.1}, {closeness = 0.3}, {closeness = 0.5}]\n"
    )
    after = {j.id: j.input_hash for j in expand(cfg)}
    assert set(before) == {"grid__closeness0.1", "grid__closeness0.5"}
    assert set(after) - set(before) == {"grid__closeness0.3"}
    assert all(
        after[k] == h for k, h in before.items()
    )  # same names, same configs: reused on a re-run
    cfg.write_text(head + "[sweep]\nweights = [{}, {planarity = 5, self-intersection = 5}]\n")
    assert [j.id for j in expand(cfg)] == ["grid__w-default", "grid__planarity5_self-intersection5"]


def test_batch_prints_the_optimizers_warnings_and_keeps_them(inputs, tmp_path, capsys):
    from polypat.cli import main

    cfg = tmp_path / "warned.toml"
    cfg.write_text(
        textwrap.dedent(SWEEP)
        .split("[sweep]")[0]
        .replace("base.usda", str(inputs / "base.usda"))
        .replace("reference.obj", str(inputs / "reference.obj"))
        .replace("iterations = 3", 'iterations = 1\noptions = { terms = ["closeness"] }')
    )
    out = tmp_path / "out"
    assert main(["batch", str(cfg), "-o", str(out), "-q"]) == 0
    err = capsys.readouterr().err
    assert "polypat: warning: job warned: the planarity term is not among the terms" in err
    summary = json.loads((out / "summary.json").read_text())
    assert any("planarity term" in w for w in summary["jobs"][0]["warnings"])
    assert (
        main(["batch", str(cfg), "-o", str(out), "-q"]) == 0
    )  # reused: kept in the summary, not repeated
    assert "warning" not in capsys.readouterr().err
    assert any(
        "planarity term" in w
        for w in json.loads((out / "summary.json").read_text())["jobs"][0]["warnings"]
    )
