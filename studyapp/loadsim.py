"""Simulated participants that use a running server's real HTTP interface, as browsers would.

Every step is an HTTP request, as the trial page makes them: entry, consent, instructions,
each trial's page, poster and clip, start, the 'ended' event once the clip has played (its
length read from the MP4 header, as a player knows it) and the answer. The database is read
only to decide an answer at the given rates, the way a participant who can tell would. With
faults, participants also reload at random points, answer before the end, repeat POSTs, drop
connections mid-request, return after a pause and open the study twice.
"""
import http.client
import json
import os
import random
import re
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
import urllib.request
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlencode, urlsplit

ROOT = Path(__file__).resolve().parent.parent

START = re.compile(r'"start": "(/p/[^"]+/trial/(\d+)/start)"')
MEDIA = re.compile(r'src="(/m/[^"]+/clip\.mp4)"')
POSTER = re.compile(r'poster="(/m/[^"]+/poster\.jpg)"')


def mp4_duration_s(data):
    """The movie's duration from its header (the mvhd box), as a player learns it: when 'ended' will fire."""
    at = data.find(b"mvhd")
    if at < 4:
        raise ValueError("the clip has no MP4 movie header")
    if data[at + 4] == 1:
        timescale, duration = struct.unpack(">IQ", data[at + 24:at + 36])
    else:
        timescale, duration = struct.unpack(">II", data[at + 16:at + 24])
    return duration / timescale


@dataclass
class Tally:
    statuses: Counter = field(default_factory=Counter)
    latencies: dict = field(default_factory=lambda: defaultdict(list))
    completed: int = 0
    active: int = 0
    peak_active: int = 0
    acknowledged: list = field(default_factory=list)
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

    def percentile(self, kind, q):
        values = sorted(self.latencies.get(kind, []))
        if not values:
            return float("nan")
        return values[min(len(values) - 1, int(round(q / 100 * (len(values) - 1))))]


class Browser:
    """One participant's HTTP client: plain requests, no cookies, nothing followed automatically."""

    def __init__(self, base_url, tally, timeout=30):
        parts = urlsplit(base_url)
        self.host, self.port, self.tally, self.timeout = parts.hostname, parts.port or 80, tally, timeout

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
        connection = http.client.HTTPConnection(self.host, self.port, timeout=self.timeout)
        data = json.dumps(body).encode() if isinstance(body, dict) else body
        headers = dict(headers or {})
        if isinstance(body, dict):
            headers["Content-Type"] = "application/json"
        elif body is not None:
            headers["Content-Type"] = "application/x-www-form-urlencoded"
        started = time.perf_counter()
        try:
            connection.request(method, path, body=data, headers=headers)
            response = connection.getresponse()
            content = response.read()
        finally:
            connection.close()
        self.tally.record(kind, response.status, time.perf_counter() - started)
        return response.status, response.getheader("Location", ""), content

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


class SimulatedParticipant:
    def __init__(self, base_url, slug, worker, choose, tally, faults=False, seed=0):
        self.browser, self.slug, self.worker, self.choose = Browser(base_url, tally), slug, worker, choose
        self.tally, self.faults, self.rng = tally, faults, random.Random(seed)
        self.params = {"workerId": worker, "assignmentId": f"A-{worker}", "hitId": "SIMULATED",
                       "turkSubmitTo": "https://workersandbox.mturk.com"}
        self.token = None

    def fault(self, chance=0.15):
        return self.faults and self.rng.random() < chance

    def enter(self):
        status, location, _ = self.browser.request("GET", f"/s/{self.slug}/?{urlencode(self.params)}", kind="entry")
        if status == 302:
            return location
        status, location, _ = self.browser.request(
            "POST", f"/s/{self.slug}/", urlencode({**self.params, "consent": "yes"}).encode(), kind="consent")
        if status != 302:
            raise RuntimeError(f"consent answered {status}")
        return location

    def run(self):
        location = self.enter()
        self.token = location.strip("/").split("/")[-1]
        if self.fault():  # the study opened twice: the same participant is sent back to their own page
            again = self.enter()
            if not again.startswith("/p/"):
                raise RuntimeError(f"a second visit was sent to {again!r}, not back to the participant's page")
        self.browser.request("POST", f"/p/{self.token}/instructions", b"", kind="instructions")
        while True:
            status, _, page = self.browser.request("GET", f"/p/{self.token}/", kind="page")
            html = page.decode()
            if status != 200:
                raise RuntimeError(f"trial page answered {status}")
            if "Thank you!" in html or "The study has ended" in html:
                break
            found = START.search(html)
            if not found:
                raise RuntimeError("a trial page without a trial")
            index = int(found.group(2))
            media, poster, playing_s = MEDIA.search(html), POSTER.search(html), None
            if poster:
                self.browser.request("GET", poster.group(1), kind="media")
            if media:
                _, _, clip = self.browser.request("GET", media.group(1), kind="media", headers={"Range": "bytes=0-"})
                self.browser.request("POST", found.group(1), {"token": self.token}, kind="start")
                playing_s = mp4_duration_s(clip)
            if self.fault(0.1):  # a reload mid-trial: the page comes back without the video
                self.browser.request("GET", f"/p/{self.token}/", kind="page")
            if self.fault(0.05):
                time.sleep(self.rng.uniform(0.5, 2.0))  # away for a moment
            if playing_s is not None and not self.fault(0.1):  # else an answer before the end, which must wait
                time.sleep(playing_s)
                self.browser.request("POST", found.group(1).replace("/start", "/events"),
                                     {"token": self.token, "events": [{"type": "ended"}], "ended": True}, kind="events")
            self.answer(index)
        with self.tally.lock:
            self.tally.completed += 1

    def answer(self, index):
        path = f"/p/{self.token}/trial/{index}/answer"
        body = {"token": self.token, "choice": self.choose(self.token, index), "events": []}
        if self.fault(0.1):
            self.browser.drop("POST", path, body)
        while True:
            status, _, content = self.browser.request("POST", path, body, kind="answer")
            if status == 425:
                time.sleep(json.loads(content).get("retry_after_ms", 200) / 1000)
                continue
            if status != 200:
                raise RuntimeError(f"answer answered {status}: {content[:200]!r}")
            with self.tally.lock:
                self.tally.acknowledged.append((self.token, index, body["choice"]))
            break
        if self.fault(0.1):  # a double click: the same answer again
            repeat, _, content = self.browser.request("POST", path, body, kind="answer")
            if repeat != 200:
                raise RuntimeError(f"a repeated identical answer got {repeat}: {content[:200]!r}")


def oracle(turing_rate, match_rate, seed=0):
    """Chooses as a participant who takes generated motion for real at turing_rate and picks the match at
    match_rate; attention checks are always followed. Reads the target from the database."""
    from .models import Participant

    rng, lock, known = random.Random(seed), threading.Lock(), {}

    def choose(token, index):
        from django.db import connection

        with lock:  # one short read per participant, one at a time, and no idle connection per client thread
            if token not in known:
                try:
                    known[token] = {trial.index: trial.stimulus for trial in
                                    Participant.from_token(token).trials.select_related("stimulus")}
                finally:
                    connection.close()
            stimulus, draw = known[token][index], rng.random()
        if stimulus.task == "attention":
            target = True
        elif stimulus.task == "turing":
            target = draw >= turing_rate
        else:
            target = draw < match_rate
        side = stimulus.target_side if target else ("right" if stimulus.target_side == "left" else "left")
        return "A" if side == "left" else "B"

    return choose


def free_port():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def start_gunicorn(env, port, workers=3, threads=4, patience_s=30.0):
    """gunicorn serving this project on loopback, in a process group of its own, once it answers /healthz."""
    server = subprocess.Popen([sys.executable, "-m", "gunicorn", "studyapp.wsgi", "-b", f"127.0.0.1:{port}",
                               "-w", str(workers), "-k", "gthread", "--threads", str(threads), "--backlog", "2048",
                               "--timeout", "60"], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + patience_s
    while server.poll() is None and time.monotonic() < deadline:
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=1).read()
            return server
        except OSError:
            time.sleep(0.1)
    kill(server)
    raise RuntimeError(f"gunicorn did not start: {server.stderr.read().decode()[-2000:]}")


def kill(server):
    """SIGKILL for the server and all its workers, as a crash would end them."""
    try:
        os.killpg(server.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    server.wait()
