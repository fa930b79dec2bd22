"""A whole participant run in a real browser: Debian's Chromium, driven by Playwright, on the live server."""
import shutil
import time

import pytest

from studyapp.importing import import_study
from studyapp.models import Participant, Trial
from tests.studyapp.conftest import COUNTS

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-quic",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


@pytest.fixture
def browser_page(monkeypatch):
    monkeypatch.setenv("DJANGO_ALLOW_ASYNC_UNSAFE", "true")  # the test reads the database while Playwright's loop runs
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = browser.new_page()
        yield page
        browser.close()


@pytest.fixture
def live_study(transactional_db, tiny_manifest, settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    yield import_study("demo", tiny_manifest, COUNTS, platform="mturk")
    # A media request cut off by the page reload leaves the live server's request thread holding its
    # connection; on PostgreSQL that session would block dropping the test database.
    from django.db import connection

    if connection.vendor == "postgresql":
        with connection.cursor() as cursor:
            cursor.execute("SELECT pg_terminate_backend(pid) FROM pg_stat_activity "
                           "WHERE datname = current_database() AND pid <> pg_backend_pid()")


def wait_until(page, expression, timeout=10.0):
    """Polls a JS expression from the test (the page's CSP rightly forbids the eval that wait_for_function uses)."""
    from playwright.sync_api import Error

    deadline = time.monotonic() + timeout
    while True:
        try:
            if page.evaluate(expression):
                return
        except Error as error:  # the page navigated while we asked: ask the new page
            if "context was destroyed" not in str(error):
                raise
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {expression}")
        time.sleep(0.05)


def current_trial():
    return Participant.objects.get(worker_id="WB").current_trial()


def choose_for(trial):
    stimulus = trial.stimulus
    if stimulus.task == "attention":
        return "A" if stimulus.target_side == "left" else "B"
    return "A"


def assert_choice_disabled(page):
    assert page.locator("input[name=choice]").first.is_disabled()
    assert page.locator("#continue").is_disabled()


def test_a_participant_completes_the_study_in_chromium(live_server, live_study, browser_page):
    page = browser_page
    page.goto(f"{live_server.url}/s/demo/?workerId=WB&assignmentId=AB&hitId=H1"
              "&turkSubmitTo=https%3A%2F%2Fworkersandbox.mturk.com")
    page.click("text=I agree to take part")
    page.wait_for_selector("text=Instructions")
    page.click("button:has-text('Start')")
    total = Participant.objects.get(worker_id="WB").trials.count()
    reloaded = False
    for number in range(total):
        page.wait_for_selector(f"text=Video {number + 1} of {total}")
        trial = current_trial()
        assert_choice_disabled(page)
        page.evaluate("document.getElementById('clip').playbackRate = 2")
        page.click("#play")
        wait_until(page, "document.getElementById('clip').currentTime > 0")
        assert_choice_disabled(page)  # playing: no answer yet
        if number == 2 and not reloaded:
            reloaded = True
            page.reload()
            page.wait_for_selector("text=already been played")
            assert page.locator("video").count() == 0  # not played again
        else:
            wait_until(page, "document.getElementById('clip').ended")
        wait_until(page, "!document.querySelector('input[name=choice]').disabled")
        page.check(f"input[value={choose_for(trial)}]")
        page.click("#continue")
        wait_until(page, f"!document.body.innerText.includes('Video {number + 1} of {total}')")
    page.wait_for_selector("text=Thank you!")
    assert page.locator("form#mturk-submit").get_attribute("action") == \
        "https://workersandbox.mturk.com/mturk/externalSubmit"
    participant = Participant.objects.get(worker_id="WB")
    assert participant.status == "completed" and participant.attention_failures == 0
    trials = Trial.objects.filter(participant=participant)
    assert trials.filter(answered_at__isnull=True).count() == 0
    assert trials.filter(interrupted=True).count() == 1 and trials.get(index=2).interrupted
    for trial in trials.exclude(index=2):
        assert trial.media_requested_at and trial.started_at and trial.ended_at
        assert trial.answered_at >= trial.started_at
        assert {"play", "playing", "ended"} <= {e["type"] for e in trial.client_events}
