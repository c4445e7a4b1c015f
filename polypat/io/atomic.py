"""Atomic file writing: write to a temporary file beside the target, then rename.

Temporary files are named ``.NAME.PID-XXXXXXXX.tmp.SUFFIX`` (PID: the writing process), and
USD's own temporaries beside them ``.NAME.PID-XXXXXXXX.tmp.XXXXXX``. A process killed while
writing leaves them behind; :func:`sweep_temporaries` removes those of processes that are no
longer running, and the commands that write into a folder call it first.

Several files that belong together (a run's USD, picture and report) are written as one
:class:`OutputSet`: each to a temporary file first, then renamed onto its target in a fixed order
under a *manifest* (``NAME.manifest.json``: the files, their sha256, a run id, ``complete``) that
says at every moment which files form a complete set (see :func:`check_manifest`).

The guard that refuses outputs over the inputs (which needs the readers) is
:mod:`polypat.io.guard`.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import FormatError, PolypatError

__all__ = [
    "atomic_path",
    "atomic_write_text",
    "atomic_write_bytes",
    "check_writable",
    "temporary_path",
    "sweep_temporaries",
    "OutputSet",
    "ManifestStatus",
    "check_manifest",
    "recover_manifest",
    "prepare_folder",
    "FolderLock",
    "MANIFEST_FORMAT",
]


def _read_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _read_umask()


@contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path in the target's folder; rename it onto ``path`` on success.

    On any exception the temporary file is removed and ``path`` is untouched.
    ``suffix`` defaults to the target's ending (some writers, like USD, need it).
    """
    target = Path(path)
    tmp_path = temporary_path(target, suffix)
    try:
        yield tmp_path
        _publish(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def temporary_path(target, suffix: str | None = None) -> Path:
    """Create an empty temporary file beside ``target`` and return its path:
    ``.NAME.PID-XXXXXXXX.tmp.SUFFIX`` (``suffix`` defaults to the target's ending), a name
    :func:`sweep_temporaries` recognizes once the process ``PID`` has ended."""
    target = Path(target)
    suffix = target.suffix if suffix is None else suffix
    folder = target.parent or Path(".")
    try:
        limit = os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        limit = 255
    if len(os.fsencode(target.name)) > limit:
        raise FormatError(
            f"cannot write: the file name is longer than the {limit} bytes this folder allows",
            path=target,
        )
    # a long name is shortened in the temporary's (which must fit the same limit), not in the target's
    name = target.name if len(target.name) <= TEMP_NAME_CHARS else target.name[:TEMP_NAME_CHARS]
    try:
        fd, tmp = tempfile.mkstemp(
            prefix=f".{name}.{os.getpid()}-", suffix=f".tmp{suffix[:16]}", dir=folder
        )
    except OSError as exc:
        raise FormatError(f"cannot write: {exc.strerror or exc}", path=target) from exc
    os.close(fd)
    return Path(tmp)


#: the most characters of the target's name a temporary's name repeats
TEMP_NAME_CHARS = 120


def _publish(tmp_path: Path, target: Path) -> None:
    """Rename ``tmp_path`` onto ``target`` with the mode a plain open() would give (mkstemp's
    files are private, 0600). A symbolic link at ``target`` is replaced, not written through."""
    mode = (
        target.stat().st_mode & 0o7777
        if target.exists() and not target.is_symlink()
        else 0o666 & ~_UMASK
    )
    os.chmod(tmp_path, mode)
    os.replace(tmp_path, target)


def atomic_write_text(path, text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding=encoding)


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def check_writable(path) -> Path:
    """Fail early (before any work) if ``path`` cannot become a file: a missing or read-only
    folder, or an existing folder at that path. Raises :class:`~polypat.errors.FormatError`."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise FormatError("is a folder, not a file", path=path)
    if not parent.is_dir():
        raise FormatError("the folder does not exist", path=path)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise FormatError("the folder is not writable", path=path)
    return p


# --------------------------------------------------------------------------- stale temporaries
#: polypat's temporaries (``.NAME.PID-XXXXXXXX.tmp.SUFFIX``) and USD's beside them
#: (``.NAME.PID-XXXXXXXX.tmp.XXXXXX``): the PID is the writing process
_TEMP_PID = re.compile(r"^\..+\.(?P<pid>\d+)-[a-z0-9_]{8}\.tmp(\.[^/]*)?$")
#: temporaries of polypat versions that did not encode the PID (``.NAME.XXXXXXXX.tmp.SUFFIX``)
_TEMP_OLD = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp(\.[^./]*){0,2}$")
#: age past which a temporary without a PID is taken as left behind (seconds)
STALE_AGE = 3600.0


def _boot_time() -> float | None:
    try:
        with open("/proc/stat") as fh:
            for line in fh:
                if line.startswith("btime "):
                    return float(line.split()[1])
    except OSError:
        pass
    return None


def _process_start(pid: int) -> float | None:
    """When process ``pid`` started (seconds since the epoch), where the system says (Linux)."""
    boot = _boot_time()
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rpartition(")")[2].split()
        return None if boot is None else boot + int(fields[19]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def process_alive(pid: int) -> bool:
    """Whether a process ``pid`` runs (of any user)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OSError:
        return False
    return True


def _owner_gone(pid: int, mtime: float) -> bool:
    """The process that wrote a file last modified at ``mtime`` has ended: no process ``pid``, or
    one that started after the file was written (the PID was reused)."""
    if pid == os.getpid():
        return False
    if not process_alive(pid):
        return True
    start = _process_start(pid)
    return start is not None and start > mtime + 1.0


def sweep_temporaries(folder, *, now: float | None = None) -> list[Path]:
    """Remove the temporary files a killed writer left in ``folder`` (not in its subfolders).

    Only files named as polypat's own temporaries are considered: those with a PID
    (``.NAME.PID-XXXXXXXX.tmp...``, polypat's and USD's beside them) when that process has ended,
    those of older versions without one (``.NAME.XXXXXXXX.tmp.SUFFIX``) when older than
    :data:`STALE_AGE`. A file of a running process is never touched.

    Returns
    -------
    list of pathlib.Path
        The removed files.
    """
    folder = Path(folder)
    now = time.time() if now is None else now
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        if not e.name.startswith(".") or ".tmp" not in e.name:
            continue
        try:
            if not e.is_file(follow_symlinks=False):
                continue
            mtime = e.stat(follow_symlinks=False).st_mtime
        except OSError:
            continue
        m = _TEMP_PID.match(e.name)
        stale = (
            _owner_gone(int(m["pid"]), mtime)
            if m
            else bool(_TEMP_OLD.match(e.name)) and now - mtime > STALE_AGE
        )
        if stale:
            try:
                os.unlink(e.path)
                removed.append(Path(e.path))
            except OSError:
                pass
    return removed


# --------------------------------------------------------------------------- output sets
MANIFEST_FORMAT = "polypat-manifest/1"


def file_sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _key(path: Path, base: Path) -> str:
    """``path`` as the manifest names it: relative to the manifest's folder when inside it."""
    try:
        return path.resolve().relative_to(base.resolve()).as_posix()
    except ValueError:
        return str(path.resolve())


class OutputSet:
    """Write several files as one set, with a manifest saying which files belong together.

    Each output is written to a temporary file beside its target (:meth:`path`); :meth:`commit`
    then writes the manifest with ``complete: false`` and the pending renames, renames every
    temporary onto its target in the order the outputs were added, and rewrites the manifest with
    ``complete: true``. A process killed at any moment leaves either the old set (its manifest
    untouched), or a manifest naming the new set as incomplete whose pending renames
    :func:`recover_manifest` finishes; stray temporaries go with :func:`sweep_temporaries`.
    Leaving the ``with`` block by an exception removes the temporaries; the targets stay as
    they were.

    Parameters
    ----------
    manifest : path
        The manifest file to write (``NAME.manifest.json``).
    run_id : str, optional
        The id recorded in the manifest (default: a new random one).
    """

    def __init__(self, manifest, *, run_id: str | None = None):
        self.manifest = Path(manifest)
        self.run_id = run_id or uuid.uuid4().hex
        self._items: list[tuple[str, Path, Path]] = []  # (kind, target, temporary)
        self.committed = False

    def path(self, target, kind: str = "", suffix: str | None = None) -> Path:
        """A temporary path to write the output ``target`` to (created empty)."""
        target = Path(target)
        tmp = temporary_path(target, suffix)
        self._items.append((kind or target.name, target, tmp))
        return tmp

    def __enter__(self) -> "OutputSet":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if not self.committed:
            self.discard()

    def discard(self) -> None:
        """Remove the temporaries (the targets are left alone)."""
        for _, _, tmp in self._items:
            tmp.unlink(missing_ok=True)

    def _document(self, complete: bool, extra: dict) -> dict:
        base = self.manifest.parent
        files = {}
        for kind, target, tmp in self._items:
            src = target if complete else tmp
            files[_key(target, base)] = {
                "kind": kind,
                "sha256": file_sha256(src),
                "size": src.stat().st_size,
            }
        doc = {
            "format": MANIFEST_FORMAT,
            "run_id": self.run_id,
            "complete": complete,
            "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            **extra,
            "files": files,
        }
        if not complete:
            doc["pending"] = {_key(target, base): tmp.name for _, target, tmp in self._items}
        return doc

    def commit(self, **extra) -> dict:
        """Publish the set (see the class docs); ``extra`` keys go into the manifest. Returns it."""
        intent = self._document(False, extra)
        atomic_write_text(self.manifest, json.dumps(intent, indent=2) + "\n")
        for _, target, tmp in self._items:
            _publish(tmp, target)
        done = {k: v for k, v in intent.items() if k != "pending"}
        done["complete"] = True
        atomic_write_text(self.manifest, json.dumps(done, indent=2) + "\n")
        self.committed = True
        return done


@dataclass
class ManifestStatus:
    """What :func:`check_manifest` found.

    Attributes
    ----------
    complete : bool
        The manifest says the set is complete and every file it lists has its recorded sha256.
    run_id : str or None
    files : dict of str to pathlib.Path
        The listed files by kind.
    problems : list of str
        Why the set is not complete (empty when it is).
    """

    complete: bool
    run_id: str | None = None
    files: dict = field(default_factory=dict)
    problems: list = field(default_factory=list)


def _read_manifest(path: Path) -> dict | None:
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    ok = (
        isinstance(doc, dict)
        and doc.get("format") == MANIFEST_FORMAT
        and isinstance(doc.get("files"), dict)
    )
    return doc if ok else None


def _resolve(key: str, base: Path) -> Path:
    p = Path(key)
    return p if p.is_absolute() else base / p


def check_manifest(path) -> ManifestStatus:
    """Whether the manifest at ``path`` describes a complete set: it says ``complete: true`` and
    every file it lists exists with its recorded sha256."""
    path = Path(path)
    doc = _read_manifest(path)
    if doc is None:
        return ManifestStatus(False, problems=[f"{path.name}: missing or not a polypat manifest"])
    base = path.parent
    st = ManifestStatus(bool(doc.get("complete")), doc.get("run_id"))
    if not st.complete:
        st.problems.append(
            f"{path.name}: the set of run {st.run_id} is incomplete (interrupted while renaming)"
        )
    for key, info in doc["files"].items():
        p = _resolve(key, base)
        st.files[info.get("kind", key)] = p
        try:
            same = file_sha256(p) == info.get("sha256")
        except OSError:
            st.problems.append(f"{key}: missing")
            continue
        if not same:
            st.problems.append(f"{key}: not the file of run {st.run_id} (its sha256 differs)")
    st.complete = not st.problems
    return st


def recover_manifest(path) -> ManifestStatus:
    """Finish the renames of an interrupted :meth:`OutputSet.commit`: when the manifest at ``path``
    says incomplete, its writer has ended, and every listed file is either in place with its sha256
    or still waiting in its temporary, rename the waiting ones and mark the set complete. Returns
    the set's status."""
    path = Path(path)
    doc = _read_manifest(path)
    if doc is None or doc.get("complete"):
        return check_manifest(path)
    base = path.parent
    pending = doc.get("pending", {})
    for (
        name
    ) in pending.values():  # a writer still at work (another process's commit): leave it alone
        m = _TEMP_PID.match(str(name))
        if m and int(m["pid"]) != os.getpid() and process_alive(int(m["pid"])):
            return check_manifest(path)
    moves = []
    for key, info in doc["files"].items():
        target = _resolve(key, base)
        tmp = target.parent / str(pending.get(key, ""))
        try:
            if target.exists() and file_sha256(target) == info.get("sha256"):
                continue
            if tmp.name and tmp.is_file() and file_sha256(tmp) == info.get("sha256"):
                moves.append((tmp, target))
                continue
        except OSError:
            pass
        return check_manifest(path)  # a file of the new set is lost: the set stays incomplete
    for tmp, target in moves:
        _publish(tmp, target)
    doc.pop("pending", None)
    doc["complete"] = True
    atomic_write_text(path, json.dumps(doc, indent=2) + "\n")
    return check_manifest(path)


def prepare_folder(folder) -> list[str]:
    """Before a command writes into ``folder``: finish the interrupted output sets of its
    manifests (``*.manifest.json``), then sweep stale temporaries. Returns notes for the user."""
    folder = Path(folder)
    notes = []
    try:
        manifests = sorted(folder.glob("*.manifest.json"))
    except OSError:
        manifests = []
    for m in manifests:
        doc = _read_manifest(m)
        if doc is not None and not doc.get("complete"):
            st = recover_manifest(m)
            notes.append(
                f"{m}: {'finished the interrupted output set of run ' + str(st.run_id) if st.complete else '; '.join(st.problems)}"
            )
    removed = sweep_temporaries(folder)
    if removed:
        notes.append(f"{folder}: removed {len(removed)} temporary file(s) left by ended processes")
    return notes


# --------------------------------------------------------------------------- folder lock
class FolderLock:
    """An exclusive lock on a folder for one process: the file ``FOLDER/.polypat.lock`` holding
    the owner's PID, locked with ``fcntl.flock`` (released by the system when the owner ends, so a
    lock file of a dead process is simply taken over; :attr:`stale_owner` then names it; a clean
    release empties the file). Where
    ``fcntl`` is missing (Windows) the file is created exclusively and a lock file whose PID no
    longer runs is taken over.

    Raises :class:`~polypat.errors.PolypatError` (one line, naming the folder and the owner's PID)
    when another process holds it.
    """

    NAME = ".polypat.lock"

    def __init__(self, folder, what: str = "polypat"):
        self.folder = Path(folder)
        self.path = self.folder / self.NAME
        self.what = what
        self.stale_owner: int | None = None
        self._fd: int | None = None

    def _owner(self) -> int | None:
        try:
            return int(self.path.read_text().split()[0])
        except (OSError, ValueError, IndexError):
            return None

    def acquire(self) -> "FolderLock":
        try:
            import fcntl  # lazy: POSIX only
        except ImportError:  # pragma: no cover - Windows
            fcntl = None
        if fcntl is None:  # pragma: no cover - Windows
            owner = self._owner()
            if owner is not None and owner != os.getpid() and process_alive(owner):
                raise PolypatError(
                    f"{self.what} is already running in this folder (pid {owner}); "
                    "wait for it to end or use another output folder",
                    path=self.folder,
                )
            self.stale_owner = owner
            self.path.write_text(f"{os.getpid()}\n")
            return self
        try:  # (never through a link planted there)
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
        except OSError as exc:
            why = "it is a symbolic link" if self.path.is_symlink() else exc.strerror or str(exc)
            raise PolypatError(
                f"cannot lock the folder through {self.NAME}: {why}", path=self.folder
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            owner = self._owner()
            raise PolypatError(
                f"{self.what} is already running in this folder"
                f"{f' (pid {owner})' if owner else ''}; wait for it to end or use another "
                "output folder",
                path=self.folder,
            ) from None
        previous = os.read(fd, 64).decode("ascii", "replace").split()
        if previous and previous[0].isdigit() and int(previous[0]) != os.getpid():
            self.stale_owner = int(previous[0])  # it ended without removing its lock file
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            # the file stays (unlinking it would let two later processes lock two different files):
            # emptied, it says that its last owner ended cleanly
            try:
                os.ftruncate(self._fd, 0)
            except OSError:
                pass
            os.close(self._fd)  # closing releases the flock
            self._fd = None
        elif self._owner() == os.getpid():  # pragma: no cover - Windows
            self.path.unlink(missing_ok=True)

    def __enter__(self) -> "FolderLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
