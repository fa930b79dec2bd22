"""The simulated browser keeps its connection open between requests, as a browser does, and sends a request again on
a new connection only when the server had closed the kept one while it was idle."""
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from loadtest.client import Browser, Tally


class Server(ThreadingHTTPServer):
    """HTTP/1.1 on loopback: counts connections and the requests it read; ``close_after`` closes each connection
    after that many responses without saying so (as a keep-alive timeout does)."""

    daemon_threads = True

    def __init__(self, close_after=None):
        self.connections, self.requests, self.close_after = 0, [], close_after
        self.lock = threading.Lock()
        super().__init__(("127.0.0.1", 0), Handler)

    def url(self):
        return f"http://127.0.0.1:{self.server_address[1]}"


class Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"

    def setup(self):
        super().setup()
        self.answered = 0
        with self.server.lock:
            self.server.connections += 1

    def answer(self):
        length = int(self.headers.get("Content-Length") or 0)
        body = self.rfile.read(length)
        with self.server.lock:
            self.server.requests.append((self.command, self.path, body))
        reply = f"{self.command} {self.path}".encode()
        self.send_response(200)
        self.send_header("Content-Length", str(len(reply)))
        self.end_headers()
        self.wfile.write(reply)
        self.answered += 1
        if self.server.close_after is not None and self.answered >= self.server.close_after:
            self.close_connection = True

    do_GET = do_POST = answer

    def log_message(self, *args):
        pass


@pytest.fixture
def server(request):
    server = Server(*getattr(request, "param", ()))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield server
    server.shutdown()
    server.server_close()


def test_it_sends_every_request_on_one_connection(server):
    browser = Browser(server.url(), Tally())
    answers = [browser.request("GET", f"/page/{k}")[2] for k in range(5)]
    answers.append(browser.request("POST", "/answer", {"choice": "A"})[2])
    browser.close()
    assert answers == [f"GET /page/{k}".encode() for k in range(5)] + [b"POST /answer"]
    assert server.connections == 1


@pytest.mark.parametrize("server", [(1,)], indirect=True)
def test_a_connection_the_server_closed_is_replaced_and_the_request_sent_once(server):
    tally = Tally()
    browser = Browser(server.url(), tally)
    for k in range(4):
        assert browser.request("POST", f"/events/{k}", {"k": k})[0] == 200
    browser.close()
    assert [path for _, path, _ in server.requests] == [f"/events/{k}" for k in range(4)]
    assert server.connections == 4
    assert tally.statuses == {200: 4}  # a closed kept connection is not the server being unreachable


@pytest.mark.parametrize("server", [(1,)], indirect=True)
def test_a_server_that_is_gone_is_unreachable(server):
    tally = Tally()
    browser = Browser(server.url(), tally)
    browser.request("GET", "/page")
    server.shutdown()
    server.server_close()
    with pytest.raises(ConnectionError):
        browser.request("GET", "/page", patience_s=0)
    assert tally.statuses["unreachable"] == 1
