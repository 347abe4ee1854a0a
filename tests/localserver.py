"""A real HTTP server on 127.0.0.1 for the network clients' tests (no real host is ever contacted)."""

from __future__ import annotations

import threading
import urllib.parse
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Callable

Reply = tuple[int, bytes]


class LocalServer:
    """An HTTP server on 127.0.0.1 (port chosen by the OS) in a thread; ``reply(path, query, n)`` answers
    request number ``n``. ``query`` maps each parameter to its first value when ``flat_query``, else to
    the list of its values. ``url`` is the server's address followed by ``base_path``."""

    def __init__(self, reply: Callable[[str, dict, int], Reply], *, flat_query: bool = False,
                 base_path: str = "") -> None:
        self.reply = reply
        self.base_path = base_path
        self.requests: list[tuple[str, dict]] = []
        self._lock = threading.Lock()
        outer = self

        class _H(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802
                parts = urllib.parse.urlsplit(self.path)
                query = urllib.parse.parse_qs(parts.query, keep_blank_values=True)
                if flat_query:
                    query = {k: v[0] for k, v in query.items()}
                with outer._lock:
                    outer.requests.append((parts.path, query))
                    n = len(outer.requests)
                status, body = outer.reply(parts.path, query, n)
                try:
                    self.send_response(status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(body)))
                    self.end_headers()
                    self.wfile.write(body)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up (timeout tests)

            def log_message(self, *args: object) -> None:
                pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), _H)
        self.httpd.daemon_threads = True
        self.thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.02}, daemon=True)

    @property
    def url(self) -> str:
        host, port = self.httpd.server_address[:2]
        return f"http://{host}:{port}{self.base_path}"

    def __enter__(self) -> "LocalServer":
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        self.thread.join(timeout=5)
