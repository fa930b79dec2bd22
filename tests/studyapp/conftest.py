import re
from datetime import timedelta
from pathlib import Path

import pytest
from django.test import Client

from loadtest.listen import count_tones
from loadtest.pages import read_page
from studyapp.importing import import_study
from studyapp.models import Participant, Trial

COUNTS = {"training_turing": 1, "training_match": 1, "turing": 2, "match": 2, "attention": 1}


@pytest.fixture(autouse=True, scope="session")
def static_root():
    """WhiteNoise reads STATIC_ROOT when the test client is built (in production collectstatic makes it)."""
    from django.conf import settings

    Path(settings.STATIC_ROOT).mkdir(parents=True, exist_ok=True)


@pytest.fixture(scope="session")
def tiny_manifest(rendered_set, tmp_path_factory):
    """A real rendered set (1-s clips of two fragments, 26 stimuli): the session's one set, copied once so that
    these tests may write beside it."""
    return rendered_set.copy_to(tmp_path_factory.mktemp("tiny-set") / "out") / "manifest.json"


@pytest.fixture
def study(db, tiny_manifest, settings, tmp_path):
    """The tiny set imported with hard links (create_study --link): no test writes a stored file, and copying is
    tested by test_create_study."""
    settings.MEDIA_ROOT = tmp_path / "media"
    return import_study("demo", tiny_manifest, COUNTS, platform="mturk", link=True)


class Walker:
    """Drives one participant through the real views with Django's test client, keeping every byte received."""

    def __init__(self, study, worker="W1", assignment="A1", platform="mturk"):
        self.client, self.study, self.received = Client(), study, []
        self.params = {"mturk": {"workerId": worker, "assignmentId": assignment, "hitId": "H1",
                                 "turkSubmitTo": "https://workersandbox.mturk.com"},
                       "prolific": {"PROLIFIC_PID": worker, "STUDY_ID": "S1", "SESSION_ID": "X1"},
                       "pilot": {}}[platform]
        self.token = None

    def keep(self, response):
        self.received.append(str(response.headers).encode())
        content = getattr(response, "content", None)
        if content is None:
            content = b"".join(response.streaming_content)
        self.received.append(content)
        return response

    def get(self, url, **kwargs):
        return self.keep(self.client.get(url, **kwargs))

    def post(self, url, data=None, **kwargs):
        return self.keep(self.client.post(url, data or {}, **kwargs))

    def post_json(self, url, body):
        return self.keep(self.client.post(url, body, content_type="application/json"))

    def enter(self):
        return self.get(f"/s/{self.study.slug}/", data=self.params)

    def consent(self, agree=True):
        response = self.post(f"/s/{self.study.slug}/", {**self.params, "consent": "yes" if agree else "no"})
        self.token = response.url.strip("/").split("/")[-1]
        return response

    def start(self):
        """Reads the instructions, passes the sound check and reads the first block's screen."""
        response = self.post(f"/p/{self.token}/instructions")
        self.pass_screens()
        return response

    def pass_screens(self):
        """Counts the sound check's tones from its audio and reads a block screen: returns once a block screen
        was read (the trial page it leads to not yet served) or another page came."""
        for _ in range(10):
            page = read_page(self.page().content.decode())
            if page.kind == "soundcheck":
                self.post(page.action, {"count": count_tones(self.get(page.audio).content)})
            elif page.kind == "block":
                self.post(page.action, dict(page.fields))
                return page
            else:
                return page
        raise AssertionError(f"the participant stays on the {page.kind} page: {page}")

    @property
    def participant(self):
        return Participant.from_token(self.token)

    def page(self):
        return self.get(f"/p/{self.token}/")

    def media_urls(self, html):
        return re.findall(r'(?:src|poster|data-clip|data-webm)="(/m/[^"]+)"', html)

    def watch(self, index):
        """Loads the trial page, fetches its media, starts it, and lets the clip's duration pass."""
        self.pass_screens()
        html = self.page().content.decode()
        self.post_json(f"/p/{self.token}/trial/{index}/start", {"token": self.token})
        for url in self.media_urls(html):  # the clip is sent only after start
            self.get(url)
        trial = Trial.objects.get(participant=self.participant, index=index)
        Trial.objects.filter(pk=trial.pk).update(started_at=trial.started_at - timedelta(
            seconds=trial.stimulus.duration_s))
        return trial

    def start_first_trial(self):
        """Enters, consents, reads the instructions, and starts the first trial's clip: its Trial."""
        self.enter()
        self.consent()
        self.start()
        trial = self.participant.current_trial()
        self.page()
        self.post_json(f"/p/{self.token}/trial/{trial.index}/start", {})
        return trial

    def answer(self, index, choice):
        return self.post_json(f"/p/{self.token}/trial/{index}/answer", {"token": self.token, "choice": choice})

    def answer_first(self, n, choice="A"):
        """Enters, consents, reads the pages before the first trial, and watches and answers the first n trials."""
        self.enter()
        self.consent()
        self.start()
        for index in range(n):
            self.watch(index)
            assert self.answer(index, choice).status_code == 200

    def run(self, choose=lambda trial: "A"):
        self.enter()
        self.consent()
        self.start()
        for trial in self.participant.trials.order_by("index"):
            self.watch(trial.index)
            response = self.answer(trial.index, choose(trial))
            if response.status_code != 200 or self.participant.status == Participant.FLAGGED:
                break
        return self.page()


@pytest.fixture
def walker(study):
    return Walker(study)


def attentive(trial):
    """Chooses the target in attention checks, A otherwise."""
    if not trial.task.tested:
        return "A" if trial.stimulus.target_side == "left" else "B"
    return "A"


def inattentive(trial):
    """Always the livelier avatar: fails every attention check."""
    if not trial.task.tested:
        return "B" if trial.stimulus.target_side == "left" else "A"
    return "B"
