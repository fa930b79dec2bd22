"""The production recipe (bin/serve: Debian's nginx in front of gunicorn) on loopback, with slow clients: what the
tests and bench/slow_clients.py start."""
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

from .server import free_port

ROOT = Path(__file__).resolve().parent.parent


class Served:
    """bin/serve in a process group of its own, with production settings and a fresh SQLite database."""

    def __init__(self, tmp_path, **env):
        self.port, self.app_port = free_port(), free_port()
        base = {k: v for k, v in os.environ.items() if k not in ("DEBUG", "DJANGO_SETTINGS_MODULE", "DATABASE_URL")}
        self.env = {**base, "SECRET_KEY": "serve-" + "s3cr3t!" * 8, "ALLOWED_HOSTS": "127.0.0.1",
                    "SECURE_SSL_REDIRECT": "0", "SQLITE_PATH": str(tmp_path / "db.sqlite3"),
                    "STATIC_ROOT": str(tmp_path / "static"), "RUNTIME_DIR": str(tmp_path / "run"),
                    "LISTEN": f"127.0.0.1:{self.port}", "APP_PORT": str(self.app_port), "PYTHON": sys.executable,
                    "WORKERS": "2", "THREADS": "4", **env}
        self.log = tmp_path / "serve.log"
        self.process: subprocess.Popen | None = None

    def __enter__(self):
        subprocess.run([sys.executable, "manage.py", "migrate", "--noinput", "-v", "0"], cwd=ROOT, env=self.env,
                       check=True)
        with open(self.log, "wb") as log:
            self.process = subprocess.Popen(["bin/serve"], cwd=ROOT, env=self.env, stdout=log,
                                            stderr=subprocess.STDOUT, start_new_session=True)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                break
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{self.port}/healthz", timeout=1).read()
                return self
            except OSError:
                time.sleep(0.1)
        self.__exit__()
        raise AssertionError(f"bin/serve did not start:\n{self.log.read_text()[-3000:]}")

    def __exit__(self, *exc):
        if self.process is None:
            return
        os.killpg(self.process.pid, signal.SIGTERM)
        try:
            self.process.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()


def slow_clients(port, count, stop):
    """Connections that send a request's headers one byte every 0.2 s and never finish them."""
    request = b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nUser-Agent: slow\r\n" + b"X-Pad: " + b"a" * 400

    def trickle():
        with socket.create_connection(("127.0.0.1", port)) as connection:
            for byte in request:
                if stop.is_set():
                    return
                try:
                    connection.send(bytes([byte]))
                except OSError:
                    return
                time.sleep(0.2)

    threads = [threading.Thread(target=trickle, daemon=True) for _ in range(count)]
    for thread in threads:
        thread.start()
    return threads


def healthz_latencies(port, n=150, timeout=10):
    """Seconds each of ``n`` requests of the trivial view took (``timeout`` for one that got no answer)."""
    latencies = []
    for _ in range(n):
        started = time.perf_counter()
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=timeout).read()
            latencies.append(time.perf_counter() - started)
        except OSError:
            latencies.append(timeout)
        time.sleep(0.02)
    return latencies
