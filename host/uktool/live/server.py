"""The live page's server: stdlib http.server on 127.0.0.1 (a free port), in a daemon thread.

    GET  /            the page (page/index.html, page/live.js, page/live.css from the package)
    GET  /events      server-sent events: `hello` (the run and its planned path), then `rows`
                      (new samples, at most ten batches a second), `events` and `end`
    GET  /state       the same as one JSON document (for scripts and polling)
    POST /stop        ask the run loop to send STOP (202; 409 once the run has ended); it must
                      carry the header X-Uktool-Stop: 1

Only requests naming this server as their Host are served, so a page from elsewhere cannot read
the run through a DNS name pointed at 127.0.0.1; and only this page's own STOP carries the header
(another site's page would need the browser to ask first, and this server never says yes).
"""

from __future__ import annotations

import functools
import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources

from uktool.live.model import Changes, Cursor, LiveRun

ASSETS = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/live.js": ("live.js", "text/javascript; charset=utf-8"),
    "/live.css": ("live.css", "text/css; charset=utf-8"),
}
# The header the page's STOP carries: a page from another origin cannot add it without the
# browser first asking this server (a CORS preflight), which it never allows.
STOP_HEADER = "X-Uktool-Stop"
BATCH_S = 0.1  # a stream sends at most one batch of rows per this many seconds
CLOSE_GRACE_S = 1.0  # how long close() lets open streams deliver the outcome


# The bytes of one page file shipped in the package.
def asset(name: str) -> bytes:
    return resources.files("uktool.live").joinpath("page", name).read_bytes()


class _Server(ThreadingHTTPServer):
    """The HTTP server with the run it serves and its open event streams."""

    daemon_threads = True

    def __init__(self, run: LiveRun, host: str, port: int):
        super().__init__((host, port), _Handler)
        self.run = run
        self.closing = threading.Event()
        self.streams = threading.Condition()
        self.open_streams = 0
        self.pending_end = 0  # open streams that have not yet sent the outcome


class _Handler(BaseHTTPRequestHandler):
    """One request to the live server."""

    server: _Server

    # Serve the page, the event stream or the state.
    def do_GET(self) -> None:
        if not self._host_ok():
            return
        path = self.path.split("?", 1)[0]
        if path in ASSETS:
            name, kind = ASSETS[path]
            self._send(200, kind, asset(name))
        elif path == "/events":
            self._stream()
        elif path == "/state":
            self._json(200, _state(self.server.run))
        else:
            self._json(404, {"error": f"no such page: {path}"})

    # The STOP button.
    def do_POST(self) -> None:
        if not self._host_ok():
            return
        if self.path.split("?", 1)[0] != "/stop":
            self._json(404, {"error": f"no such action: {self.path}"})
        elif self.headers.get(STOP_HEADER) != "1":  # a page from elsewhere cannot send it
            self._json(403, {"error": f"STOP needs the {STOP_HEADER} header"})
        elif self.server.run.request_stop():
            self._json(202, {"stop": "requested"})
        else:
            self._json(409, {"stop": "the run has already ended"})

    # Keep the terminal quiet: the run's own line is there.
    def log_message(self, format: str, *args: object) -> None:
        return

    # Refuse a request whose Host is not this server (403).
    def _host_ok(self) -> bool:
        port = self.server.server_address[1]
        if self.headers.get("Host") in (f"127.0.0.1:{port}", f"localhost:{port}"):
            return True
        self._json(403, {"error": "this server answers requests to 127.0.0.1 only"})
        return False

    def _send(self, code: int, kind: str, body: bytes) -> None:
        self.send_response(code)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, code: int, doc: dict) -> None:
        self._send(code, "application/json", json.dumps(doc).encode())

    # The event stream: everything so far, then what is new, until the server closes.
    def _stream(self) -> None:
        self.send_response(200)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        srv = self.server
        with srv.streams:
            srv.open_streams += 1
            srv.pending_end += 1
        cursor = Cursor()
        try:
            self._event("hello", srv.run.hello(), retry_ms=1000)
            while not srv.closing.is_set():
                news = srv.run.changes(cursor, timeout_s=0.25)
                self._send_changes(news)
                if news.end is not None:
                    with srv.streams:
                        srv.pending_end -= 1
                        srv.streams.notify_all()
                cursor = news.cursor
                time.sleep(BATCH_S)
        except (BrokenPipeError, ConnectionResetError):
            pass  # the page was closed or reloaded
        finally:
            with srv.streams:
                srv.open_streams -= 1
                if not cursor.ended:
                    srv.pending_end -= 1
                srv.streams.notify_all()

    def _send_changes(self, news: Changes) -> None:
        if news.samples:
            self._event("rows", news.samples)
        if news.events:
            self._event("events", news.events)
        if news.end is not None:
            self._event("end", news.end)

    # One server-sent event.
    def _event(self, name: str, data: object, retry_ms: int | None = None) -> None:
        head = f"retry: {retry_ms}\n" if retry_ms else ""
        text = f"{head}event: {name}\ndata: {json.dumps(data, separators=(',', ':'))}\n\n"
        self.wfile.write(text.encode())
        self.wfile.flush()


# The whole run as one JSON document.
def _state(run: LiveRun) -> dict:
    news = run.changes(Cursor(), timeout_s=0)
    return {
        "hello": run.hello(),
        "samples": news.samples,
        "events": news.events,
        "end": news.end,
        "stop_requested": run.stop_requested(),
    }


class LiveServer:
    """The live page's server for one run: start() it, give people `url`, close() at the end."""

    def __init__(self, run: LiveRun, port: int = 0):
        self._srv = _Server(run, "127.0.0.1", port)
        serve = functools.partial(self._srv.serve_forever, poll_interval=0.05)  # quick close()
        self._thread = threading.Thread(target=serve, daemon=True)

    @property
    def url(self) -> str:
        """The page's address."""
        return f"http://127.0.0.1:{self._srv.server_address[1]}/"

    # Serve in the background.
    def start(self) -> LiveServer:
        self._thread.start()
        return self

    # Let open pages receive the outcome (up to CLOSE_GRACE_S), then stop serving: the pages
    # see the stream end and show the view as disconnected.
    def close(self) -> None:
        srv = self._srv
        with srv.streams:
            srv.streams.wait_for(lambda: srv.pending_end <= 0, CLOSE_GRACE_S)
        srv.closing.set()
        srv.shutdown()
        with srv.streams:
            srv.streams.wait_for(lambda: srv.open_streams <= 0, CLOSE_GRACE_S)
        srv.server_close()
