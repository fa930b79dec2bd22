"""The console in a real browser (Debian's Chromium through Playwright, the live server): the preview's whole path,
pausing, and the live monitor. With SCREENSHOTS=DIR each console page is kept there (docs/console has them)."""
import pytest
from django.contrib.auth.models import User

from studyapp import export
from studyapp.models import Participant
from tests.studyapp.test_browser import (  # noqa: F401 - fixtures, used by name
    browser,
    choose_for,
    enter,
    heard_tones,
    leftover_sessions_cut,
    live_study,
    marker,
    play_tones,
    snap,
    wait_until,
)

pytestmark = pytest.mark.browser


@pytest.fixture
def console(browser, live_server, live_study):  # noqa: F811
    """A staff member's browser, logged in through the admin's form, on the study's console."""
    User.objects.create_superuser("experimenter", password="a long password")
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    page.goto(f"{live_server.url}/admin/login/?next=/dashboard/demo/")
    page.fill("#id_username", "experimenter")
    page.fill("#id_password", "a long password")
    page.click("input[type=submit]")
    page.wait_for_selector("text=Preview as participant")
    yield page
    context.close()


def walk(page, url, participant):
    """From the consent page to the thank-you page, as a participant would; ``participant()`` reads their row."""
    page.click("text=I agree to take part")
    page.click("button:has-text('Start')")
    page.wait_for_selector("text=Sound check")
    play_tones(page)
    page.fill("#count", str(heard_tones(page, url)))
    page.click("#send-count")
    blocks = 0
    for _ in range(participant().trials_total):
        if marker(page) == "block":
            blocks += 1
            page.click("button:has-text('Begin')")
        page.wait_for_selector("#clip")
        trial = participant().current_trial()
        page.click("#play")
        wait_until(page, "document.getElementById('clip').ended", timeout=60)
        wait_until(page, "!document.querySelector('input[name=choice]').disabled", timeout=20)
        page.check(f"input[value={choose_for(trial)}]")
        page.click("#continue")
        wait_until(page, f"!document.querySelector('#answer[data-trial=\"{trial.index}\"]')")
    page.wait_for_selector("text=Thank you!")
    return blocks


def test_the_preview_walks_the_whole_path_and_leaves_allocations_counts_and_exports_unchanged(
        console, live_server, live_study, snap):  # noqa: F811
    from django.utils import timezone

    before = (list(export.response_rows(live_study)), list(export.participant_rows(live_study)),
              live_study.pair_counts(timezone.now()))
    wait_until(console, "document.getElementById('live').dataset.updated")
    shown_before = console.inner_text("#participants")
    with console.context.expect_page() as opened:
        console.click("#preview")  # an MTurk study: a plain link would be refused
    preview = opened.value
    preview.wait_for_selector("text=I agree to take part")
    blocks = walk(preview, live_server.url, lambda: Participant.objects.get(is_test=True))
    participant = Participant.objects.get(is_test=True)
    assert blocks == 4 and participant.status == "completed" and participant.sound_check_passed
    assert participant.trials.filter(answered_at__isnull=True).count() == 0
    after = (list(export.response_rows(live_study)), list(export.participant_rows(live_study)),
             live_study.pair_counts(timezone.now()))
    assert after == before
    wait_until(console, "document.getElementById('test-runs').textContent.includes('1 test runs')")
    assert console.inner_text("#participants") == shown_before == "0"
    assert console.locator("#people tr.test").count() == 1
    preview.close()


def test_pausing_turns_newcomers_away_while_a_participant_inside_finishes(
        console, browser, live_server, live_study, snap):  # noqa: F811
    inside = browser.new_context(viewport={"width": 1024, "height": 720}).new_page()
    enter(inside, live_server.url, worker="WIN")
    inside.wait_for_selector("text=I agree to take part")
    console.click("button[name=state][value=paused]")
    console.wait_for_selector("#state:has-text('paused')")
    newcomer = browser.new_context(viewport={"width": 1024, "height": 720}).new_page()
    enter(newcomer, live_server.url, worker="WNEW")
    newcomer.wait_for_selector("text=This study is not open right now")
    assert marker(newcomer) == "paused"
    snap(newcomer, "paused")
    assert not Participant.objects.filter(worker_id="WNEW").exists()
    walk(inside, live_server.url, lambda: Participant.objects.get(worker_id="WIN"))
    assert Participant.objects.get(worker_id="WIN").status == "completed"
    inside.context.close()
    newcomer.context.close()


def test_the_live_dashboard_shows_a_participant_finishing_in_another_browser_without_a_reload(
        console, browser, live_server, live_study, snap):  # noqa: F811
    wait_until(console, "document.getElementById('live').dataset.updated")
    assert console.inner_text("#completed") == "0"
    console.evaluate("window.notReloaded = true")
    participant = browser.new_context(viewport={"width": 1024, "height": 720}).new_page()
    enter(participant, live_server.url, worker="WLIVE")
    walk(participant, live_server.url, lambda: Participant.objects.get(worker_id="WLIVE"))
    wait_until(console, "document.getElementById('completed').textContent === '1'", timeout=8)
    assert console.evaluate("window.notReloaded === true")
    pseudonym = Participant.objects.get(worker_id="WLIVE").pseudonym
    row = console.locator(f"#people tr[data-participant='{pseudonym}']")
    assert "completed" in row.inner_text() and "speeder" not in row.inner_text()
    assert console.locator("#over-time polyline").count() == 1
    snap(console, "console")
    console.goto(f"{live_server.url}/dashboard/")
    snap(console, "studies")
    participant.context.close()
