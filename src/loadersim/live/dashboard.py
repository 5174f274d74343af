"""The live dashboard: the run's status to a browser over a WebSocket, the operator's
buttons and driving controls back to the loop (``loadersim live --dashboard``, docs/live.md).

One port on the loopback address (unless allowed otherwise) serves ``GET /`` (the page,
self-contained) and the WebSocket ``/ws``: every status snapshot of the loop as JSON
(:data:`loadersim.live.settings.STATUS_HZ` a second) and, from the page, commands
``{"cmd": "start" | "fade" | "estop" | "reset"}``, handed to
:meth:`loadersim.live.loop.LiveLoop.command` (the supervisor acts on them at its next
cycle), and the driver's controls ``{"control": {"accelerator": a, "brake": b,
"steering": s, "direction": d}}``, checked (:func:`check_control`) and handed to the
source's ``set_controls`` (a driven source: ``--source loader``). The server runs in
threads of its own (the ``websockets`` package's threading server): the loop only swaps
in the newest snapshot and never waits for a browser; a slow browser misses snapshots,
it does not delay them.
"""

from __future__ import annotations

import json
import math
import threading
from importlib import resources

from .addresses import check_loopback
from .outputs import Snapshots, status_json

__all__ = ["CONTROL_RANGES", "DashboardServer", "check_control", "dashboard_page"]

#: The driver's controls in a control message and their ranges: pedals 0..1, steering
#: -1 (full right) .. 1 (full left), direction 1 forward, 0 neutral, -1 reverse.
CONTROL_RANGES = {
    "accelerator": (0.0, 1.0),
    "brake": (0.0, 1.0),
    "steering": (-1.0, 1.0),
    "direction": (-1, 1),
}
#: The WebSocket of the page's control sender (a worker): messages as on ``/ws``, no
#: snapshots sent.
CONTROLS_PATH = "/ws/controls"
#: The answer to a control message when the source takes none (the page shows it once).
NO_CONTROLS = "this source takes no controls"


def check_control(control) -> tuple[float, float, float, int]:
    """The controls of a control message as ``(accelerator, brake, steering, direction)``.

    Parameters
    ----------
    control : dict
        ``{"accelerator": a, "brake": b, "steering": s, "direction": d}``: exactly these
        keys; a, b in [0, 1], s in [-1, 1] (finite numbers, not booleans), d one of the
        whole numbers -1, 0, 1.

    Raises
    ------
    ValueError
        Naming the first control that is missing, unknown or out of range.
    """
    if not isinstance(control, dict):
        raise ValueError("control: give an object with " + ", ".join(CONTROL_RANGES))
    unknown = sorted(set(control) - set(CONTROL_RANGES))
    if unknown:
        raise ValueError(f"control: unknown key {unknown[0]!r}: give " + ", ".join(CONTROL_RANGES))
    vals = []
    for name, (lo, hi) in CONTROL_RANGES.items():
        if name not in control:
            raise ValueError(f"control: {name} is missing")
        v = control[name]
        number = isinstance(v, (int, float)) and not isinstance(v, bool)
        if name == "direction":
            ok = number and v in (-1, 0, 1)
            want = "one of -1, 0, 1"
        else:
            ok = number and math.isfinite(v) and lo <= v <= hi
            want = f"a number in {lo:g}..{hi:g}"
        if not ok:
            raise ValueError(f"control: {name} = {json.dumps(v)}: give {want}")
        vals.append(int(v) if name == "direction" else float(v))
    return vals[0], vals[1], vals[2], vals[3]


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
        message and counted (:attr:`rejected_commands`), not passed on.
    on_control : callable, optional
        ``on_control(accelerator, brake, steering, direction)``, called (in a server
        thread) with each valid control message; it must be thread-safe (a driven
        source's ``set_controls`` is). Invalid ones (:func:`check_control`) are answered
        with an error and counted (:attr:`rejected_controls`), not passed on; without
        ``on_control`` (a source that is not driven) every control message is answered
        ``{"error": "this source takes no controls", "refused": "control"}``.
    page : bytes, optional
        The page served at ``/`` (default :func:`dashboard_page`).
    scene : callable, optional
        ``scene(status) -> dict`` of extra fields for each snapshot sent (the 3D view's
        joint positions), computed in the server's thread, not the loop's.
    """

    def __init__(self, host="127.0.0.1", port=0, *, on_command, on_control=None, page=None,
                 scene=None, allow_remote=False):  # fmt: skip
        from websockets.datastructures import Headers
        from websockets.http11 import Response
        from websockets.sync.server import serve

        check_loopback(host, f"--dashboard {host}:{port}", allow_remote)
        self._response, self._headers = Response, Headers
        self._page = dashboard_page() if page is None else page
        self._on_command, self._on_control, self._scene = on_command, on_control, scene
        self.snapshots = Snapshots()
        self.publish = self.snapshots.publish  # the loop's: no encoding, no copy
        self.rejected_commands = 0
        self.rejected_controls = 0
        self.controls = 0  # control messages passed on
        self._count = threading.Lock()  # one connection's thread each: count atomically
        self.server = serve(self._handler, host, port, process_request=self._http)
        self.address = self.server.socket.getsockname()[:2]
        self._thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self._thread.start()

    def _http(self, connection, request):
        if request.path in ("/ws", CONTROLS_PATH):
            return None  # the WebSocket handshake goes on
        if request.path in ("/", "/index.html"):
            headers = self._headers(
                [("Content-Type", "text/html; charset=utf-8"),
                 ("Content-Length", str(len(self._page)))]
            )  # fmt: skip
            return self._response(200, "OK", headers, self._page)
        if request.path == "/favicon.ico":  # asked for by every browser: none, no error
            return self._response(204, "No Content", self._headers([("Content-Length", "0")]), b"")
        return connection.respond(404, "GET / or the WebSocket /ws (or /ws/controls)\n")

    def _handler(self, ws) -> None:
        if ws.request.path == CONTROLS_PATH:  # the page's control sender: no snapshots
            self._commands(ws)
            return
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
                reply = self._message(message)
                if reply is not None:
                    ws.send(json.dumps(reply))
        except Exception:
            return

    def _message(self, message) -> dict | None:
        """What a message from the page does, and the answer (None: no answer; a valid
        control message, sent ten times a second, is answered by the next snapshots)."""
        try:
            msg = json.loads(message)
        except ValueError:
            msg = None
        if isinstance(msg, dict) and "control" in msg:
            return self._control(msg["control"])
        try:
            name = msg["cmd"]
            self._on_command(name)
            return {"ack": name}
        except Exception as exc:  # a bad message: say so, count it, go on
            with self._count:
                self.rejected_commands += 1
            return {"error": str(exc) if isinstance(msg, dict) else "give a JSON object"}

    def _control(self, control) -> dict | None:
        try:
            if self._on_control is None:
                raise ValueError(NO_CONTROLS)
            self._on_control(*check_control(control))
        except Exception as exc:  # refused here or by the source: say so, count it, go on
            with self._count:
                self.rejected_controls += 1
            return {"error": str(exc), "refused": "control"}
        with self._count:
            self.controls += 1
        return None

    def close(self) -> None:
        self.snapshots.close()
        self.server.shutdown()
