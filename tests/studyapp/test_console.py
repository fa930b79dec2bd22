"""The experimenter's console: preview and test runs, open / paused / closed, the design fixed once real
participants exist, links, and the live monitor's figures."""
from datetime import timedelta
from urllib.parse import parse_qs, urlsplit

import pytest
from django.contrib.admin.models import LogEntry
from django.contrib.auth.models import User
from django.test import Client
from django.utils import timezone

from studyapp import control, export, monitor
from studyapp.models import Participant, Study
from tests.studyapp.conftest import Walker, attentive


@pytest.fixture
def experimenter(db, client):
    client.force_login(User.objects.create_superuser("experimenter", password="pw"))
    return client


def previewer(study, experimenter):
    """A Walker entering through the console's preview link."""
    response = experimenter.post(f"/dashboard/{study.slug}/preview")
    assert response.status_code == 302 and response.url.startswith(f"/s/{study.slug}/?preview=")
    walker = Walker(study, platform="pilot")
    walker.params = {"preview": parse_qs(urlsplit(response.url).query)["preview"][0]}
    return walker


def test_console_actions_need_a_staff_login_and_a_post(study, client):
    for url in ("/dashboard/demo/preview", "/dashboard/demo/state", "/dashboard/demo/target",
                "/dashboard/demo/test-run"):
        response = client.post(url)
        assert response.status_code == 302 and "/admin/login/" in response.url
    client.force_login(User.objects.create_user("someone", password="pw"))  # logged in, but not staff
    assert client.get("/dashboard/demo/live.json").status_code == 302


def test_console_actions_refuse_a_post_without_its_csrf_token(study):
    guarded = Client(enforce_csrf_checks=True)
    guarded.force_login(User.objects.create_user("experimenter", password="pw", is_staff=True))
    for url in ("/dashboard/demo/preview", "/dashboard/demo/state", "/dashboard/demo/target",
                "/dashboard/demo/test-run"):
        assert guarded.post(url, {"state": "closed"}).status_code == 403
    assert Study.objects.get().state == "open"
    assert guarded.get("/dashboard/demo/preview").status_code == 405


def test_a_preview_walks_the_whole_path_of_an_mturk_study_as_a_test_run(study, experimenter):
    assert Walker(study, platform="pilot").enter().status_code == 400  # a plain link is refused
    walker = previewer(study, experimenter)
    assert 'name="preview"' in walker.enter().content.decode()  # carried through the consent form
    page = walker.run(attentive)
    assert "Thank you!" in page.content.decode()
    participant = walker.participant
    assert participant.is_test and participant.status == "completed" and participant.platform == "pilot"
    assert participant.trials.filter(answered_at__isnull=True).count() == 0
    assert participant.sound_check_passed  # the real rules: the sound check, the block screens, watch-once
    assert not list(export.response_rows(study)) and not list(export.participant_rows(study))
    assert len(list(export.response_rows(study, include_test=True))) == participant.trials_total
    assert study.pair_counts(timezone.now()) == {}
    live = experimenter.get("/dashboard/demo/live.json").json()
    assert live["participants"] == 0 and live["completed"] == 0 and live["test_runs"] == 1
    assert all(s["answered"] == 0 for s in live["per_system"])
    assert [p["test"] for p in live["people"]] == [True]
    response = experimenter.get("/dashboard/demo/responses.csv")
    assert response.content.count(b"\n") == 1  # the header only
    with_tests = experimenter.get("/dashboard/demo/responses.csv?include_test=1")
    assert with_tests.content.count(b"\n") == 1 + participant.trials_total
    assert "with-test-runs" in with_tests["Content-Disposition"]


def test_a_forged_or_foreign_preview_ticket_is_a_plain_link(study, experimenter):
    other = Study.objects.create(slug="other", platform="mturk")
    ticket = parse_qs(urlsplit(experimenter.post("/dashboard/other/preview").url).query)["preview"][0]
    for forged in (ticket, ticket[:-2] + "xx"):
        walker = Walker(study, platform="pilot")
        walker.params = {"preview": forged}
        assert walker.enter().status_code == 400
    assert other.participants.count() == 0


def test_a_participant_marked_as_a_test_run_leaves_the_counts_and_the_allocation(study, experimenter):
    walker = Walker(study)
    walker.run(attentive)
    participant = walker.participant
    assert study.pair_counts(timezone.now())
    response = experimenter.post("/dashboard/demo/test-run", {"participant": participant.pk, "test": "yes"})
    assert response.status_code == 302
    participant.refresh_from_db()
    assert participant.is_test and study.pair_counts(timezone.now()) == {}
    assert not list(export.participant_rows(study))
    assert LogEntry.objects.get(object_id=str(participant.pk)).change_message == "Marked as a test run."
    experimenter.post("/dashboard/demo/test-run", {"participant": participant.pk, "test": "no"})
    participant.refresh_from_db()
    assert not participant.is_test and len(list(export.participant_rows(study))) == 1
    assert experimenter.post("/dashboard/demo/test-run", {"participant": "x"}).status_code == 404


def test_a_paused_study_turns_newcomers_away_while_those_inside_finish(study, experimenter):
    inside = Walker(study, worker="W1", assignment="A1")
    inside.enter()
    inside.consent()
    experimenter.post("/dashboard/demo/state", {"state": "paused"})
    assert Study.objects.get().state == "paused"
    newcomer = Walker(study, worker="W2", assignment="A2")
    page = newcomer.enter()
    assert page.status_code == 200 and "not open right now" in page.content.decode()
    assert 'data-page="paused"' in page.content.decode()
    assert newcomer.post(f"/s/{study.slug}/", {**newcomer.params, "consent": "yes"}).status_code == 200
    assert not Participant.objects.filter(worker_id="W2").exists()
    assert inside.enter().status_code == 302  # a returning participant is sent back to their own page
    inside.start()
    for trial in inside.participant.trials.order_by("index"):
        inside.watch(trial.index)
        assert inside.answer(trial.index, attentive(trial)).status_code == 200
    assert inside.participant.status == "completed"
    experimenter.post("/dashboard/demo/state", {"state": "closed"})
    assert "This study is closed" in newcomer.enter().content.decode()
    assert previewer(Study.objects.get(), experimenter).enter().status_code == 200  # the preview still enters
    experimenter.post("/dashboard/demo/state", {"state": "sideways"})
    assert Study.objects.get().state == "closed"
    assert [e.change_message for e in LogEntry.objects.order_by("pk")] == ["Set the state to paused.",
                                                                           "Set the state to closed."]


def _admin_form(experimenter, study, **changes):
    """The admin's change form for the study as it stands, with ``changes``, posted."""
    data = {}
    for field in Study._meta.fields:
        if field.name in ("id", "created_at", "manifest"):
            continue
        value = getattr(study, field.name)
        data[field.name] = "on" if value is True else "" if value in (None, False) else value
    data["manifest"] = "{}"
    data.update(changes)
    return experimenter.post(f"/admin/studyapp/study/{study.pk}/change/", {k: v for k, v in data.items() if v != ""})


def test_the_design_is_fixed_once_real_participants_exist_and_the_texts_stay_editable(study, experimenter):
    Walker(study).run(attentive)
    response = _admin_form(experimenter, study, turing=99, slug="renamed", title="A new title")
    assert response.status_code == 200  # the form again, with the reasons
    page = response.content.decode()
    assert page.count("1 real participant has taken part") == 2  # on turing and on slug
    assert experimenter.get("/dashboard/demo/live.json").json()["design"].startswith(
        "Design fixed: 1 real participant has taken part")
    study.refresh_from_db()
    assert study.turing == 2 and study.slug == "demo" and study.title != "A new title"
    assert _admin_form(experimenter, study, title="A new title").status_code == 302
    study.refresh_from_db()
    assert study.title == "A new title"
    stimulus = study.stimuli.first()
    assert experimenter.post(f"/admin/studyapp/stimulus/{stimulus.pk}/change/", {"pair": "x"}).status_code == 403


def test_counts_are_checked_as_create_study_checks_them_while_the_design_may_change(study, experimenter):
    walker = previewer(study, experimenter)
    walker.run(attentive)  # a test run does not fix the design
    page = _admin_form(experimenter, study, turing=99).content.decode()
    assert "--turing 99 needs 99 pairs, but the manifest has 4 turing pairs" in page
    assert _admin_form(experimenter, study, turing=3).status_code == 302
    assert Study.objects.get().turing == 3
    assert control.refused_edits(study, ["attention"], {**study.counts(), "attention": -1})[0].reason == \
        "counts must not be negative (--attention)"


def test_participant_records_are_read_only_in_the_admin_except_the_test_run_flag(study, experimenter):
    walker = Walker(study)
    walker.run(attentive)
    participant = walker.participant
    url = f"/admin/studyapp/participant/{participant.pk}/change/"
    page = experimenter.get(url).content.decode()
    assert 'name="is_test"' in page and 'name="status"' not in page and 'name="completion_code"' not in page
    response = experimenter.post(url, {"is_test": "on", "status": "consented", "completion_code": "FORGED",
                                       "trials-TOTAL_FORMS": "0", "trials-INITIAL_FORMS": "0"})
    assert response.status_code == 302
    participant.refresh_from_db()
    assert participant.is_test and participant.status == "completed" and participant.completion_code != "FORGED"
    assert experimenter.get(f"/admin/studyapp/participant/{participant.pk}/delete/").status_code == 200
    participant.is_test = False
    participant.save()
    assert experimenter.get(f"/admin/studyapp/participant/{participant.pk}/delete/").status_code == 403


def test_links_come_from_site_url_or_else_from_the_request(study, experimenter, settings):
    settings.SITE_URL, settings.ALLOWED_HOSTS, settings.DEBUG = "", ["study.example.org"], True
    page = experimenter.get("/dashboard/demo/", HTTP_HOST="study.example.org").content.decode()
    assert "http://study.example.org/s/demo/" in page and "SITE_URL is not set" not in page  # DEBUG is on
    settings.DEBUG = False
    page = experimenter.get("/dashboard/demo/", HTTP_HOST="study.example.org", secure=True).content.decode()
    assert "https://study.example.org/s/demo/" in page and "SITE_URL is not set" in page
    settings.SITE_URL = "https://public.example.org"
    page = experimenter.get("/dashboard/", HTTP_HOST="study.example.org", secure=True).content.decode()
    assert "https://public.example.org/s/demo/" in page and "SITE_URL is not set" not in page


def test_the_target_is_set_from_the_console(study, experimenter):
    experimenter.post("/dashboard/demo/target", {"target": "100"})
    assert Study.objects.get().target_participants == 100
    experimenter.post("/dashboard/demo/target", {"target": "-3"})
    assert Study.objects.get().target_participants == 100
    assert experimenter.get("/dashboard/demo/live.json").json()["target"] == 100


def test_the_live_figures_count_answers_per_system_sides_and_each_participant(study, experimenter):
    Walker(study, worker="W1", assignment="A1").run(attentive)
    dropped = Walker(study, worker="W2", assignment="A2")
    dropped.enter()
    dropped.consent()
    Participant.objects.filter(worker_id="W2").update(last_seen_at=timezone.now() - timedelta(hours=2))
    Walker(study, worker="W3", assignment="A3").enter()
    Walker(study, worker="W3", assignment="A3").consent(agree=False)
    live = experimenter.get("/dashboard/demo/live.json").json()
    assert live["statuses"] == {"consented": 1, "started": 0, "completed": 1, "submitted": 0, "flagged": 0,
                                "declined": 1}
    assert live["completed"] == 1 and live["active"] == 0 and len(live["completed_over_time"]) == 1
    assert live["completion_minutes"]["median"] is not None and live["completion_minutes"]["q1"] is None
    finished = Participant.objects.get(worker_id="W1")
    tested = finished.trials.filter(block__in=("turing", "match")).exclude(stimulus__task="attention")
    assert sum(s["answered"] for s in live["per_system"]) == tested.count()
    assert sum(s["abandoned"] for s in live["per_system"]) == tested.count()  # W2's, allocated the same counts
    assert sum(s["pending"] for s in live["per_system"]) == 0
    answered = {b["block"]: b["answered"] for b in live["side_balance"]}
    assert sum(answered.values()) == finished.trials_total
    people = {p["pseudonym"]: p for p in live["people"]}
    row = people[finished.pseudonym]
    assert row["stopped"] == "" and row["answered"] == row["trials"] == finished.trials_total
    assert row["speeder"]  # the walker answers the moment the clip ends
    assert row["median_response_ms"] < 200 and row["left_share"] == 1.0  # always A: the left
    assert not row["one_sided"]  # too few test trials for the side rule
    assert people[Participant.objects.get(worker_id="W2").pseudonym]["stopped"] == "dropped"
    assert people[Participant.objects.get(worker_id="W3").pseudonym]["stopped"] == "declined"


def test_why_stopped_and_the_device_say_what_happened():
    now = timezone.now()
    flagged = Participant(status="flagged", sound_check_passed=False, last_seen_at=now)
    assert monitor.why_stopped(flagged, now) == "sound check"
    flagged.sound_check_passed = True
    assert monitor.why_stopped(flagged, now) == "attention"
    assert monitor.why_stopped(Participant(status="started", last_seen_at=now), now) == ""
    iphone = "Mozilla/5.0 (iPhone; CPU iPhone OS 17_0 like Mac OS X) AppleWebKit/605.1.15 Mobile/15E148 Safari/604.1"
    assert monitor.device(iphone) == "phone, Safari"
    assert monitor.device("Mozilla/5.0 (X11; Linux x86_64) Chrome/120.0 Safari/537.36") == "computer, Chrome"
    assert monitor.device("") == "unknown"


def test_the_monitor_flags_by_the_rules_the_study_declares(study, experimenter):
    Walker(study, worker="W1", assignment="A1").run(attentive)
    row = monitor.participant_rows(study, timezone.now())[0]
    assert row.speeder  # the walker answers the moment the clip ends: under the default 200 ms
    study.min_median_response_ms = None
    study.save()
    assert not monitor.participant_rows(study, timezone.now())[0].speeder
    assert "not flagged (the study declares no response-time rule)" in monitor.validity_note(study)
    study.min_median_response_ms, study.keep_uninformative = 200, True
    study.save()
    assert not monitor.participant_rows(study, timezone.now())[0].speeder
    assert "not flagged" in experimenter.get("/dashboard/demo/").content.decode()


def test_a_costly_snapshot_is_reused_so_watching_takes_a_bounded_share_of_a_core(study, monkeypatch):
    Walker(study, worker="W1", assignment="A1").run(attentive)
    first = monitor.live(study, timezone.now())
    Walker(study, worker="W2", assignment="A2").run(attentive)
    monkeypatch.setattr(monitor, "CPU_SHARE", 1e-9)  # any snapshot now counts as costly
    fresh = monitor.live(study, timezone.now())
    assert fresh is not first and fresh["completed"] == 2  # the last one, cheap to make, was already stale
    Walker(study, worker="W3", assignment="A3").run(attentive)
    assert monitor.live(study, timezone.now()) is fresh  # reused: recomputing would exceed the share
    monkeypatch.setattr(monitor, "_last", {})
    assert monitor.live(study, timezone.now())["completed"] == 3
