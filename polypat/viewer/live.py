"""The viewer served live during an optimization (``polypat optimize --watch``).

:class:`LiveViewer` serves the viewer page of the input pattern on a loopback port and streams
every iterate to the pages that opened it, as server-sent events: the vertex positions (float32,
relative to the page's centre) and the planarity colours, then a last event with the result. The
server runs in a daemon thread, takes at most :data:`MAX_CLIENTS` pages at a time, sends each page
only the newest iterate when it falls behind, and is closed (its port released) when the run ends,
also on Ctrl-C. A page keeps the last iterate it got after the server is gone.
"""

from __future__ import annotations

import base64
import errno
import json
import os
import socket
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np

from ..errors import PolypatError
from ..mesh import PolyMesh
from ..metrics import planarity
from ..render import PLANARITY_TOLERANCE, face_colors
from . import _Buffers, page

__all__ = ["LiveViewer", "Watch", "MAX_CLIENTS"]

#: pages served at once; more get HTTP 503
MAX_CLIENTS = 16
#: seconds between keep-alive comments on an idle event stream
KEEPALIVE = 5.0


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    # a port whose last run's connections linger in TIME_WAIT can be taken again at once; a port
    # with a live listener still cannot on POSIX (on Windows the flag would let a second server
    # steal it, so it stays off there)
    allow_reuse_address = os.name != "nt"


class LiveViewer:
    """Serve the viewer of ``mesh`` on ``host:port`` and stream iterates to it.

    Parameters
    ----------
    mesh : PolyMesh
        The pattern being optimized (its topology stays; only vertices change).
    reference : optional
        Shown ghosted, as in :func:`polypat.viewer.view`.
    port : int
        0 (default): a free port. A port in use is a :class:`~polypat.errors.PolypatError`.
    host : str
        Loopback only by default.

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(
        self,
        mesh: PolyMesh,
        *,
        reference=None,
        port: int = 0,
        host: str = "127.0.0.1",
        title: str | None = None,
    ):
        if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
            raise PolypatError(f"--watch port must be a number from 0 to 65535, got {port!r}")
        self.mesh = mesh
        self._offset = None
        pg = page(
            mesh,
            reference=reference,
            title=title or f"{mesh.name or 'pattern'} (live)",
            live_events="/events",
        )
        self._offset = np.asarray(pg.header["offset"], dtype=np.float64)
        self._vrange = next(m for m in pg.header["modes"] if m["key"] == "planarity")
        self._html = pg.html.encode("utf-8")
        self._cond = threading.Condition()
        self._frame: tuple[int, bytes] | None = None  # (sequence number, SSE message)
        self._seq = 0
        self._closed = False
        self._clients = 0
        self.iterations_sent = 0
        handler = self._handler()
        try:
            self._server = _Server((host, port), handler)
        except OSError as exc:
            if exc.errno in (errno.EADDRINUSE, errno.EACCES):
                raise PolypatError(
                    f"cannot serve the live viewer on {host}:{port}: the port is in use "
                    "(choose another with --watch-port, or 0 for a free one)"
                ) from None
            raise PolypatError(
                f"cannot serve the live viewer on {host}:{port}: {exc.strerror or exc}"
            ) from None
        self.host, self.port = self._server.server_address[:2]
        self._thread = threading.Thread(
            target=self._server.serve_forever,
            kwargs={"poll_interval": 0.1},
            name="polypat-live-viewer",
            daemon=True,
        )
        self._thread.start()

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    def wait_for_viewer(self, timeout: float) -> bool:
        """Block until a page has opened the event stream, or ``timeout`` seconds; True if one has."""
        deadline = time.monotonic() + max(0.0, float(timeout))
        with self._cond:
            while self._clients == 0:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(timeout=min(left, 0.1))
        return True

    # ------------------------------------------------------------------ publishing
    def _message(
        self, vertices, iteration: int, planarity_max: float, final: bool, message: str = ""
    ) -> bytes:
        V = np.asarray(vertices, dtype=np.float64)
        buf = _Buffers()
        buf.add("positions", V - self._offset, "f32")
        mesh = self.mesh.with_vertices(V)
        values = planarity(mesh)
        # iterates share the first page's scale (the pattern darkens as it settles); the result gets
        # its own, so that the page left after the run shows where its remaining hot panels are
        lo, hi = self._vrange["vmin"], self._vrange["vmax"]
        if final:
            finite = values[np.isfinite(values)]
            hi = max(float(finite.max()) if finite.size else 0.0, PLANARITY_TOLERANCE)
        colors, _ = face_colors(mesh, values=values, vmin=lo, vmax=hi)
        buf.add("color_planarity", colors, "u8")
        msg = {
            "iteration": int(iteration),
            "planarity_max": float(planarity_max),
            "final": bool(final),
            "message": message,
            "planarity_range": [lo, hi],
            "buffers": buf.spec,
            "data": base64.b64encode(b"".join(buf.parts)).decode(),
        }
        return b"data: " + json.dumps(msg, allow_nan=False).encode() + b"\n\n"

    def publish(self, vertices, *, iteration: int, planarity_max: float) -> None:
        """Send an iterate (user-frame vertex positions) to every open page."""
        self._post(self._message(vertices, iteration, planarity_max, False))
        self.iterations_sent += 1

    def finish(self, vertices, *, iteration: int, planarity_max: float, message: str = "") -> None:
        """Send the result; pages close their stream after it."""
        self._post(self._message(vertices, iteration, planarity_max, True, message))

    def callback(self, info: dict):
        """An ``optimize(callback=...)`` that publishes each iterate (``info['vertices']``)."""
        V = info.get("vertices")
        if V is not None:
            self.publish(
                V,
                iteration=info.get("iteration", self._seq),
                planarity_max=info.get("planarity_max", np.nan),
            )
        return None

    def _post(self, data: bytes) -> None:
        with self._cond:
            self._seq += 1
            self._frame = (self._seq, data)
            self._cond.notify_all()

    # ------------------------------------------------------------------ serving
    def _handler(self):
        live = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args):  # quiet: the run's own progress is on stderr
                pass

            def do_GET(self):
                path = self.path.split("?", 1)[0]
                if path in ("/", "/index.html"):
                    self._send(200, "text/html; charset=utf-8", live._html)
                elif path == "/events":
                    self._events()
                elif path == "/favicon.ico":
                    self._send(204, "image/x-icon", b"")
                else:
                    self._send(404, "text/plain", b"not found")

            def _send(self, code, ctype, body):
                self.send_response(code)
                self.send_header("Content-Type", ctype)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def _events(self):
                with live._cond:
                    if live._clients >= MAX_CLIENTS:
                        busy = True
                    else:
                        busy = False
                        live._clients += 1
                        live._cond.notify_all()
                if busy:
                    self._send(503, "text/plain", b"too many viewers")
                    return
                try:
                    self.send_response(200)
                    self.send_header("Content-Type", "text/event-stream")
                    self.send_header("Cache-Control", "no-store")
                    self.send_header("Connection", "close")
                    self.end_headers()
                    seen = 0
                    while True:
                        with live._cond:
                            if live._frame is None or live._frame[0] == seen:
                                live._cond.wait(timeout=KEEPALIVE)
                            frame, closed = live._frame, live._closed
                        if frame is not None and frame[0] != seen:
                            seen = frame[0]
                            self.wfile.write(frame[1])
                            self.wfile.flush()
                            if (
                                b'"final": true' in frame[1][:200]
                                or b'"final":true' in frame[1][:200]
                            ):
                                break
                        elif closed:
                            break
                        else:
                            self.wfile.write(b": keep-alive\n\n")
                            self.wfile.flush()
                except (BrokenPipeError, ConnectionResetError, socket.timeout, OSError):
                    pass
                finally:
                    with live._cond:
                        live._clients -= 1
                    self.close_connection = True

        return Handler

    def close(self) -> None:
        """Stop serving and release the port (pages keep what they have)."""
        with self._cond:
            if self._closed:
                return
            self._closed = True
            self._cond.notify_all()
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=5)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


class Watch:
    """An optimization's observer that serves a :class:`LiveViewer` (``--watch`` of optimize and run).

    :meth:`start` opens the server when the optimization starts (and says where, through
    ``announce``), :meth:`callback` publishes each iterate, :meth:`finish` the result, and
    :meth:`close` releases the port; ``wait`` seconds are given to a page to connect first.
    """

    def __init__(self, *, port: int = 0, wait: float = 0.0, announce=None):
        self.port, self.wait = port, float(wait)
        self.announce = announce or (lambda url: None)
        self.live: LiveViewer | None = None

    def start(self, mesh: PolyMesh, reference=None) -> None:
        self.close()
        self.live = LiveViewer(mesh, reference=reference, port=self.port)
        self.announce(self.live.url)
        if self.wait > 0:
            self.live.wait_for_viewer(self.wait)

    def callback(self, info: dict):
        return None if self.live is None else self.live.callback(info)

    def finish(self, result) -> None:
        if self.live is not None:
            self.live.finish(
                result.mesh.vertices,
                iteration=result.iterations,
                planarity_max=float(np.max(result.metrics.planarity, initial=0.0)),
                message=result.message,
            )

    def close(self) -> None:
        if self.live is not None:
            self.live.close()
            self.live = None
