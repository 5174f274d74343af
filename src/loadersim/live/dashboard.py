"""The live dashboard: the run's status to a browser over a WebSocket, the operator's
buttons and driving controls back to the loop (``loadersim live --dashboard``, docs/live.md).

One port on the loopback address (unless allowed otherwise) serves ``GET /?token=T``
(the page, self-contained, with the run's token inside) and the WebSockets
``/ws?token=T``: every status snapshot of the loop as JSON
(:data:`loadersim.live.settings.STATUS_HZ` a second) and, from the page, commands
``{"cmd": "start" | "fade" | "estop"}`` and ``{"cmd": "reset", "confirm": true}``,
handed to :meth:`loadersim.live.loop.LiveLoop.command` (the supervisor acts on them at
its next cycle), and the driver's controls ``{"control": {"accelerator": a, "brake": b,
"steering": s, "direction": d}}``, checked (:func:`check_control`) and handed to the
source's ``set_controls`` (a driven source: ``--source loader``); ``/ws/controls?token=T``
takes the same messages and sends no snapshots.

Every request passes the :class:`~loadersim.live.guard.RequestGuard` first (Host,
Origin, token; HTTP 403, counted). The server is one thread running one asyncio event
loop, whatever the number of browsers: at most ``max_clients`` sockets at once (503
beyond), each snapshot encoded once for all of them, a client with more than
:data:`BEHIND_BYTES` unsent skipped (the newest snapshot only, never a queue) and
dropped after :data:`SLOW_S` behind, at most :data:`MESSAGE_RATE_HZ` messages a second read
from a socket (beyond: ignored and counted, an e-stop never; :data:`FLOOD_LIMIT`
ignored and the socket is closed). The loop only swaps in the newest snapshot and never
waits for a browser.
"""

from __future__ import annotations

import asyncio
import json
import math
import threading
import time
from importlib import resources
from urllib.parse import urlsplit

from .addresses import check_loopback
from .guard import RequestGuard, new_token
from .outputs import Snapshots, status_json
from .reclaim import Reclaimer

__all__ = [
    "CONTROL_RANGES",
    "MAX_CLIENTS",
    "DashboardServer",
    "check_command",
    "check_control",
    "dashboard_page",
]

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
#: Sockets open at once at most (pages, their control senders, scripts); beyond, HTTP
#: 503. A dashboard page opens two; eight leave room for a few pages and scripts.
MAX_CLIENTS = 8
#: Largest message parsed [bytes] (a control message is about 90 bytes); a longer one is
#: answered with an error, unparsed, and counted.
MAX_MESSAGE = 4096
#: Largest message read at all [bytes]; a longer one closes its socket (code 1009).
MAX_FRAME = 256 * 1024
#: Unsent data to one client [bytes] beyond which it gets no new snapshot (it is behind:
#: the newest is sent once it has caught up): about ten snapshots with the 3D scene.
BEHIND_BYTES = 32 * 1024
#: Time [s] a client may stay behind; then it is dropped as a slow reader (a page in a
#: browser stalled for seconds on a loaded machine is not; one that never reads is).
SLOW_S = 5.0
#: Messages a second read from one socket (and as many at once): the page sends at
#: most one control per animation frame (60 a second) and its repeats; beyond, a
#: message is ignored and counted ("messages_ignored"), unless it is an e-stop.
MESSAGE_RATE_HZ = 200.0
#: Messages ignored on one socket after which it is closed (a flood; counted).
FLOOD_LIMIT = 1000
#: How often the server looks for a new snapshot [s]: a fifth of the 20 ms between them.
POLL_S = 0.004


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


def check_command(msg) -> str:
    """The operator's command in a parsed message ``{"cmd": NAME}``: its NAME.

    A reset must be confirmed, ``{"cmd": "reset", "confirm": true}`` (the page asks
    first): an e-stop is left only on purpose.

    Raises
    ------
    ValueError
        Naming what is wrong: not an object, no ``cmd``, another key, an unconfirmed
        reset (the command's name itself is checked by the loop).
    """
    if not isinstance(msg, dict) or "cmd" not in msg:
        raise ValueError('give a JSON object {"cmd": NAME} or {"control": {...}}')
    unknown = sorted(set(msg) - {"cmd", "confirm"})
    if unknown:
        raise ValueError(f"unknown key {unknown[0]!r}: give cmd (and confirm for a reset)")
    name = msg["cmd"]
    if name == "reset" and msg.get("confirm") is not True:
        raise ValueError('reset: confirm it, {"cmd": "reset", "confirm": true}')
    if not isinstance(name, str):
        raise ValueError(f"cmd = {json.dumps(name)}: give a command's name")
    return name


def _parse(message):
    """A message's JSON, or None when it does not parse (however deep: RecursionError)."""
    try:
        return json.loads(message)
    except (ValueError, RecursionError, TypeError):
        return None


class _Bucket:
    """A token bucket of :data:`MESSAGE_RATE_HZ` messages a second, as many at once."""

    __slots__ = ("level", "t")

    def __init__(self) -> None:
        self.level, self.t = MESSAGE_RATE_HZ, time.monotonic()

    def take(self) -> bool:
        now = time.monotonic()
        self.level = min(MESSAGE_RATE_HZ, self.level + (now - self.t) * MESSAGE_RATE_HZ)
        self.t = now
        if self.level < 1.0:
            return False
        self.level -= 1.0
        return True


class DashboardServer:
    """The dashboard on (host, port) (port 0: a free one, see :attr:`address`).

    Parameters
    ----------
    on_command : callable
        Called (in the server's thread) with each command's name; it must be
        thread-safe (:meth:`LiveLoop.command` is). Unknown commands are answered with an
        error message and counted (``counters["rejected_commands"]``), not passed on.
    on_control : callable, optional
        ``on_control(accelerator, brake, steering, direction)``, called (in the server's
        thread) with each valid control message; it must be thread-safe (a driven
        source's ``set_controls`` is). Invalid ones (:func:`check_control`) are answered
        with an error and counted (``counters["rejected_controls"]``), not passed on;
        without ``on_control`` (a source that is not driven) every control message is
        answered ``{"error": "this source takes no controls", "refused": "control"}``.
    page : bytes, optional
        The page served at ``/`` (default :func:`dashboard_page`); the token goes into
        its ``<head>``.
    scene : callable, optional
        ``scene(status) -> dict`` of extra fields for each snapshot sent (the 3D view's
        joint positions), computed in the server's thread, once a snapshot.
    allow_remote : bool
        Listen beyond the loopback address.
    token : str, optional
        The run's token (default: a new random one, :func:`~loadersim.live.guard.new_token`),
        needed by the page and every socket; :attr:`url` holds it.
    origins : sequence of str
        Origins allowed besides the server's own (``--allow-origin``).
    max_clients : int
        Sockets open at once at most.
    slow_s : float
        Time [s] a client may stay behind before it is dropped (:data:`SLOW_S`).

    Attributes
    ----------
    counters : dict of str to int
        "controls" (passed on), "commands", "rejected_commands", "rejected_controls",
        "connections" (accepted), "snapshots_skipped" (to clients behind),
        "slow_dropped", "messages_ignored", "flood_closed".
    guard : RequestGuard
        Its ``refused`` counts the requests refused, by reason.
    """

    def __init__(self, host="127.0.0.1", port=0, *, on_command, on_control=None, page=None,
                 scene=None, allow_remote=False, token=None, origins=(),
                 max_clients=MAX_CLIENTS, slow_s=SLOW_S):  # fmt: skip
        check_loopback(host, f"--dashboard {host}:{port}", allow_remote)
        self.token = token or new_token()
        page = dashboard_page() if page is None else page
        meta = f'<meta name="loadersim-token" content="{self.token}">'.encode()
        self._page = page.replace(b"<head>", b"<head>" + meta, 1)
        self._on_command, self._on_control, self._scene = on_command, on_control, scene
        self.max_clients, self.slow_s = int(max_clients), float(slow_s)
        self.snapshots = Snapshots()
        self.publish = self.snapshots.publish  # the loop's: no encoding, no copy
        self.counters = dict.fromkeys(
            ("controls", "commands", "rejected_commands", "rejected_controls", "connections",
             "snapshots_skipped", "slow_dropped", "messages_ignored", "flood_closed"), 0,
        )  # fmt: skip
        self.guard = RequestGuard(host, int(port), self.token, origins)
        self.reclaim = Reclaimer()  # closed sockets' garbage while the loop runs
        self._sockets: set = set()  # every open socket
        self._viewers: dict = {}  # those that get the snapshots (/ws): since when behind
        self._text: tuple = (-1, None)  # (version, JSON text) of the newest snapshot sent
        self._loop = asyncio.new_event_loop()
        self._server = None
        self._failed: BaseException | None = None
        ready = threading.Event()
        self._thread = threading.Thread(
            target=self._serve, args=(host, int(port), ready), daemon=True, name="dashboard"
        )
        self._thread.start()
        ready.wait()
        if self._failed is not None:
            self._thread.join()
            raise self._failed
        self.address = self._server.sockets[0].getsockname()[:2]
        self.guard.port = self.address[1]

    # The counters under their names before the server had a dict of them.
    rejected_commands = property(lambda self: self.counters["rejected_commands"])
    rejected_controls = property(lambda self: self.counters["rejected_controls"])
    controls = property(lambda self: self.counters["controls"])

    @property
    def url(self) -> str:
        """The page's address with the token: the one URL to open (printed at start)."""
        host, port = self.address
        host = f"[{host}]" if ":" in host else host
        return f"http://{host}:{port}/?token={self.token}"

    def ws_url(self, path: str = "/ws") -> str:
        """A socket's address with the token (``path``: ``/ws`` or ``/ws/controls``)."""
        return "ws" + self.url[4:].replace("/?token=", f"{path}?token=", 1)

    def report(self) -> dict:
        """The counters and the refusals, for the run's summary (no token)."""
        gc_ = {"gc_collections": self.reclaim.collections, "gc_max_us": self.reclaim.max_us}
        return {**self.counters, **gc_, "refused": dict(self.guard.refused)}

    # ------------------------------------------------------------------ the thread

    def _serve(self, host: str, port: int, ready: threading.Event) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._server = self._loop.run_until_complete(self._listen(host, port))
        except BaseException as exc:  # an OSError: port taken; handed back
            self._failed = exc
            ready.set()
            self._loop.close()
            return
        ready.set()
        self._broadcaster = self._loop.create_task(self._broadcast())
        try:
            self._loop.run_forever()
        finally:
            self._loop.close()

    async def _listen(self, host: str, port: int):
        from websockets.asyncio.server import serve

        return await serve(
            self._handler, host, port, process_request=self._http, max_size=MAX_FRAME,
            compression=None, ping_interval=5.0, ping_timeout=5.0, close_timeout=1.0,
            open_timeout=5.0, server_header=None,
        )  # fmt: skip

    def _http(self, connection, request):
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        method = getattr(request, "method", "GET")
        path = urlsplit(request.path).path
        socket_path = path in ("/ws", CONTROLS_PATH)
        known = socket_path or path in ("/", "/index.html", "/favicon.ico")
        needs = path != "/favicon.ico"
        refusal = self.guard.check(method, request.path, request.headers, needs_token=needs)
        if refusal is None and socket_path and len(self._sockets) >= self.max_clients:
            refusal = self.guard.full()
        if refusal is not None:
            self.reclaim.closed()  # a refused handshake leaves its garbage too
            status, _, text = refusal
            return connection.respond(status, text)
        if socket_path:
            return None  # the WebSocket handshake goes on
        if not known:
            return connection.respond(404, "GET /?token=... or the WebSocket /ws\n")
        if path == "/favicon.ico":  # asked for by every browser: none, no error
            return Response(204, "No Content", Headers([("Content-Length", "0")]), b"")
        headers = Headers(
            [("Content-Type", "text/html; charset=utf-8"),
             ("Content-Length", str(len(self._page))), ("Cache-Control", "no-store"),
             ("Referrer-Policy", "no-referrer")]
        )  # fmt: skip
        return Response(200, "OK", headers, b"" if method == "HEAD" else self._page)

    async def _handler(self, ws) -> None:
        from websockets.exceptions import ConnectionClosed

        if len(self._sockets) >= self.max_clients:  # handshakes that raced past the check
            self.guard.full()
            await ws.close(1013, "too many connections")
            return
        self.counters["connections"] += 1
        self._sockets.add(ws)
        bucket, ignored = _Bucket(), 0
        try:
            if urlsplit(ws.request.path).path == "/ws":
                self._viewers[ws] = None
                text = self._encoded()
                if text:  # the newest snapshot at once: a page shows the state as it joins
                    await ws.send(text)
            async for message in ws:
                estop = isinstance(message, str) and "estop" in message
                if not (bucket.take() or estop):
                    self.counters["messages_ignored"] += 1
                    ignored += 1
                    if ignored >= FLOOD_LIMIT:
                        self.counters["flood_closed"] += 1
                        await ws.close(1008, "too many messages")
                        return
                    continue
                reply = self._message(message)
                if reply is not None:
                    await ws.send(json.dumps(reply))
        except ConnectionClosed:
            pass
        finally:
            self._sockets.discard(ws)
            self._viewers.pop(ws, None)
            self.reclaim.closed()

    async def _broadcast(self) -> None:
        """Each new snapshot, encoded once, to every viewer not behind; slow readers
        (behind for :attr:`slow_s`) dropped."""
        from websockets.asyncio.server import broadcast

        seen = -1
        while not self.snapshots.closed:
            await asyncio.sleep(POLL_S)
            self.reclaim.collect()
            version = self.snapshots.version
            if version == seen or not self._viewers:  # nothing new, or nobody to send to
                continue
            seen = version
            text = self._encoded()
            if not text:
                continue
            now, ready = time.monotonic(), []
            for ws, behind in list(self._viewers.items()):
                transport = ws.transport
                if transport is not None and transport.get_write_buffer_size() <= BEHIND_BYTES:
                    self._viewers[ws] = None
                    ready.append(ws)
                    continue
                self.counters["snapshots_skipped"] += 1
                if behind is None:
                    self._viewers[ws] = now
                elif now - behind >= self.slow_s:  # behind for too long: a slow reader
                    self.counters["slow_dropped"] += 1
                    self._viewers.pop(ws, None)
                    self._sockets.discard(ws)
                    if transport is not None:
                        transport.abort()
            broadcast(ready, text)

    def _encoded(self) -> str | None:
        """The newest snapshot as JSON text with the scene's fields, encoded once per
        snapshot (None: none yet, or one the scene cannot draw)."""
        version, status = self.snapshots.version, self.snapshots.latest
        if self._text[0] != version:
            text = None
            if status:
                try:
                    extra = self._scene(status) if self._scene else {}
                    text = status_json({**status, **extra}).decode()
                except Exception:  # a snapshot the scene cannot draw: skip it
                    text = None
            self._text = (version, text)
        return self._text[1]

    def _message(self, message) -> dict | None:
        """What a message from the page does, and the answer (None: no answer; a valid
        control message, sent ten times a second, is answered by the next snapshots)."""
        if len(message) > MAX_MESSAGE:
            self.counters["rejected_commands"] += 1
            return {"error": f"a message of {len(message)} bytes: at most {MAX_MESSAGE}"}
        msg = _parse(message)
        if isinstance(msg, dict) and "control" in msg:
            return self._control(msg["control"])
        try:
            name = check_command(msg)
            self._on_command(name)
        except Exception as exc:  # a bad message: say so, count it, go on
            self.counters["rejected_commands"] += 1
            return {"error": str(exc) if msg is not None else "give a JSON object"}
        self.counters["commands"] += 1
        return {"ack": name}

    def _control(self, control) -> dict | None:
        try:
            if self._on_control is None:
                raise ValueError(NO_CONTROLS)
            self._on_control(*check_control(control))
        except Exception as exc:  # refused here or by the source: say so, go on
            self.counters["rejected_controls"] += 1
            return {"error": str(exc), "refused": "control"}
        self.counters["controls"] += 1
        return None

    def close(self) -> None:
        """Close every socket and stop the server's thread (waits at most a few seconds)."""
        self.snapshots.close()
        if self._thread.is_alive() and not self._loop.is_closed():
            future = asyncio.run_coroutine_threadsafe(self._shutdown(), self._loop)
            try:
                future.result(5.0)
            except Exception:  # a loop already stopping: nothing to wait for
                pass
            self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(5.0)

    async def _shutdown(self) -> None:
        self._broadcaster.cancel()
        self._server.close()
        await self._server.wait_closed()
