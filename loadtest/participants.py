"""Simulated participants: every step an HTTP request, as the trial page makes them, with faults on request.

Entry, consent, instructions, the sound check (its tones counted from the audio fetched, as a listener counts them),
each block's screen, each trial's page, poster and clip, start, the 'ended' event once the clip has
played (its length read from the MP4 header, as a player knows it) and the answer. With faults, participants
also reload at random points, answer before the end, repeat POSTs, drop connections mid-request, return after
a pause and open the study twice.
"""
import json
import random
import time
from urllib.parse import urlencode

from . import mp4
from .client import Browser
from .listen import count_tones
from .pages import read_page

FINAL_PAGES = ("done", "ended")  # the thank-you page, and the end after failed attention checks
# How long a simulated participant takes to choose once the clip has ended: a quick person's time. The analysis takes
# a median under 200 ms for answers that cannot follow what was seen, and how fast a server answers must not decide
# whether simulated answers are analysed.
CHOICE_S = 0.5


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
        """Opens the study's link as the platform gives it, and consents: the participant's page."""
        status, location, html = self.browser.request("GET", f"/s/{self.slug}/?{urlencode(self.params)}",
                                                      kind="entry")
        if status == 302:
            return location
        consent = read_page(html.decode())
        if status != 200 or consent.kind != "consent":
            raise RuntimeError(f"the study's link answered {status} with a {consent.kind!r} page")
        status, location, _ = self.browser.request(
            "POST", consent.action, urlencode({**self.params, "consent": "yes"}).encode(), kind="consent")
        if status != 302:
            raise RuntimeError(f"consent answered {status}")
        return location

    def run(self):
        try:
            self._walk()
        finally:
            self.browser.close()

    def _walk(self):
        location = self.enter()
        self.token = location.strip("/").split("/")[-1]
        if self.fault():  # the study opened twice: the same participant is sent back to their own page
            again = self.enter()
            if not again.startswith("/p/"):
                raise RuntimeError(f"a second visit was sent to {again!r}, not back to the participant's page")
        _, _, html = self.browser.request("GET", location, kind="page")
        instructions = read_page(html.decode())
        if instructions.kind != "instructions":
            raise RuntimeError(f"a {instructions.kind!r} page where the instructions were expected")
        self.browser.request("POST", instructions.action, b"", kind="instructions")
        while True:
            status, _, html = self.browser.request("GET", location, kind="page")
            if status != 200:
                raise RuntimeError(f"trial page answered {status}")
            page = read_page(html.decode())
            if page.kind in FINAL_PAGES:
                break
            if page.kind == "soundcheck":
                _, _, audio = self.browser.request("GET", page.audio, kind="soundcheck")
                self.browser.request("POST", page.action, urlencode({"count": count_tones(audio)}).encode(),
                                     kind="soundcheck")
                continue
            if page.kind == "block":
                self.browser.request("POST", page.action, urlencode(page.fields).encode(), kind="block")
                continue
            if page.kind != "trial":
                raise RuntimeError(f"a {page.kind!r} page where a trial was expected")
            playing_s = None
            if page.poster:
                self.browser.request("GET", page.poster, kind="media")
            if page.clip:
                self.browser.request("POST", page.start, {"token": self.token}, kind="start")
                status, _, clip = self.browser.request("GET", page.clip, kind="media", headers={"Range": "bytes=0-"})
                # Refused (410): the bytes counted for a response cut off by a server restart spent the allowance;
                # the page's video fails and the participant answers once the server's clock allows (425 until).
                playing_s = mp4.duration_s(clip) if status in (200, 206) else None
            if self.fault(0.1):  # a reload mid-trial: the page comes back without the video
                self.browser.request("GET", location, kind="page")
            if self.fault(0.05):
                time.sleep(self.rng.uniform(0.5, 2.0))  # away for a moment
            if playing_s is not None and not self.fault(0.1):  # else an answer before the end, which must wait
                time.sleep(playing_s)
                self.browser.request("POST", page.events, {"token": self.token, "events": [{"type": "ended"}],
                                                           "ended": True}, kind="events")
            time.sleep(CHOICE_S)
            location = self.answer(page)
        with self.tally.lock:
            self.tally.reached_final_page += 1

    def answer(self, page):
        """Answers until the server stores it; the page to go to next."""
        body = {"token": self.token, "choice": self.choose(self.token, page.trial), "events": []}
        if self.fault(0.1):
            self.browser.drop("POST", page.answer, body)
        while True:
            status, _, content = self.browser.request("POST", page.answer, body, kind="answer")
            if status == 425:
                time.sleep(json.loads(content).get("retry_after_ms", 200) / 1000)
                continue
            if status != 200:
                raise RuntimeError(f"answer answered {status}: {content[:200]!r}")
            with self.tally.lock:
                self.tally.acknowledged.append((self.token, page.trial, body["choice"]))
            break
        if self.fault(0.1):  # a double click: the same answer again
            repeat, _, content = self.browser.request("POST", page.answer, body, kind="answer")
            if repeat != 200:
                raise RuntimeError(f"a repeated identical answer got {repeat}: {content[:200]!r}")
        return json.loads(content)["next"]
