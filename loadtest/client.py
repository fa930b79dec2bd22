"""One participant's HTTP client, and the tally every client adds to: statuses, latencies, acknowledged answers."""
import http.client
import json
import threading
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from urllib.parse import urlsplit


@dataclass
class Tally:
    statuses: Counter = field(default_factory=Counter)
    latencies: dict = field(default_factory=lambda: defaultdict(list))
    reached_final_page: int = 0  # participants who reached the thank-you page, or the end after failed checks
    active: int = 0
    peak_active: int = 0
    acknowledged: list = field(default_factory=list)  # (token, trial index, choice) the server said it stored
    failures: list = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def record(self, kind, status, seconds):
        with self.lock:
            self.statuses[status] += 1
            self.latencies[kind].append(seconds)

    def arrive(self, change=1):
        with self.lock:
            self.active += change
            self.peak_active = max(self.peak_active, self.active)


class Browser:
    """Plain requests, no cookies, nothing followed automatically; one connection kept open between requests
    (HTTP/1.1 keep-alive), as a browser keeps one to the study's host."""

    def __init__(self, base_url, tally, timeout=30):
        parts = urlsplit(base_url)
        self.host, self.port, self.tally, self.timeout = parts.hostname, parts.port or 80, tally, timeout
        self.connection: http.client.HTTPConnection | None = None

    def request(self, method, path, body=None, kind="other", headers=None, patience_s=60.0):
        """One request; while the server is unreachable (restarting), tries again, as a participant reloads."""
        deadline = time.monotonic() + patience_s
        while True:
            try:
                return self._request(method, path, body, kind, headers)
            except (ConnectionError, http.client.HTTPException, TimeoutError):
                with self.tally.lock:
                    self.tally.statuses["unreachable"] += 1
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)

    def _request(self, method, path, body, kind, headers):
        data = json.dumps(body).encode() if isinstance(body, dict) else body
        headers = dict(headers or {})
        if isinstance(body, dict):
            headers["Content-Type"] = "application/json"
        elif body is not None:
            headers["Content-Type"] = "application/x-www-form-urlencoded"
        started = time.perf_counter()
        kept = self.connection is not None
        try:
            response, content = self._send(method, path, data, headers)
        except (ConnectionResetError, BrokenPipeError, http.client.BadStatusLine):
            if not kept:
                raise
            # The server closed the kept connection while it was idle, before reading this request: a browser sends
            # it again on a new connection, and so does this one.
            started = time.perf_counter()
            response, content = self._send(method, path, data, headers)
        self.tally.record(kind, response.status, time.perf_counter() - started)
        return response.status, response.getheader("Location", ""), content

    def _send(self, method, path, data, headers):
        if self.connection is None:
            self.connection = http.client.HTTPConnection(self.host, self.port, timeout=self.timeout)
        try:
            self.connection.request(method, path, body=data, headers=headers)
            response = self.connection.getresponse()
            content = response.read()
        except BaseException:
            self.close()
            raise
        if response.will_close:
            self.close()
        return response, content

    def close(self):
        if self.connection is not None:
            self.connection.close()
            self.connection = None

    def drop(self, method, path, body):
        """Sends a request and hangs up before the reply, like a phone losing its signal."""
        connection = http.client.HTTPConnection(self.host, self.port, timeout=self.timeout)
        try:
            connection.putrequest(method, path)
            data = json.dumps(body).encode()
            connection.putheader("Content-Type", "application/json")
            connection.putheader("Content-Length", str(len(data)))
            connection.endheaders(data)
        except OSError:
            pass
        finally:
            connection.close()
