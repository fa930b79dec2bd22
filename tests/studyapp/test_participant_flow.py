import re
from datetime import timedelta

import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.urls import reverse
from django.utils import timezone

from loadtest.listen import count_tones
from loadtest.pages import read_page
from studyapp.models import Participant, Trial
from tests.studyapp.conftest import Walker, attentive, inattentive


def test_mturk_preview_shows_the_description_and_creates_nothing(study, client):
    response = client.get("/s/demo/", {"assignmentId": "ASSIGNMENT_ID_NOT_AVAILABLE", "hitId": "H1"})
    assert response.status_code == 200
    html = response.content.decode()
    assert study.summary() in html and f"About {study.minutes()} minutes" in html and "{minutes}" not in html
    assert b"<video" not in response.content and b"consent" not in response.content.lower()
    assert Participant.objects.count() == 0


def test_it_asks_for_consent_before_anything_is_stored(walker):
    response = walker.enter()
    assert b"I agree to take part" in response.content
    assert Participant.objects.count() == 0


def test_declining_ends_politely_and_allocates_nothing(walker):
    walker.enter()
    walker.consent(agree=False)
    response = walker.page()
    assert b"You chose not to take part" in response.content
    assert walker.participant.status == "declined" and not walker.participant.trials.exists()


def test_an_attentive_participant_goes_from_consent_to_thank_you(walker):
    walker.enter()
    walker.consent()
    assert b"Instructions" in walker.page().content
    walker.start()
    participant = walker.participant
    blocks = list(participant.trials.order_by("index").values_list("block", flat=True))
    assert blocks == sorted(blocks, key=["training_turing", "training_match", "turing", "match"].index)
    assert len(blocks) == 7
    page = walker.run(attentive)
    assert b"Thank you!" in page.content and b"mturk/externalSubmit" in page.content
    participant.refresh_from_db()
    assert participant.status == "completed" and participant.attention_failures == 0
    assert participant.trials.filter(answered_at__isnull=True).count() == 0


def test_training_trials_are_marked_as_practice(walker):
    walker.enter()
    walker.consent()
    walker.start()
    assert b"Practice" in walker.page().content


def test_an_inattentive_participant_is_flagged_and_stopped(study):
    study.max_attention_failures = 1
    study.save()
    page = Walker(study, worker="W2").run(inattentive)
    participant = Participant.objects.get(worker_id="W2")
    assert participant.status == "flagged"
    assert b"The study has ended" in page.content
    failed = participant.trials.get(stimulus__task="attention")
    assert not participant.trials.filter(index__gt=failed.index, answered_at__isnull=False).exists()


def started_trial(walker):
    return walker.start_first_trial()


def test_an_answer_before_the_clip_has_played_is_refused(walker):
    walker.enter()
    walker.consent()
    walker.start()
    walker.page()
    unstarted = walker.answer(0, "A")
    assert unstarted.status_code == 409 and "not been started" in unstarted.json()["error"]
    trial = started_trial(walker)
    early = walker.answer(trial.index, "A")
    assert early.status_code == 425
    assert 0 < early.json()["retry_after_ms"] <= 1000
    assert Trial.objects.get(pk=trial.pk).answered_at is None


def test_a_repeated_answer_is_stored_once(walker):
    trial = started_trial(walker)
    Trial.objects.filter(pk=trial.pk).update(started_at=timezone.now() - timedelta(seconds=5))
    first, again = walker.answer(trial.index, "B"), walker.answer(trial.index, "B")
    assert first.status_code == again.status_code == 200 and first.json() == again.json()
    other = walker.answer(trial.index, "A")
    assert other.status_code == 409
    stored = Trial.objects.get(pk=trial.pk)
    assert stored.chosen_side == "right" and Trial.objects.filter(participant=stored.participant).count() == 7


@pytest.mark.parametrize("body, status, message", [
    ({"choice": "C"}, 400, "choice must be A or B"),
    ({"choice": "A", "token": "forged"}, 403, "does not match"),
])
def test_bad_answers_get_a_clear_4xx(walker, body, status, message):
    trial = started_trial(walker)
    Trial.objects.filter(pk=trial.pk).update(started_at=timezone.now() - timedelta(seconds=5))
    body = {"token": walker.token, **body}
    response = walker.post_json(f"/p/{walker.token}/trial/{trial.index}/answer", body)
    assert response.status_code == status and message in response.json()["error"]


def test_a_forged_token_is_refused(study, client):
    response = client.post("/p/not-a-token/trial/0/answer", "{}", content_type="application/json")
    assert response.status_code == 403
    assert client.get("/p/not-a-token/").status_code == 404


def test_a_clip_cannot_be_started_twice(walker):
    trial = started_trial(walker)
    again = walker.post_json(f"/p/{walker.token}/trial/{trial.index}/start", {})
    assert again.status_code == 409 and "already been started" in again.json()["error"]


def test_a_reload_after_playback_began_shows_the_same_trial_without_the_video(walker):
    trial = started_trial(walker)
    media = walker.media_urls(walker.page().content.decode())
    assert media == []  # the reloaded page has no video any more
    assert b"already been played" in walker.page().content
    stored = Trial.objects.get(pk=trial.pk)
    assert stored.media_closed and stored.interrupted
    assert walker.get(f"/m/{stored.media_token}/clip.mp4").status_code == 410
    Trial.objects.filter(pk=trial.pk).update(started_at=timezone.now() - timedelta(seconds=5))
    assert walker.answer(trial.index, "A").status_code == 200
    assert Trial.objects.get(pk=trial.pk).interrupted


def test_a_reload_after_the_clip_finished_answers_from_memory_without_interruption(walker):
    trial = started_trial(walker)
    Trial.objects.filter(pk=trial.pk).update(started_at=timezone.now() - timedelta(seconds=5))
    walker.page()
    stored = Trial.objects.get(pk=trial.pk)
    assert stored.media_closed and not stored.interrupted


def _participant_at(url):
    prefix = "/p/"
    assert url.startswith(prefix) and url.endswith("/"), url
    return Participant.from_token(url[len(prefix):-1])


def test_a_returning_worker_resumes_their_own_session(walker, study):
    walker.enter()
    walker.consent()
    own = Participant.from_token(walker.token)
    again = Walker(study, worker="W1", assignment="A1")  # the same assignment: their own session
    response = again.enter()
    # Tokens are signed with the time, so a second later the same participant's token reads differently.
    assert response.status_code == 302 and _participant_at(response.url) == own
    assert Participant.objects.count() == 1
    assert _participant_at(again.post("/s/demo/", {**again.params, "consent": "yes"}).url) == own
    assert Participant.objects.count() == 1
    other = Walker(study, worker="W1", assignment="A-other")  # knowing the worker id is not enough
    assert other.enter().status_code == 409
    assert other.post("/s/demo/", {**other.params, "consent": "yes"}).status_code == 409
    assert Participant.objects.count() == 1 and Participant.objects.get().assignment_id == "A1"


def test_prolific_participants_are_sent_back_after_the_last_save(study):
    study.platform = "prolific"
    study.prolific_completion_url = "https://app.prolific.com/submissions/complete?cc=C0DE"
    study.save()
    page = Walker(study, worker="P1", platform="prolific").run(attentive)
    assert b"https://app.prolific.com/submissions/complete?cc=C0DE" in page.content
    participant = Participant.objects.get(worker_id="P1")
    assert participant.status == "completed" and participant.session_id == "X1"


def test_a_pilot_link_gets_a_completion_code(study):
    study.platform = "pilot"
    study.save()
    walker = Walker(study, platform="pilot")
    page = walker.run(attentive)
    assert walker.participant.code and walker.participant.code.encode() in page.content  # their own, not the study's


def test_participant_pages_may_be_framed_by_mturk_only(walker):
    response = walker.enter()
    assert "frame-ancestors https://worker.mturk.com https://workersandbox.mturk.com https://www.mturk.com" in \
        response["Content-Security-Policy"]
    assert "X-Frame-Options" not in response
    assert "Set-Cookie" not in response
    assert walker.client.get("/admin/login/")["X-Frame-Options"] == "DENY"


def test_events_are_stored_with_the_trial(walker):
    trial = started_trial(walker)
    events = [{"type": "seek-attempt", "t": 1}, {"type": "visibility", "state": "hidden"}]
    walker.post_json(f"/p/{walker.token}/trial/{trial.index}/events", {"events": events, "ended": True})
    stored = Trial.objects.get(pk=trial.pk)
    # The client's 'ended' is kept as its claim; only the server's clock sets ended_at.
    assert stored.client_events[:2] == events and stored.client_events[2]["type"] == "ended-posted"
    assert stored.ended_at is None


def test_nothing_a_participant_receives_names_a_condition(study):
    walker = Walker(study, worker="W9")
    walker.run(attentive)
    binary = (b"ftyp", b"\x1a\x45\xdf\xa3", b"\xff\xd8\xff")  # MP4, WebM, the JPEG poster
    media = [body for body in walker.received if any(magic in body[:12] for magic in binary)]
    text = b"".join(chunk for chunk in walker.received if not any(chunk is m for m in media)).lower()
    text = re.sub(rb"'content-length': '\d+'", b"", text)  # a size, not a name
    assert text.count(b"<video") >= 7 and media
    keys = [s.key.encode() for s in study.stimuli.all()]
    # Whole words only: random tokens and request ids are hex and may hold "3821" by chance.
    for word in [b"ground_truth", b"gan", b"gruber", b"1845", b"3821", b"target", b"mismatch", b"pair-", *keys]:
        assert not re.search(rb"(?<![0-9a-z])" + re.escape(word) + rb"(?![0-9a-z])", text), word
    # Clips are binary, where short words occur by chance; their metadata must not name a condition either.
    for word in [b"ground_truth", b"gruber", b"mismatch", *keys]:
        assert not any(word in body.lower() for body in media), word


def test_each_step_of_a_trial_takes_few_queries(walker, django_assert_max_num_queries):
    """Under an MTurk batch these run hundreds of times a second; the ORM's work per query is most of their cost."""
    walker.enter()
    walker.consent()
    walker.start()
    # participant with study, current trial with stimulus and its place in its block, served_at
    with django_assert_max_num_queries(3):
        html = walker.page().content.decode()
    with django_assert_max_num_queries(2):
        assert walker.post_json(f"/p/{walker.token}/trial/0/start", {"token": walker.token}).status_code == 200
    with django_assert_max_num_queries(3):  # trial with stimulus; media_requested_at; the bytes sent (per chunk)
        walker.get([url for url in walker.media_urls(html) if url.endswith(".mp4")][0])
    with django_assert_max_num_queries(1):  # too early: refused before any lock is taken
        assert walker.answer(0, "A").status_code == 425
    Trial.objects.filter(participant=walker.participant, index=0).update(
        started_at=timezone.now() - timedelta(seconds=5))
    with django_assert_max_num_queries(5):  # trial; its row locked and read; the append; the savepoint and release
        events = walker.post_json(f"/p/{walker.token}/trial/0/events", {"token": walker.token, "ended": True,
                                                                          "events": [{"type": "ended"}]})
        assert events.status_code == 200
    # trial; its row and its participant's locked and read; trial and participant updates; the savepoint and release
    with django_assert_max_num_queries(6):
        assert walker.answer(0, "A").status_code == 200
    with django_assert_max_num_queries(1):  # an identical repeat
        assert walker.answer(0, "A").status_code == 200
    participant = walker.participant
    assert participant.trials_answered == 1 and participant.current_trial().index == 1


def selected_columns(queries):
    """How many columns the SELECTs among captured queries read, in all; a subquery or a function reads one."""
    count = 0
    for query in queries:
        sql = query["sql"]
        if not sql.startswith("SELECT"):
            continue
        while (flat := re.sub(r"\([^()]*\)", "\x00", sql)) != sql:  # innermost parentheses first
            sql = flat
        select = sql.split(" FROM ")[0]
        count += len(re.findall(r'"\."', select)) + select.count("\x00")
    return count


def test_each_page_of_the_path_reads_few_queries_and_columns(walker, django_assert_max_num_queries):
    """Every page reads the participant with their study, and the current trial with its stimulus, in a query each
    and only the columns the pages show or decide on (a study row has ~50): a field those queries leave out costs a
    query of its own wherever a page reads it, which the counts below catch."""
    walker.enter()
    walker.consent()
    visits = {}
    with CaptureQueriesContext(connection) as queries:
        with django_assert_max_num_queries(1):
            assert read_page(walker.page().content.decode()).kind == "instructions"
        visits["instructions"] = selected_columns(queries)
        with django_assert_max_num_queries(2):  # the participant; the status written
            walker.post(f"/p/{walker.token}/instructions")
    with django_assert_max_num_queries(2):  # the participant; the tones drawn
        page = read_page(walker.page().content.decode())
    assert page.kind == "soundcheck"
    with django_assert_max_num_queries(1):
        audio = walker.get(page.audio).content
    with django_assert_max_num_queries(5):  # the participant; its row locked, read and written; savepoint, release
        walker.post(page.action, {"count": count_tones(audio)})
    with CaptureQueriesContext(connection) as queries:
        with django_assert_max_num_queries(3):  # the participant; the current trial; the example's poster
            page = read_page(walker.page().content.decode())
        visits["block"] = selected_columns(queries)
    assert page.kind == "block"
    with django_assert_max_num_queries(3):  # the participant; the current trial; the block marked read
        walker.post(page.action, dict(page.fields))
    with CaptureQueriesContext(connection) as queries:
        with django_assert_max_num_queries(3):  # the participant; the current trial and its block's place; served_at
            assert read_page(walker.page().content.decode()).kind == "trial"
        visits["trial"] = selected_columns(queries)
    for index in range(len(walker.participant.trials.all())):
        walker.watch(index)
        assert walker.answer(index, "A").status_code == 200
    with CaptureQueriesContext(connection) as queries:
        with django_assert_max_num_queries(1):
            assert read_page(walker.page().content.decode()).kind == "done"
        visits["done"] = selected_columns(queries)
    # Whole rows would be 64 columns for the participant with their study (the manifest left out), 45 for the trial
    # with its stimulus; the current trial also reads its block's first index and size.
    assert visits == {"instructions": 43, "block": 43 + 20 + 2 + 1, "trial": 43 + 20 + 2, "done": 43}, visits


def test_each_page_names_itself_and_a_trial_page_carries_its_urls(walker):
    """What the load tester reads (loadtest.pages): the data-page markers and the URLs the trial page posts to."""
    assert read_page(walker.enter().content.decode()).kind == "consent"
    walker.consent()
    assert read_page(walker.page().content.decode()).kind == "instructions"
    walker.start()
    trial = walker.participant.current_trial()
    page = read_page(walker.page().content.decode())
    assert page.kind == "trial" and page.trial == trial.index
    assert page.answer == reverse("trial_answer", args=[walker.token, trial.index])
    assert page.start == reverse("trial_start", args=[walker.token, trial.index])
    assert page.events == reverse("trial_events", args=[walker.token, trial.index])
    assert page.clip == reverse("trial_media", args=[trial.media_token, "clip.mp4"])
    assert read_page(walker.run(attentive).content.decode()).kind == "done"


def test_a_flagged_participants_page_says_ended(study):
    study.max_attention_failures = 1
    study.save()
    assert read_page(Walker(study, worker="W9").run(inattentive).content.decode()).kind == "ended"


# The trial API follows the path: the pages before a trial come first.

def _start(walker, index=0):
    return walker.post_json(f"/p/{walker.token}/trial/{index}/start", {})


def test_a_trial_cannot_start_before_the_pages_that_come_first(walker):
    walker.enter()
    walker.consent()
    response = _start(walker)  # straight after consent
    assert response.status_code == 409 and "instructions" in response.json()["error"]
    walker.post(f"/p/{walker.token}/instructions")
    page = read_page(walker.page().content.decode())
    assert page.kind == "soundcheck"
    response = _start(walker)
    assert response.status_code == 409 and "sound check" in response.json()["error"]
    walker.pass_screens()  # the sound check, then the first block's screen
    trial = walker.participant.current_trial()
    assert _start(walker, trial.index).status_code == 200
    assert Trial.objects.get(pk=trial.pk).started_at is not None


def test_a_trial_of_a_new_block_cannot_start_before_its_screen(walker):
    walker.enter()
    walker.consent()
    walker.start()
    first = walker.participant.current_trial()
    following = walker.participant.trials.exclude(block=first.block).order_by("index").first()
    # Every trial of the first block answered, as the real path does.
    for trial in walker.participant.trials.filter(block=first.block).order_by("index"):
        walker.watch(trial.index)
        assert walker.answer(trial.index, "A").status_code == 200
    response = _start(walker, following.index)
    assert response.status_code == 409 and "screen" in response.json()["error"]
    assert Trial.objects.get(pk=following.pk).started_at is None
    assert read_page(walker.page().content.decode()).kind == "block"


def test_a_study_without_a_sound_check_needs_none_before_the_first_trial(walker, study):
    study.sound_check = False
    study.save()
    walker.enter()
    walker.consent()
    walker.post(f"/p/{walker.token}/instructions")
    page = walker.pass_screens()
    assert page.kind == "block"
    assert _start(walker, walker.participant.current_trial().index).status_code == 200


# Events are never lost: a batch sent again (its acknowledgement lost) is stored once, and the answer carries what
# was not acknowledged.

def test_a_batch_of_events_sent_again_is_stored_once(walker):
    trial = started_trial(walker)
    url = f"/p/{walker.token}/trial/{trial.index}/events"
    first = {"id": "batch-1", "events": [{"type": "play", "t": 1}, {"type": "stall", "ms": 40}]}
    for _ in range(3):
        response = walker.post_json(url, {"batches": [first], "ended": True})
        assert response.status_code == 200 and response.json()["stored"] == ["batch-1"]
    second = {"id": "batch-2", "events": [{"type": "ended", "t": 2}]}
    Trial.objects.filter(pk=trial.pk).update(started_at=timezone.now() - timedelta(seconds=5))
    response = walker.post_json(f"/p/{walker.token}/trial/{trial.index}/answer",
                                {"token": walker.token, "choice": "A", "batches": [first, second]})
    assert response.status_code == 200
    types = [e["type"] for e in Trial.objects.get(pk=trial.pk).client_events]
    assert types == ["play", "stall", "ended-posted", "ended"]


def test_a_batch_refused_as_too_early_goes_again_with_the_answer(walker):
    trial = started_trial(walker)
    url = f"/p/{walker.token}/trial/{trial.index}/answer"
    batch = {"id": "b-early", "events": [{"type": "visibility", "state": "hidden"}, {"type": "hidden", "ms": 900}]}
    Trial.objects.filter(pk=trial.pk).update(started_at=timezone.now())
    assert walker.post_json(url, {"token": walker.token, "choice": "A", "batches": [batch]}).status_code == 425
    Trial.objects.filter(pk=trial.pk).update(started_at=timezone.now() - timedelta(seconds=5))
    assert walker.post_json(url, {"token": walker.token, "choice": "A", "batches": [batch]}).status_code == 200
    assert Trial.objects.get(pk=trial.pk).client_events == batch["events"]


@pytest.mark.parametrize("batches", [
    "b1", [{"events": []}], [{"id": "", "events": []}], [{"id": "x" * 41, "events": []}], [{"id": "a b"}],
    [{"id": "b1", "events": "stall"}], [{"id": f"b{k}", "events": []} for k in range(51)],
])
def test_malformed_batches_are_refused(walker, batches):
    trial = started_trial(walker)
    response = walker.post_json(f"/p/{walker.token}/trial/{trial.index}/events", {"batches": batches})
    assert response.status_code == 400 and response.json()["error"]
    assert Trial.objects.get(pk=trial.pk).client_events == []
