"""Batches and runs lose nothing: unique job ids, killed workers, orphans, the folder lock, stale
temporaries, output-set manifests, the output path rule and planted links."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from polypat.batching import JOB_FILE, batch, expand
from polypat.errors import ConfigError, PolypatError
from polypat.io import atomic, save
from polypat.pipeline import run
import test_batch

inputs = test_batch.inputs  # the fixture: a hex base and a saddle reference

QUICK = """
[input]
base = "{base}"
reference = "{reference}"

[pattern]
name = "{pattern}"

[optimize]
enabled = false

[output]
usd = true
png = false
report = true
"""

LONG = QUICK.replace("enabled = false", "iterations = 10000\noptions = {{ tolerance = 1e-30 }}")


def config(inputs, path: Path, text: str = QUICK, pattern: str = "3.6.3.6", **extra) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    body = text.format(
        base=inputs / "base.usda", reference=inputs / "reference.obj", pattern=pattern
    )
    if extra:
        body = "\n".join(f"{k} = {json.dumps(v)}" for k, v in extra.items()) + "\n" + body
    path.write_text(textwrap.dedent(body))
    return path


def child_env(**extra) -> dict:
    env = dict(os.environ)
    env.update(extra)
    return env


# --------------------------------------------------------------------------- job ids
def test_job_ids_are_unique_and_stable_whatever_the_config_names(inputs, tmp_path):
    # before: foo, foo and foo-2 gave two folders (the second foo renamed onto the real foo-2), one
    # result lost, a config listed twice in the summary, and every rerun ran both again
    root = tmp_path / "configs"
    a = config(inputs, root / "a" / "foo.toml")
    b = config(inputs, root / "b" / "foo.toml", pattern="3.4.6.4")
    c = config(inputs, root / "foo-2.toml", pattern="4.6.12")
    d = config(inputs, root / "c" / "other.toml", name="foo")  # a name key clashing with the others
    e = config(
        inputs, root / "Foo-2.toml", pattern="3.4.6.4"
    )  # clashes with foo-2 on case-insensitive disks
    given = [
        a,
        b,
        c,
        d,
        e,
        a,
        root / "a",
    ]  # a given three times (twice as a file, once through its folder)
    jobs = expand(given)
    ids = [j.id for j in jobs]
    assert len(jobs) == 5 and len({i.casefold() for i in ids}) == 5, ids
    assert ids[0] == "a__foo" and ids[1] == "b__foo" and ids[3] == "c__other"
    assert (
        ids[2].startswith("foo-2-")
        and ids[4].startswith("Foo-2-")
        and len(ids[2]) == len("foo-2-") + 8
    )
    # the same ids in another order of the configs
    assert sorted(j.id for j in expand([e, d, c, b, a])) == sorted(ids)
    out = tmp_path / "out"
    res = batch(given, out, progress=False)
    assert [r.status for r in res.results] == ["ok"] * 5, [r.error for r in res.results]
    summary = json.loads((out / "summary.json").read_text())
    assert [j["id"] for j in summary["jobs"]] == ids
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == sorted(ids)
    for r in res.results:  # each folder holds its own job's result
        report = json.loads((out / r.id / r.outputs["report"]).read_text())
        assert report["config_file"] == str(next(j for j in jobs if j.id == r.id).config.source)
    again = batch(given, out, progress=False)
    assert [r.status for r in again.results] == ["skipped"] * 5


# --------------------------------------------------------------------------- workers
KILLER = """
import os, signal
from pathlib import Path
from polypat import hookimpl, PatternDescriptor

class Once:
    def apply(self, base, **options):
        marker = Path(os.environ["POLYPAT_TEST_MARKER"])
        if not marker.exists():
            marker.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
        return base

class Always:
    def apply(self, base, **options):
        os.kill(os.getpid(), signal.SIGKILL)

@hookimpl
def polypat_register_patterns():
    return [PatternDescriptor(name="killed-once", description="its worker is killed the first time", factory=Once),
            PatternDescriptor(name="killed-always", description="its worker is always killed", factory=Always)]
"""


def test_a_killed_worker_costs_only_its_own_job(inputs, tmp_path):
    # before: killing one process-pool worker failed 8 of 9 jobs, good ones included (the pool broke)
    site = tmp_path / "site"
    info = site / "killer_dist-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: killer-dist\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[polypat]\nkiller = pp_killer\n")
    (site / "pp_killer.py").write_text(KILLER)
    cfgs = tmp_path / "cfgs"
    config(inputs, cfgs / "once.toml", pattern="killed-once")
    config(inputs, cfgs / "always.toml", pattern="killed-always")
    for i, p in enumerate(["3.6.3.6", "3.4.6.4", "4.6.12", "3.6.3.6"]):
        config(inputs, cfgs / f"good{i}.toml", pattern=p)
    env = child_env(
        PYTHONPATH=str(site),
        POLYPAT_DISABLE_PLUGIN_AUTOLOAD="0",
        POLYPAT_TEST_MARKER=str(tmp_path / "marker"),
    )
    out = tmp_path / "out"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "polypat",
            "batch",
            str(cfgs),
            "-o",
            str(out),
            "-j",
            "2",
            "-q",
            "--json",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 1, proc.stderr  # one job failed
    jobs = {j["id"]: j for j in json.loads(proc.stdout)["jobs"]}
    assert (tmp_path / "marker").exists()
    assert jobs["once"]["status"] == "ok" and jobs["once"]["attempts"] == 2
    assert jobs["always"]["status"] == "failed" and jobs["always"]["attempts"] == 2
    assert jobs["always"]["error"] == "its worker process was killed (SIGKILL) (2 times)"
    assert all(
        jobs[f"good{i}"]["status"] == "ok" and jobs[f"good{i}"]["attempts"] == 1 for i in range(4)
    )
    assert "job once: its worker process was killed (SIGKILL); running it again" in proc.stderr


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def test_kill_9_of_the_batch_leaves_no_process_behind(inputs, tmp_path):
    # before: 4 orphans (workers, fork server, resource tracker) ran queued jobs on for minutes
    cfgs = tmp_path / "cfgs"
    for i, p in enumerate(["3.6.3.6", "3.4.6.4", "4.6.12"]):
        config(inputs, cfgs / f"long{i}.toml", LONG, pattern=p)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "polypat", "batch", str(cfgs), "-o", str(out), "-j", "2", "-q"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    pgid = proc.pid
    try:
        deadline = time.monotonic() + 60
        while len([p for p in out.glob("long*") if p.is_dir()]) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)  # both workers inside their optimizer
        others = [p for p in _group_pids(pgid) if p != proc.pid]
        assert len(others) >= 3, others  # two workers, the fork server (and the resource tracker)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.monotonic() + 10
        while _group_alive(pgid) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = _group_pids(pgid)
        assert not left, f"still running after the batch's kill -9: {left}"
    finally:
        if _group_alive(pgid):
            os.killpg(pgid, signal.SIGKILL)
    assert not list(out.glob(f"*/{JOB_FILE}"))  # nothing finished after the batch died


def _group_pids(pgid: int) -> list[int]:
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rpartition(")")[2].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                pids.append(int(d.name))
    return pids


# --------------------------------------------------------------------------- the lock
def test_two_batches_cannot_run_one_output_folder(inputs, tmp_path, caplog):
    cfg = config(inputs, tmp_path / "one.toml")
    out = tmp_path / "out"
    out.mkdir()
    with atomic.FolderLock(out, "another polypat batch"):
        with pytest.raises(
            PolypatError,
            match=rf"^{out}: another polypat batch is already running in this folder "
            rf"\(pid {os.getpid()}\); wait for it to end or use another output "
            r"folder$",
        ):
            batch(cfg, out, progress=False)
        # the CLI: one line, exit 2
        proc = subprocess.run(
            [sys.executable, "-m", "polypat", "batch", str(cfg), "-o", str(out), "-q"],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 2
        assert proc.stderr.strip() == (
            f"polypat: error: {out}: another polypat batch is already running in this "
            f"folder (pid {os.getpid()}); wait for it to end or use another output folder"
        )
    assert not (out / "one").exists()
    # a lock file left by a dead batch is taken over, with a note
    dead = subprocess.Popen(["true"])
    dead.wait()
    (out / ".polypat.lock").write_text(f"{dead.pid}\n")
    with caplog.at_level("WARNING", logger="polypat.batching"):
        res = batch(cfg, out, progress=False)
    assert res.count("ok") == 1
    assert f"the batch of process {dead.pid} ended without finishing" in caplog.text
    assert (out / ".polypat.lock").read_text() == ""  # released
    # a link planted as the lock file is not written through
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    (out / ".polypat.lock").unlink()
    (out / ".polypat.lock").symlink_to(victim)
    with pytest.raises(
        PolypatError, match=r"cannot lock the folder through \.polypat\.lock: it is a symbolic link"
    ):
        batch(cfg, out, progress=False)
    assert victim.read_text() == "keep me"


# --------------------------------------------------------------------------- temporaries
def test_stale_temporaries_are_swept_by_the_next_run(inputs, tmp_path):
    cfg = config(inputs, tmp_path / "one.toml")
    out = tmp_path / "out"
    res = batch(cfg, out, progress=False)
    job = out / "one"
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = [
        out / f".summary.csv.{dead.pid}-abcd1234.tmp.csv",
        job / f".one.usda.{dead.pid}-k2j3h4g5.tmp.usda",
        job / f".one.usda.{dead.pid}-k2j3h4g5.tmp.Ab3dEf",  # USD's own, beside polypat's
        job / f".thumbnail.png.{dead.pid}-zz_y8x7w.tmp.png",
        job / ".thumbnail.png.q1w2e3r4.tmp.png",
    ]  # an older polypat's, without a pid: by age
    kept = [
        job / f".one.usda.{os.getpid()}-live1234.tmp.usda",  # a running process's
        job / ".one.usda.q1w2e3r5.tmp.usda",  # without a pid and recent
        job / ".notes.tmp",
        job / "mine.tmp.usda",
    ]  # not polypat's names
    for p in stale + kept:
        p.write_text("x")
    old = time.time() - 2 * atomic.STALE_AGE
    os.utime(stale[-1], (old, old))
    res = batch(cfg, out, progress=False)
    assert res.count("skipped") == 1
    assert [p for p in stale if p.exists()] == [] and all(p.exists() for p in kept)
    # a run sweeps its output folder too
    stale[1].write_text("x")
    run(cfg, job)
    assert not stale[1].exists() and kept[0].exists()


# --------------------------------------------------------------------------- output sets
def test_an_interrupted_output_set_is_labelled_and_finished_by_the_next_run(tmp_path, monkeypatch):
    d = tmp_path
    with atomic.OutputSet(d / "x.manifest.json", run_id="old") as s:
        for name in ("x.usda", "x.png", "x.report.json"):
            s.path(d / name, name.split(".", 1)[1]).write_text(f"old {name}")
        s.commit()
    assert atomic.check_manifest(d / "x.manifest.json").complete
    real = os.replace
    calls = []

    def dies_after_the_first_file(src, dst):
        calls.append(dst)
        if len(calls) == 3:  # the manifest (intent), x.usda, then a kill
            raise KeyboardInterrupt
        return real(src, dst)

    monkeypatch.setattr(atomic.os, "replace", dies_after_the_first_file)
    s = atomic.OutputSet(d / "x.manifest.json", run_id="new")
    for name in ("x.usda", "x.png", "x.report.json"):
        s.path(d / name, name.split(".", 1)[1]).write_text(f"new {name}")
    with pytest.raises(KeyboardInterrupt):
        s.commit()  # (no discard: a kill removes nothing)
    monkeypatch.setattr(atomic.os, "replace", real)
    # a new USD beside the old picture and report, and the manifest says so
    assert (d / "x.usda").read_text() == "new x.usda" and (d / "x.png").read_text() == "old x.png"
    st = atomic.check_manifest(d / "x.manifest.json")
    assert not st.complete and st.run_id == "new"
    assert st.problems == [
        "x.manifest.json: the set of run new is incomplete (interrupted while renaming)",
        "x.png: not the file of run new (its sha256 differs)",
        "x.report.json: not the file of run new (its sha256 differs)",
    ]
    notes = atomic.prepare_folder(d)  # what the next run into the folder does first
    assert notes == [f"{d / 'x.manifest.json'}: finished the interrupted output set of run new"]
    assert atomic.check_manifest(d / "x.manifest.json").complete
    assert [p.read_text() for p in (d / "x.usda", d / "x.png", d / "x.report.json")] == [
        "new x.usda",
        "new x.png",
        "new x.report.json",
    ]
    assert not [p for p in d.iterdir() if ".tmp" in p.name]
    # a set another process is committing right now is left to it
    doc = json.loads((d / "x.manifest.json").read_text())
    tmp = d / ".x.png.1-abcdefgh.tmp.png"  # pid 1 runs
    tmp.write_text("other")
    doc.update(complete=False, pending={"x.png": tmp.name})
    doc["files"]["x.png"]["sha256"] = atomic.file_sha256(tmp)
    (d / "x.manifest.json").write_text(json.dumps(doc))
    assert not atomic.recover_manifest(d / "x.manifest.json").complete and tmp.exists()


def test_run_and_optimize_write_a_manifest(inputs, tmp_path):
    cfg = config(inputs, tmp_path / "one.toml")
    res = run(cfg, tmp_path / "out")
    doc = json.loads(res.manifest.read_text())
    assert res.manifest == tmp_path / "out" / "one.manifest.json" and doc["complete"] is True
    assert (
        doc["run_id"]
        == res.report["run_id"]
        == json.loads(res.outputs["report"].read_text())["run_id"]
    )
    assert sorted(doc["files"]) == [
        "one.report.json",
        "one.usda",
        "one.view.html",
    ]  # the viewer page too
    assert doc["files"]["one.view.html"]["kind"] == "view"
    assert doc["files"]["one.view.html"]["sha256"] == atomic.file_sha256(res.outputs["view"])
    assert doc["files"]["one.usda"]["sha256"] == atomic.file_sha256(res.outputs["usd"])
    from polypat.cli import main

    pattern = tmp_path / "p.usda"
    save(pattern, res.mesh)
    (tmp_path / "r").mkdir()
    code = main(
        [
            "optimize",
            str(pattern),
            "--reference",
            str(inputs / "reference.obj"),
            "-o",
            str(tmp_path / "o.usda"),
            "--report",
            str(tmp_path / "r" / "o.json"),
            "--iterations",
            "1",
            "-q",
        ]
    )
    assert code == 0
    st = atomic.check_manifest(tmp_path / "o.usda.manifest.json")
    assert st.complete and set(st.files) == {"mesh", "report"}
    assert json.loads((tmp_path / "r" / "o.json").read_text())["run_id"] == st.run_id


def test_batch_reuse_checks_the_outputs_against_the_manifest(inputs, tmp_path):
    cfgs = tmp_path / "cfgs"
    for i in range(4):
        config(inputs, cfgs / f"j{i}.toml")
    out = tmp_path / "out"
    batch(cfgs, out, progress=False)
    (out / "j0" / "j0.usda").unlink()  # deleted
    (out / "j1" / "thumbnail.png").write_bytes(b"not the picture")  # replaced
    manifest = json.loads((out / "j2" / "j2.manifest.json").read_text())
    manifest["complete"] = False  # a set the manifest says is incomplete
    (out / "j2" / "j2.manifest.json").write_text(json.dumps(manifest))
    res = batch(cfgs, out, progress=False)
    assert {r.id: r.status for r in res.results} == {
        "j0": "ok",
        "j1": "ok",
        "j2": "ok",
        "j3": "skipped",
    }
    assert atomic.check_manifest(out / "j0" / "j0.manifest.json").complete


# --------------------------------------------------------------------------- paths
@pytest.mark.parametrize("value", ["../elsewhere", "ABSOLUTE", "sub/../../up", "link"])
def test_output_dir_may_not_leave_the_config_folder(inputs, tmp_path, value):
    # before: output.dir accepted '..' and absolute paths while output.name / usd / report refused them
    if value == "ABSOLUTE":
        value = str(tmp_path / "abs-out")  # outside the config's folder below
    folder = tmp_path / "project"
    cfg = config(inputs, folder / "c.toml")
    (folder / "link").symlink_to(tmp_path, target_is_directory=True)
    cfg.write_text(cfg.read_text().replace("[output]", f"[output]\ndir = {json.dumps(value)}"))
    with pytest.raises(
        ConfigError,
        match=r"output\.dir: .* leads out of the config's folder .*"
        r"\(polypat run -o DIR\)$",
    ):
        run(cfg)
    assert not (tmp_path / "elsewhere").exists() and not (tmp_path / "abs-out").exists()
    proc = subprocess.run(
        [sys.executable, "-m", "polypat", "run", str(cfg), "-q"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert (
        proc.returncode == 2
        and proc.stderr.count("\n") == 1
        and "leads out of the config's folder" in proc.stderr
    )
    res = run(cfg, tmp_path / "explicit")  # an explicit output folder may be anywhere
    assert res.outputs["usd"].parent == tmp_path / "explicit"


def test_output_dir_inside_the_config_folder_is_used(inputs, tmp_path):
    cfg = config(inputs, tmp_path / "c.toml")
    cfg.write_text(cfg.read_text().replace("[output]", '[output]\ndir = "results/a/../b"'))
    assert run(cfg).outputs["usd"].resolve() == (tmp_path / "results" / "b" / "c.usda").resolve()


def test_a_link_planted_at_a_job_folder_is_not_written_through(inputs, tmp_path):
    # before: a symlink at OUT/<job> was followed and the target's job.json overwritten
    cfgs = tmp_path / "cfgs"
    config(inputs, cfgs / "victim.toml")
    config(inputs, cfgs / "fine.toml")
    target = tmp_path / "target"
    target.mkdir()
    (target / JOB_FILE).write_text('{"precious": true}')
    out = tmp_path / "out"
    out.mkdir()
    (out / "victim").symlink_to(target, target_is_directory=True)
    res = batch(cfgs, out, progress=False)
    assert res["fine"].status == "ok"
    assert res["victim"].status == "failed"
    assert res["victim"].error == (
        f"{out / 'victim'} is a symbolic link (to {target}): a batch does not write "
        "through links; remove it"
    )
    assert sorted(p.name for p in target.iterdir()) == [JOB_FILE]
    assert (target / JOB_FILE).read_text() == '{"precious": true}'


# --------------------------------------------------------------------------- kill -9 at random points
def _temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.rglob(".*") if ".tmp" in p.name]


def _check_set(manifest: Path, report: Path, counts: dict) -> None:
    """The folder holds a complete, labelled set: the manifest's files match, the report names the
    manifest's run id (a set interrupted while renaming is finished as the next run does first)."""
    st = atomic.check_manifest(manifest)
    if not st.complete:
        doc = json.loads(manifest.read_text())
        assert doc["complete"] is False, (
            st.problems
        )  # only an interrupted rename may leave it incomplete
        st = atomic.recover_manifest(manifest)
        counts["finished"] += 1
        assert st.complete, st.problems
    assert json.loads(report.read_text())["run_id"] == st.run_id


@pytest.mark.slow
def test_twenty_kill_9_at_random_points_lose_nothing(inputs, tmp_path):
    """8 kills of ``run``, 8 of ``optimize``, 4 of a ``batch -j 2`` (its main process only), each at a
    random point of the command's measured run time; afterwards each output set is complete and
    labelled (an interrupted rename finished as the next run does it), no process is left, and the
    next runs leave no temporary and run each batch job exactly once."""
    import random

    rng = random.Random(22)
    work = tmp_path / "work"
    cfg = config(inputs, work / "run.toml", QUICK.replace("png = false", "png = true"))
    cfgs = work / "batch"
    for i, p in enumerate(["3.6.3.6", "3.4.6.4"]):
        config(inputs, cfgs / f"b{i}.toml", QUICK.replace("png = false", "png = true"), pattern=p)
    run_out, opt_out, batch_out = work / "run-out", work / "opt-out", work / "batch-out"
    pattern = work / "pattern.usda"
    save(pattern, run(cfg, work / "seed").mesh)
    opt_out.mkdir()
    commands = {
        "run": [sys.executable, "-m", "polypat", "run", str(cfg), "-o", str(run_out), "-q"],
        "optimize": [
            sys.executable,
            "-m",
            "polypat",
            "optimize",
            str(pattern),
            "--reference",
            str(inputs / "reference.obj"),
            "-o",
            str(opt_out / "o.usda"),
            "--report",
            str(opt_out / "o.json"),
            "--iterations",
            "3",
            "-q",
        ],
        "batch": [
            sys.executable,
            "-m",
            "polypat",
            "batch",
            str(cfgs),
            "-o",
            str(batch_out),
            "-j",
            "2",
            "-q",
            "--no-resume",
        ],
    }
    took = {}
    for name, cmd in commands.items():  # the old sets, and how long each command takes
        t0 = time.monotonic()
        assert subprocess.run(cmd, capture_output=True, timeout=300).returncode == 0, name
        took[name] = time.monotonic() - t0
    counts = {"finished": 0, "killed": 0}
    plan = ["run", "optimize"] * 8 + ["batch"] * 4
    rng.shuffle(plan)
    for name in plan:
        share = rng.uniform(0.35, 1.0)
        for _ in range(4):  # a command that ended before its kill is run again and killed sooner
            proc = subprocess.Popen(
                commands[name],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
            time.sleep(share * took[name])
            os.kill(
                proc.pid, signal.SIGKILL
            )  # the main process only: its workers must end by themselves
            if proc.wait(timeout=30) == -signal.SIGKILL:
                counts["killed"] += 1
                break
            share /= 2
        deadline = time.monotonic() + 10
        while _group_alive(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _group_pids(proc.pid), f"{name}: processes left after kill -9"
        if name == "run":
            _check_set(run_out / "run.manifest.json", run_out / "run.report.json", counts)
        elif name == "optimize":
            _check_set(opt_out / "o.usda.manifest.json", opt_out / "o.json", counts)
        else:
            for job in cfgs.glob("*.toml"):
                d = batch_out / job.stem
                if (d / JOB_FILE).exists():  # a finished job: its outputs are the ones it recorded
                    rec = json.loads((d / JOB_FILE).read_text())
                    assert all(atomic.file_sha256(d / n) == h for n, h in rec["files"].items())
                    _check_set(
                        d / f"{job.stem}.manifest.json", d / f"{job.stem}.report.json", counts
                    )
    # the next runs: no temporary survives them, and the resumed batch has every job exactly once
    for name in ("run", "optimize"):
        assert subprocess.run(commands[name], capture_output=True, timeout=300).returncode == 0
    resumed = subprocess.run(
        commands["batch"][:-1] + ["--json"], capture_output=True, text=True, timeout=300
    )
    assert resumed.returncode == 0, resumed.stderr
    jobs = json.loads(resumed.stdout)["jobs"]
    assert sorted(j["id"] for j in jobs) == ["b0", "b1"]
    assert all(j["status"] in ("ok", "skipped") for j in jobs)
    summary = json.loads((batch_out / "summary.json").read_text())
    assert sorted(j["id"] for j in summary["jobs"]) == ["b0", "b1"]
    for folder in (run_out, opt_out, batch_out):
        assert _temporaries(folder) == [], folder
    _check_set(run_out / "run.manifest.json", run_out / "run.report.json", counts)
    assert counts["killed"] >= 18, counts  # (a kill after a process had ended is no kill)
    print(
        f"kill -9: {counts['killed']} of 20 killed before they ended, {counts['finished']} interrupted renames "
        f"finished; command times {took}"
    )


def test_any_mesh_write_sweeps_its_folder(tmp_path):
    from polypat import lattice

    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = tmp_path / f".a.obj.{dead.pid}-abcdefgh.tmp.obj"
    live = tmp_path / f".a.obj.{os.getpid()}-abcdefgh.tmp.obj"
    stale.write_text("x")
    live.write_text("x")
    save(tmp_path / "b.obj", lattice.planar("quad", 2, 2))
    assert not stale.exists() and live.exists()


def test_a_long_file_name_is_written_or_refused_in_one_line(tmp_path):
    # a temporary repeats its target's name: at 240 characters it was too long itself, so the target
    # could not be written; a name beyond the folder's limit was an internal error (OSError) in run
    from polypat import lattice
    from polypat.errors import FormatError

    mesh = lattice.planar("quad", 2, 2)
    long = tmp_path / ("n" * 240 + ".obj")
    save(long, mesh)
    assert [p.name for p in tmp_path.iterdir()] == [long.name]
    with pytest.raises(
        FormatError, match=r"cannot write: the file name is longer than the \d+ bytes this folder"
    ):
        save(tmp_path / ("n" * 300 + ".obj"), mesh)
    with pytest.raises(FormatError, match="cannot write: the file name is longer"):
        atomic.atomic_write_text(tmp_path / ("r" * 300 + ".json"), "{}")
    assert [p.name for p in tmp_path.iterdir()] == [long.name]


@pytest.mark.parametrize(
    "exitcode, words",
    [
        (-9, "was killed (SIGKILL)"),
        (-200, "was killed (signal 200)"),  # a number no signal has
        (1, "exited with status 1 without a result"),
    ],
)
def test_a_workers_end_in_words(exitcode, words):
    from types import SimpleNamespace

    from polypat.batching import _death

    assert _death(SimpleNamespace(exitcode=exitcode)) == words
