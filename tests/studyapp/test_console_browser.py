"""The console in a real browser (Debian's Chromium through Playwright, the live server): the preview's whole path,
pausing, and the live monitor. With SCREENSHOTS=DIR each console page is kept there (docs/console has them)."""
import json
from datetime import timedelta

import pytest
from django.contrib.auth.models import User
from django.db.models import F
from django.db.models.functions import Coalesce

from analysis.__main__ import main as analysis_main
from studyapp import export
from studyapp.models import Participant, Trial
from tests.studyapp.conftest import Walker, attentive
from tests.studyapp.test_browser import (  # noqa: F401 - fixtures, used by name
    browser,
    choose_for,
    enter,
    leftover_sessions_cut,
    live_study,
    marker,
    pass_sound_check,
    snap,
    wait_until,
)

pytestmark = pytest.mark.browser


@pytest.fixture
def console(browser, live_server, live_study, settings):  # noqa: F811
    """A staff member's browser, logged in through the admin's form, on the study's console."""
    settings.SITE_URL = "https://study.example.org"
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
    """From the consent page (or the instructions, once consented) to the thank-you page, as a participant would;
    ``participant()`` reads their row."""
    if marker(page) == "consent":
        page.click("text=I agree to take part")
    pass_sound_check(page, url)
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
    inside.click("text=I agree to take part")
    inside.wait_for_selector("text=Instructions")  # inside: consented, with trials allocated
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
    console.set_viewport_size({"width": 1280, "height": 1700})
    snap(console, "console")
    console.goto(f"{live_server.url}/dashboard/")
    snap(console, "studies")
    participant.context.close()


def test_the_gallery_filters_and_marks_a_stimulus_checked(console, live_server, live_study, snap):  # noqa: F811
    console.goto(f"{live_server.url}/dashboard/demo/gallery/")
    assert console.locator("article.stimulus").count() == 24  # a page of the 26
    console.select_option("select[name=task]", "match")
    console.select_option("select[name=training]", "no")
    console.click("#filters button")
    console.wait_for_selector("#shown:has-text('stimuli')")
    expected = live_study.stimuli.filter(task="match", training=False)
    assert console.locator("article.stimulus").count() == expected.count()
    assert sorted(console.eval_on_selector_all("article.stimulus", "els => els.map(e => e.dataset.key)")) == \
        sorted(expected.values_list("key", flat=True))
    console.locator("article.stimulus button:has-text('Mark as checked')").first.click()
    console.wait_for_selector("text=checked by experimenter")
    assert console.locator("article.stimulus").count() == expected.count()  # back on the same filtered page
    assert live_study.stimuli.filter(checked_by="experimenter").count() == 1
    snap(console, "gallery")


def test_analyse_shows_the_report_with_the_numbers_of_python_m_analysis(
        console, live_server, live_study, snap, settings, tmp_path):  # noqa: F811
    settings.ANALYSIS_ROOT = tmp_path / "analyses"
    for k in range(4):
        Walker(live_study, worker=f"W{k}", assignment=f"A{k}").run(attentive)
    Trial.objects.filter(answered_at__isnull=False).update(  # answered 2 s after the clip, as a person would
        answered_at=Coalesce(F("ended_at"), F("started_at")) + timedelta(seconds=2))
    console.click("text=the verdict (Analyse)")
    console.click("#analyse")
    console.wait_for_selector("#used-trials")
    folder = next((tmp_path / "analyses" / "demo").iterdir())
    assert analysis_main([str(folder / "responses.csv"), "--out", str(tmp_path / "by-hand")]) == 0
    results = json.loads((tmp_path / "by-hand" / "results.json").read_text(encoding="utf-8"))
    assert console.inner_text("#used-participants") == str(results["exclusions"]["participants_kept"])
    assert console.inner_text("#used-trials") == str(results["exclusions"]["kept"])
    decisions = console.inner_text("#decisions")
    for decision in results["decisions"].values():
        assert decision["outcome"] in decisions
    report = console.frame_locator("#report")
    report.locator("img").first.wait_for()
    assert report.locator("img").count() >= 1
    console.set_viewport_size({"width": 1280, "height": 1400})
    snap(console, "verdict")


def test_an_mturk_action_is_described_before_it_is_done(console, live_server, live_study, snap):  # noqa: F811
    console.click("a:has-text('Amazon Mechanical Turk')")
    console.fill("#create-hit input[name=assignments]", "20")
    console.check("#create-hit input[name=live]")
    console.click("#create-hit button")
    console.wait_for_selector("#plan")
    assert "Create a HIT on the LIVE marketplace (real workers, real money): 20 assignments at $3.00 ($60.00" in \
        console.inner_text("#plan")
    assert console.locator("input[name=confirm_live][required]").count() == 1
    snap(console, "platform")
    console.click("text=Cancel")
    console.wait_for_selector("#hits:has-text('None yet.')")
    assert not live_study.hits.exists()
