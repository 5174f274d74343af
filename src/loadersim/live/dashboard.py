"""The live dashboard: the run's status to a browser over a WebSocket, the operator's
buttons back to the loop (``loadersim live --dashboard``, docs/live.md).

One port on the loopback address (unless allowed otherwise) serves ``GET /`` (the page,
self-contained) and the WebSocket ``/ws``: every status snapshot of the loop as JSON
(:data:`loadersim.live.settings.STATUS_HZ` a second) and, from the page, commands
``{"cmd": "start" | "fade" | "estop" | "reset"}``, handed to
:meth:`loadersim.live.loop.LiveLoop.command` (the supervisor acts on them at its next
cycle). The server runs in threads of its own (the ``websockets`` package's threading
server): the loop only swaps in the newest snapshot and never waits for a browser; a
slow browser misses snapshots, it does not delay them.
"""

from __future__ import annotations

import json
import threading
from importlib import resources

from .addresses import check_loopback
from .outputs import Snapshots, status_json

__all__ = ["DashboardServer", "dashboard_page"]


def dashboard_page(viewer: str | None = None) -> bytes:
    """The page: the dashboard's panel (its style and script inside) in ``viewer`` (the
    HTML of a viewer page, :func:`loadersim.output.view.render_view`, whose 3D scene the
    panel feeds), before its ``</body>``; without one, in a bare page."""
    panel = resources.files(__package__).joinpath("dashboard_panel.html").read_text("utf-8")
    if viewer is None:
        viewer = "<!DOCTYPE html><html><head><meta charset='utf-8'><title>loadersim live</title>"
        viewer += "</head><body></body></html>"
    head, sep, tail = viewer.rpartition("</body>")
    if not sep:
        raise ValueError("the viewer page has no </body>")
    return (head + panel + sep + tail).encode("utf-8")


class DashboardServer:
    """The dashboard on (host, port) (port 0: a free one, see :attr:`address`).

    Parameters
    ----------
    on_command : callable
        Called (in a server thread) with each command's name; it must be thread-safe
        (:meth:`LiveLoop.command` is). Unknown commands are answered with an error
        message and counted, not passed on.
    page : bytes, optional
        The page served at ``/`` (default :func:`dashboard_page`).
    scene : callable, optional
        ``scene(status) -> dict`` of extra fields for each snapshot sent (the 3D view's
        joint positions), computed in the server's thread, not the loop's.
    """

    def __init__(self, host="127.0.0.1", port=0, *, on_command, page=None, scene=None,
                 allow_remote=False):  # fmt: skip
        from websockets.datastructures import Headers
        from websockets.http11 import Response
        from websockets.sync.server import serve

        check_loopback(host, f"--dashboard {host}:{port}", allow_remote)
        self._response, self._headers = Response, Headers
        self._page = dashboard_page() if page is None else page
        self._on_command, self._scene = on_command, scene
        self.snapshots = Snapshots()
        self.publish = self.snapshots.publish  # the loop's: no encoding, no copy
        self.rejected_commands = 0
        self.server = serve(self._handler, host, port, process_request=self._http)
        self.address = self.server.socket.getsockname()[:2]
        self._thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self._thread.start()

    def _http(self, connection, request):
        if request.path == "/ws":
            return None  # the WebSocket handshake goes on
        if request.path in ("/", "/index.html"):
            headers = self._headers(
                [("Content-Type", "text/html; charset=utf-8"),
                 ("Content-Length", str(len(self._page)))]
            )  # fmt: skip
            return self._response(200, "OK", headers, self._page)
        if request.path == "/favicon.ico":  # asked for by every browser: none, no error
            return self._response(204, "No Content", self._headers([("Content-Length", "0")]), b"")
        return connection.respond(404, "GET / or the WebSocket /ws\n")

    def _handler(self, ws) -> None:
        reader = threading.Thread(target=self._commands, args=(ws,), daemon=True)
        reader.start()
        seen = -1
        try:
            while not self.snapshots.closed:
                seen, status = self.snapshots.newer(seen, 0.5)
                if status:
                    extra = self._scene(status) if self._scene else {}
                    ws.send(status_json({**status, **extra}).decode())
        except Exception:  # the browser went away: nothing to do for the loop
            return

    def _commands(self, ws) -> None:
        try:
            for message in ws:
                try:
                    name = json.loads(message)["cmd"]
                    self._on_command(name)
                    ws.send(json.dumps({"ack": name}))
                except Exception as exc:  # a bad message: say so, count it, go on
                    self.rejected_commands += 1
                    ws.send(json.dumps({"error": str(exc)}))
        except Exception:
            return

    def close(self) -> None:
        self.snapshots.close()
        self.server.shutdown()
