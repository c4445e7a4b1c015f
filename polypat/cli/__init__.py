"""The ``polypat`` command line: a thin layer over the Python API.

Each subcommand lives in its own module in this package and exposes
``register(subparsers)`` which adds its parser and sets ``func(args) -> int``.
User errors (:class:`~polypat.errors.PolypatError`) print one line and exit 2;
anything else is a bug: one line and exit 3. ``--verbose`` shows the traceback.
``optimize --strict`` and ``run --strict`` exit 4 when the optimization did not converge.
Ctrl-C exits 130 and SIGTERM 143, both after the same clean-up (temporary files of
unfinished writes removed, a batch's summary written and its worker processes stopped).
Every command prints its result (summary, "wrote ...") on stdout, progress, warnings and
notes on stderr; with ``--json`` stdout holds the JSON document alone.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import os
import signal
import sys
import threading
import time
import traceback
import warnings

import numpy as np

from .. import registry
from .._version import __version__
from ..errors import PolypatError
from ..io import assume_units, load, load_reference
from ..io.frame import UNITS
from ..jsonutil import to_jsonable

#: subcommand modules, in the order ``--help`` lists them
COMMANDS = [
    "info",
    "convert",
    "surface",
    "base",
    "pattern",
    "strips",
    "symmetry",
    "analyze",
    "metrics",
    "optimize",
    "panels",
    "check",
    "plugins",
    "render",
    "view",
    "run",
    "batch",
    "sample",
    "cache",
]

EPILOG = """\
pipeline:  reference surface + base mesh -> pattern -> strips + symmetries -> optimize -> planar pattern
Run 'polypat COMMAND --help' for a command's options. Docs: README.md."""


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="polypat",
        description="Polyhedral patterns: planar-faced semi-regular tilings on freeform surfaces.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"polypat {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="show details and tracebacks")
    parser.add_argument(
        "--usd-confine",
        action="store_true",
        help="open only files in a USD input's own folder: a reference, payload or sublayer "
        "elsewhere is an error (also POLYPAT_USD_CONFINE=1)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name == f"{__name__}.{name}":
                continue  # a command whose module is not written yet
            raise
        module.register(sub)
    parser.commands = sub.choices  # name -> the command's parser, for its own usage errors
    return parser


class _Parser(argparse.ArgumentParser):
    """argparse, and with ``--json`` a usage error is also a JSON object on stdout (scripts read it)."""

    def error(self, message):
        argv = sys.argv[1:] if _Parser.argv is None else _Parser.argv
        if "--json" in argv:
            _print_json_error(f"{self.prog}: {message}", 2)
        super().error(message)

    argv = None


class Terminated(KeyboardInterrupt):
    """Raised by SIGTERM in the command's main thread, so that it unwinds like Ctrl-C."""


#: how long an interrupted import is given before the signal is delivered again (seconds)
_IMPORT_GRACE = 0.02
#: how long a signal is held back for imports at most (seconds): past this it is delivered inside
#: the import (a hang would be worse than the rare abort an unwound import can cause)
_IMPORT_MAX_DEFER = 5.0
_deferred_since: float | None = None


def _in_import(frame) -> bool:
    """Whether ``frame`` (or a caller of it) is the import machinery's."""
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def _raise_terminated(signum, frame):
    """SIGTERM / SIGINT handler: raise :class:`Terminated` (SIGTERM) or KeyboardInterrupt (Ctrl-C)
    -- but not inside an import. An import unwound half-way leaves a native extension's types
    registered, and importing it again aborts the process (nanobind, libigl: SIGABRT instead of
    the clean-up; seen once in CI); the signal is delivered again just after, and inside the import
    once it has been held back for ``_IMPORT_MAX_DEFER`` seconds."""
    global _deferred_since
    now = time.monotonic()
    if _in_import(frame) and (_deferred_since is None or now - _deferred_since < _IMPORT_MAX_DEFER):
        if _deferred_since is None:
            _deferred_since = now
        threading.Timer(_IMPORT_GRACE, os.kill, (os.getpid(), signum)).start()
        return
    _deferred_since = None
    _watchdog.raised_at = time.monotonic()
    raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


class _Watchdog:
    """Makes sure a SIGTERM / Ctrl-C the process received ends the command.

    Python's C-level handler writes each signal to the wakeup fd (:func:`signal.set_wakeup_fd`)
    before the Python handler runs in the main thread. A thread reads it: if the command is still
    running ``first`` seconds later and the Python handler has not raised for it, or ``again``
    seconds later although it has (the exception was swallowed), the signal is delivered again.
    Seen in CI, about 1 in 6 runs under load: a batch received SIGTERM during its optimizer loop and
    ran on (the test's faulthandler dump 20 s later: the main thread in the solver, no other thread)."""

    first, again = 4.0, 12.0

    def __init__(self):
        self.raised_at = float("-inf")  # when the Python handler last raised
        self.done = threading.Event()
        self._fds = None
        self._previous = -1

    def start(self) -> None:
        r, w = os.pipe()
        os.set_blocking(w, False)
        try:
            self._previous = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
        except ValueError:  # not the main thread
            os.close(r)
            os.close(w)
            return
        self._fds = (r, w)
        self.raised_at = float("-inf")
        self.done.clear()
        threading.Thread(
            target=self._watch, args=(r,), name="polypat-signal-watchdog", daemon=True
        ).start()

    def stop(self) -> None:
        if self._fds is None:
            return
        self.done.set()
        signal.set_wakeup_fd(self._previous)
        os.close(self._fds[1])  # the reader gets EOF and ends (it closes its end)
        self._fds = None

    def _watch(self, r: int) -> None:
        try:
            while True:
                data = os.read(r, 64)
                if not data:
                    return
                for signum in data:
                    if signum not in (signal.SIGTERM, signal.SIGINT):
                        continue
                    received = time.monotonic()  # (the Python handler may have run just before)
                    if self.done.wait(self.first):
                        return
                    if self.raised_at > received - 1.0 and self.done.wait(self.again - self.first):
                        return
                    os.kill(os.getpid(), signum)  # (its wakeup byte brings us back here)
        except OSError:
            return
        finally:
            try:
                os.close(r)
            except OSError:
                pass


_watchdog = _Watchdog()


class _LowerLevelFormatter(logging.Formatter):
    """``polypat: warning: ...`` for logged warnings too, as the commands print their own."""

    def format(self, record: logging.LogRecord) -> str:
        from .._spelling import cli_record

        record = cli_record(record)  # options named as flags (the API's record names keywords)
        record.levelname = record.levelname.lower()
        return super().format(record)


def main(argv=None) -> int:
    """Entry point of the ``polypat`` command. Returns the exit code."""
    in_main = threading.current_thread() is threading.main_thread()
    previous = {}
    if in_main:
        previous[signal.SIGTERM] = signal.signal(signal.SIGTERM, _raise_terminated)
        if (
            signal.getsignal(signal.SIGINT) is signal.default_int_handler
        ):  # not where Ctrl-C is ignored
            previous[signal.SIGINT] = signal.signal(signal.SIGINT, _raise_terminated)
        _watchdog.start()
    try:
        return _main(argv)
    finally:
        if in_main:
            _watchdog.stop()
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _main(argv) -> int:
    parser = build_parser()
    _Parser.argv = None if argv is None else [str(a) for a in argv]
    args, unknown = parser.parse_known_args(argv)
    if unknown:  # named by the command's parser: its usage line, not the list of commands
        parser.commands.get(getattr(args, "command", None), parser).error(
            f"unrecognized arguments: {' '.join(unknown)}"
        )
    handler = logging.StreamHandler()
    handler.setFormatter(_LowerLevelFormatter("polypat: %(levelname)s: %(message)s"))
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, handlers=[handler])
    if not args.verbose:  # broken plugins get one summary line at the end instead
        logging.getLogger("polypat.registry").setLevel(logging.ERROR)
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    confine_before = os.environ.get(_USD_CONFINE_ENV)
    if getattr(args, "usd_confine", False):
        os.environ[_USD_CONFINE_ENV] = (
            "1"  # (the environment: batch workers in other processes see it too)
        )
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            return int(args.func(args) or 0)
    except PolypatError as exc:
        if args.verbose:
            traceback.print_exc()
        print(f"polypat: error: {exc.cli}", file=sys.stderr)
        _json_error(args, exc, 2)
        return 2
    except KeyboardInterrupt as exc:
        terminated = isinstance(exc, Terminated)
        print(f"polypat: {'terminated' if terminated else 'interrupted'}", file=sys.stderr)
        return 143 if terminated else 130
    except BrokenPipeError:
        return 0
    except Exception as exc:  # a bug: one line, the traceback with --verbose
        if args.verbose:
            traceback.print_exc()
        print(
            f"polypat: internal error: {type(exc).__name__}: {exc} "
            f"(run 'polypat --verbose {getattr(args, 'command', None) or '<command>'} ...' for details)",
            file=sys.stderr,
        )
        _json_error(args, exc, 3)
        return 3
    finally:
        if getattr(args, "usd_confine", False):
            if confine_before is None:
                os.environ.pop(_USD_CONFINE_ENV, None)
            else:
                os.environ[_USD_CONFINE_ENV] = confine_before
        _warn_broken_plugins()


_USD_CONFINE_ENV = (
    "POLYPAT_USD_CONFINE"  # (polypat.io.usd.CONFINE_ENV: not imported, pxr is slow to load)
)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Python warnings (numpy's RuntimeWarnings from extreme or invalid numbers, libraries'
    deprecations) as one ``polypat: warning:`` line, without the source file and line."""
    text = " ".join(str(message).split())[:300]
    if issubclass(category, RuntimeWarning):
        text = f"numerical trouble: {text} (extreme or invalid numbers in an input?)"
    else:
        text = f"{category.__name__}: {text}"
    print(f"polypat: warning: {text}", file=sys.stderr)


def _json_error(args, exc: BaseException, code: int) -> None:
    """With ``--json``, scripts read stdout: the error goes there too."""
    if getattr(args, "json", False):
        _print_json_error(
            exc.cli
            if isinstance(exc, PolypatError)
            else f"internal error: {type(exc).__name__}: {exc}",
            code,
        )


def _print_json_error(message: str, code: int) -> None:
    """``{"error": message, "exit_code": code}`` on stdout."""
    print(json.dumps({"error": message, "exit_code": code}))


def _warn_broken_plugins() -> None:
    """One stderr line if the plugin registry was built and some plugins failed to load, and one
    if ``POLYPAT_BLOCK_PLUGINS`` blocked some of polypat's built-in plugins."""
    reg = registry._REGISTRY
    if reg is None:
        return
    if reg.broken:
        names = ", ".join(b.name for b in reg.broken)
        print(
            f"polypat: warning: {len(reg.broken)} plugin(s) not loaded ({names}); "
            "see 'polypat plugins'",
            file=sys.stderr,
        )
    if reg.blocked_builtins:
        print(f"polypat: warning: {reg.blocked_builtins_message()}", file=sys.stderr)


def print_json(obj) -> None:
    """Write ``obj`` as JSON to stdout (for ``--json`` options)."""
    json.dump(obj, sys.stdout, indent=2, sort_keys=False, default=_json_default)
    sys.stdout.write("\n")


def _json_default(o):
    value = to_jsonable(o)
    if value is o:
        raise TypeError(f"not JSON serializable: {type(o).__name__}")
    return value


def add_name_option(parser: argparse.ArgumentParser, what: str) -> None:
    """``--name PRIM``: which mesh of a multi-mesh ``what`` file (required when it holds several)."""
    parser.add_argument(
        "--name",
        metavar="PRIM",
        help=f"which mesh of a multi-mesh {what} file (USD prim path or name, OBJ object "
        "name); needed when it holds several",
    )


def add_reference_options(
    parser: argparse.ArgumentParser, help: str, *, required: bool = False
) -> None:
    """``--reference REF`` and ``--reference-name PRIM`` (which mesh of a multi-mesh REF file)."""
    parser.add_argument(
        "--reference",
        required=required,
        metavar="REF",
        help=f"{help}; a mesh file or a built-in surface name (e.g. roof)",
    )
    parser.add_argument(
        "--reference-name",
        metavar="PRIM",
        help="which mesh of a multi-mesh REF file (USD prim path or name); needed when it "
        "holds several",
    )


log = logging.getLogger("polypat.cli")

#: a unitless input (OBJ, PLY, OFF, STL) larger than this, read as metres, is probably in millimetres
IMPLAUSIBLE_METRES = 2000.0


def load_input(path, args, *, repair: bool = False):
    """The mesh of the command's input file ``path``, chosen by ``--name`` (in ``--units`` where given)."""
    mesh = load(
        path,
        getattr(args, "name", None),
        option="--name",
        repair=repair,
        up_axis=getattr(args, "up_axis", None),
    )
    units = getattr(args, "units", None)
    if (
        units is None
        and "meters_per_unit" not in mesh.metadata
        and hasattr(args, "units")
        and mesh.n_vertices
    ):
        size = float(np.ptp(mesh.vertices, axis=0).max())
        if (
            size > IMPLAUSIBLE_METRES
        ):  # a millimetre export read as metres: its USD results would say so
            log.warning(
                "%s: %.0f units across and no units recorded: read as metres (%.3g km); give --units mm "
                "(or cm, in, ft) if they are not",
                path,
                size,
                size / 1000,
            )
    return assume_units(mesh, units, path)


def add_units_option(parser: argparse.ArgumentParser, what: str) -> None:
    """``--units U`` and ``--up-axis AXIS``: the frame of input files that carry none (units of the
    ``what`` file, written into USD outputs; up axis of every axis-less input, reference included)."""
    parser.add_argument(
        "--units",
        choices=list(UNITS),
        metavar="U",
        help=f"units of the {what} file where it carries none (OBJ, PLY, OFF, STL): {', '.join(UNITS)}; "
        "USD outputs then say so (metersPerUnit), else they say metres",
    )
    add_up_axis_option(parser)


def add_up_axis_option(parser: argparse.ArgumentParser) -> None:
    """``--up-axis AXIS``: the up axis of every input file that carries none (reference included)."""
    parser.add_argument(
        "--up-axis",
        choices=["z", "y"],
        type=str.lower,
        metavar="AXIS",
        help="up axis of the input files that carry none (OBJ, PLY, OFF, STL): z (default) "
        "or y (Maya, Houdini, Blender exports); y: USD outputs are Y-up stages and "
        "OBJ/PLY/OFF/STL outputs stay in the Y-up coordinates",
    )


def load_reference_input(args):
    """The ``--reference`` surface (chosen by ``--reference-name``), or None without ``--reference``."""
    if not args.reference:
        return None
    return load_reference(
        args.reference,
        args.reference_name,
        option="--reference-name",
        up_axis=getattr(args, "up_axis", None),
    )


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print machine-readable JSON to stdout")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
