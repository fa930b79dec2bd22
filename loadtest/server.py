"""gunicorn serving this project on loopback, its output written to a log file, killed as a crash would."""
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def free_port():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Gunicorn:
    """Started in a process group of its own; ``log`` gets its and its workers' output (appended across restarts)."""

    def __init__(self, env, port, log, workers=3, threads=4):
        self.env, self.port, self.log, self.workers, self.threads = env, port, Path(log), workers, threads
        self.process: subprocess.Popen | None = None

    name = "gunicorn"  # in the error when it does not start

    def command(self) -> list[str]:
        return [sys.executable, "-m", "gunicorn", "studyapp.wsgi", "-b", f"127.0.0.1:{self.port}", "-w",
                str(self.workers), "-k", "gthread", "--threads", str(self.threads), "--backlog", "2048",
                "--timeout", "60"]

    @property
    def pid(self):
        if self.process is None:
            raise RuntimeError("the server has not been started")
        return self.process.pid

    def start(self, patience_s=30.0):
        """Returns once the server answers /healthz."""
        self.log.parent.mkdir(parents=True, exist_ok=True)
        with open(self.log, "ab") as log:
            self.process = subprocess.Popen(self.command(), cwd=ROOT, env=self.env, stdout=log,
                                            stderr=subprocess.STDOUT, start_new_session=True)
        deadline = time.monotonic() + patience_s
        while self.process.poll() is None and time.monotonic() < deadline:
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{self.port}/healthz", timeout=1).read()
                return self
            except OSError:
                time.sleep(0.1)
        self.kill()
        raise RuntimeError(f"{self.name} did not start; the end of {self.log}:"
                           f"\n{self.log.read_text()[-2000:]}")

    def kill(self):
        """SIGKILL for the server and all its workers, as a crash would end them."""
        if self.process is None:
            return
        try:
            os.killpg(self.process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.process.wait()
