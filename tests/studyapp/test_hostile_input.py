"""Hostile input over every participant endpoint: always a 4xx with a message, never a 500, nothing changed."""
import io
import json
import logging
from datetime import timedelta

import pytest
from django.core.management import call_command
from django.test import Client
from django.utils import timezone
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from studyapp import export
from studyapp.models import MAX_EVENTS, Participant, Stimulus, Trial
from studyapp.requestlog import RequestIdFilter
from tests.studyapp.conftest import Walker

HYPOTHESIS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
JSON = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=20),
                    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children,
                                                                                        max_size=4), max_leaves=12)
ENDPOINTS = ["start", "events", "answer"]


@pytest.fixture
def victim(study):
    """A participant part-way through, whose stored data must not move."""
    walker = Walker(study, worker="VICTIM")
    walker.enter()
    walker.consent()
    walker.start()
    walker.page()
    return walker


def snapshot():
    return (list(Trial.objects.order_by("pk").values_list("started_at", "answered_at", "chosen_side", "media_closed",
                                                          "client_events")),
            list(Participant.objects.order_by("pk").values_list("status", "attention_failures")))


def post_raw(victim, endpoint, raw):
    """A raw body posted to an endpoint of the victim's current trial, as a hostile client sends it."""
    trial = victim.participant.current_trial()
    return victim.client.post(f"/p/{victim.token}/trial/{trial.index}/{endpoint}", raw,
                              content_type="application/json")


def check(response):
    assert 400 <= response.status_code < 500, (response.status_code, response.content[:200])
    if response["Content-Type"].startswith("application/json"):
        assert json.loads(response.content)["error"]


@HYPOTHESIS
@given(token=st.text(min_size=1, max_size=80).filter(lambda t: "/" not in t and "?" not in t and "#" not in t),
       index=st.integers(0, 10 ** 6), endpoint=st.sampled_from(ENDPOINTS), body=JSON)
def test_forged_tokens_are_refused(victim, token, index, endpoint, body):
    before = snapshot()
    check(Client().post(f"/p/{token}/trial/{index}/{endpoint}", json.dumps(body), content_type="application/json"))
    assert snapshot() == before


@HYPOTHESIS
@given(body=JSON, endpoint=st.sampled_from(ENDPOINTS), offset=st.integers(0, 8))
def test_another_participants_token_cannot_touch_this_participants_trials(study, victim, body, endpoint, offset):
    other = Walker(study, worker="OTHER")
    other.enter()
    other.consent()
    mine = list(Trial.objects.filter(participant__worker_id="VICTIM").order_by("pk").values_list(
        "started_at", "answered_at", "chosen_side", "client_events"))
    # A token only ever reaches its own participant's trials, whatever index is asked for.
    Client().post(f"/p/{other.token}/trial/{offset}/{endpoint}", json.dumps(body), content_type="application/json")
    assert list(Trial.objects.filter(participant__worker_id="VICTIM").order_by("pk").values_list(
        "started_at", "answered_at", "chosen_side", "client_events")) == mine


@HYPOTHESIS
@given(choice=st.one_of(st.text(max_size=5), st.integers(), st.none(), st.lists(st.text(max_size=2))))
def test_choices_other_than_a_or_b_are_refused(victim, choice):
    trial = victim.participant.current_trial()
    Trial.objects.filter(pk=trial.pk).update(started_at=trial.served_at)
    before = snapshot()
    response = victim.post_json(f"/p/{victim.token}/trial/{trial.index}/answer", {"token": victim.token,
                                                                                  "choice": choice})
    if choice in ("A", "B"):
        return
    check(response)
    assert snapshot() == before


@HYPOTHESIS
@given(raw=st.binary(max_size=300), endpoint=st.sampled_from(ENDPOINTS))
def test_malformed_bodies_are_refused(victim, raw, endpoint):
    before = snapshot()
    response = post_raw(victim, endpoint, raw)
    try:
        body = json.loads(raw) if raw else {}  # the server reads an empty body as {}
    except ValueError:
        body = None
    if isinstance(body, dict) and endpoint in ("start", "events") and isinstance(body.get("events", []), list):
        return  # a well-formed request of the participant's own: allowed to record
    check(response)
    if endpoint == "answer":
        assert snapshot()[0][0][1:3] == before[0][0][1:3]


def test_an_oversized_body_is_refused(victim):
    trial = victim.participant.current_trial()
    response = victim.post_json(f"/p/{victim.token}/trial/{trial.index}/events", {"events": ["x" * 100_000]})
    check(response)
    assert response.status_code == 413


@pytest.mark.parametrize("method", ["get", "put", "delete", "patch"])
def test_wrong_methods_are_refused(victim, method):
    trial = victim.participant.current_trial()
    for endpoint in ENDPOINTS:
        response = getattr(victim.client, method)(f"/p/{victim.token}/trial/{trial.index}/{endpoint}")
        assert response.status_code == 405


def test_an_expired_token_is_refused(victim, settings):
    settings.PARTICIPANT_TOKEN_MAX_AGE = -1
    trial = Trial.objects.filter(participant__worker_id="VICTIM").first()
    response = Client().post(f"/p/{victim.token}/trial/{trial.index}/answer", json.dumps({"choice": "A"}),
                             content_type="application/json")
    check(response)
    assert response.status_code == 403


def test_a_replayed_answer_changes_nothing(victim):
    trial = victim.participant.current_trial()
    victim.post_json(f"/p/{victim.token}/trial/{trial.index}/start", {})
    started_at = Trial.objects.get(pk=trial.pk).started_at
    Trial.objects.filter(pk=trial.pk).update(started_at=started_at - timedelta(seconds=9))
    assert victim.answer(trial.index, "A").status_code == 200
    before = snapshot()
    for _ in range(3):
        assert victim.answer(trial.index, "A").status_code == 200
        check(victim.answer(trial.index, "B"))
    assert snapshot() == before


# Only the server's clock decides.

def test_a_forged_ended_event_changes_nothing_the_server_records(walker, study):
    walker.enter()
    walker.consent()
    walker.start()
    trial = walker.participant.current_trial()
    Stimulus.objects.filter(pk=trial.stimulus_id).update(duration_s=2.0)
    walker.page()
    walker.post_json(f"/p/{walker.token}/trial/{trial.index}/start", {})
    started = timezone.now() - timedelta(seconds=0.3)  # 0.3 s into a 2-s clip
    Trial.objects.filter(pk=trial.pk).update(started_at=started)
    walker.post_json(f"/p/{walker.token}/trial/{trial.index}/events", {"ended": True, "events": [{"type": "ended"}]})
    walker.page()  # the reload
    stored = Trial.objects.get(pk=trial.pk)
    assert stored.interrupted and stored.media_closed
    assert stored.ended_at - started < timedelta(seconds=1)  # the reload's time, not the clip's end or a claim
    assert [e["type"] for e in stored.client_events] == ["ended", "ended-posted"]


def test_the_response_time_counts_from_the_clips_end_on_the_servers_clock(walker, study, tmp_path):
    walker.enter()
    walker.consent()
    walker.start()
    trial = walker.participant.current_trial()
    walker.page()
    walker.post_json(f"/p/{walker.token}/trial/{trial.index}/start", {})
    walker.post_json(f"/p/{walker.token}/trial/{trial.index}/events", {"ended": True, "events": []})  # at once
    started = timezone.now() - timedelta(seconds=trial.stimulus.duration_s + 2)
    Trial.objects.filter(pk=trial.pk).update(started_at=started)
    assert walker.answer(trial.index, "A").status_code == 200
    stored = Trial.objects.get(pk=trial.pk)
    assert not stored.interrupted
    assert stored.ended_at == started + timedelta(seconds=trial.stimulus.duration_s)
    row = next(r for r in export.response_rows(study) if r["trial_index"] == trial.index)
    assert 1900 <= row["response_ms"] <= 4000


# Client events are bounded.

def test_events_for_an_answered_trial_are_refused(victim):
    trial = victim.participant.current_trial()
    victim.post_json(f"/p/{victim.token}/trial/{trial.index}/start", {})
    Trial.objects.filter(pk=trial.pk).update(started_at=timezone.now() - timedelta(seconds=9))
    assert victim.answer(trial.index, "A").status_code == 200
    before = snapshot()
    response = victim.post_json(f"/p/{victim.token}/trial/{trial.index}/events", {"events": [{"type": "pause"}]})
    check(response)
    assert response.status_code == 409 and snapshot() == before


def test_a_trial_keeps_a_bounded_number_of_events(victim):
    trial = victim.participant.current_trial()
    url = f"/p/{victim.token}/trial/{trial.index}/events"
    batch = [{"type": "pause", "t": k} for k in range(100)]
    statuses = [victim.post_json(url, {"events": batch}).status_code for _ in range(MAX_EVENTS // 100 + 2)]
    assert statuses.count(200) == MAX_EVENTS // 100 and set(statuses[MAX_EVENTS // 100:]) == {413}
    assert len(Trial.objects.get(pk=trial.pk).client_events) == MAX_EVENTS


def test_large_requests_and_large_events_are_refused(victim):
    trial = victim.participant.current_trial()
    url = f"/p/{victim.token}/trial/{trial.index}/events"
    assert victim.post_json(url, {"events": [{"type": "x" * 20}] * 700}).status_code == 413  # 19 KB
    assert victim.post_json(url, {"events": [{"type": "x" * 600}]}).status_code == 413
    assert Trial.objects.get(pk=trial.pk).client_events == []


# What a database cannot store, or a parser walk, is a 400 with a message.

@pytest.mark.parametrize("endpoint", ENDPOINTS)
def test_deeply_nested_json_is_refused(victim, endpoint):
    before = snapshot()
    for depth in (1000, 50, 9):
        raw = '{"events": [' + "[" * depth + "]" * depth + '], "token": "' + victim.token + '"}'
        response = post_raw(victim, endpoint, raw)
        check(response)
        assert response.status_code == 400 and b"nested" in response.content
    assert snapshot() == before


@pytest.mark.parametrize("endpoint", ENDPOINTS)
@pytest.mark.parametrize("raw", ['{"choice": "A\\u0000", "events": [{"type": "a\\u0000b"}]}',
                                 '{"events": [{"\\u0000": 1}]}', '{"events": [{"type": "\\ud800"}]}'])
def test_nul_characters_and_lone_surrogates_in_a_body_are_refused(victim, endpoint, raw):
    before = snapshot()
    response = post_raw(victim, endpoint, raw)
    check(response)
    assert response.status_code == 400 and snapshot() == before


@pytest.mark.parametrize("field, value", [
    ("workerId", "W" * 101), ("assignmentId", "A" * 101), ("hitId", "H" * 101),
    ("turkSubmitTo", "https://www.mturk.com/" + "x" * 200), ("workerId", "W\x00"), ("assignmentId", "A\x00B"),
    ("hitId", "\x00")])
def test_over_long_or_nul_platform_parameters_are_refused(study, field, value):
    walker = Walker(study, worker="LONG")
    walker.params[field] = value
    for response in (walker.enter(), walker.post(f"/s/{study.slug}/", {**walker.params, "consent": "yes"})):
        assert response.status_code == 400, response.status_code
        assert b"must" in response.content
    assert not Participant.objects.exists()


def test_a_nul_in_a_prolific_parameter_or_a_media_token_is_refused(study):
    study.platform = "prolific"
    study.save()
    walker = Walker(study, worker="P\x00", platform="prolific")
    assert walker.enter().status_code == 400
    assert Client().get("/m/abc%00def/clip.mp4").status_code == 404
    assert Client().get("/p/abc%00def/").status_code == 404
    assert not Participant.objects.exists()


def test_a_nul_in_the_user_agent_is_dropped(study):
    walker = Walker(study, worker="UA")
    walker.client = Client(HTTP_USER_AGENT="Mozilla\x00/5.0")
    walker.run()
    assert Participant.objects.get().user_agent == "Mozilla/5.0"


def test_every_500_and_every_refusal_reaches_stderr_with_the_request_id(victim, settings, monkeypatch):
    settings.DEBUG = False
    stream = io.StringIO()
    handlers = [h for name in ("django.request", "studyapp") for h in logging.getLogger(name).handlers
                if any(isinstance(f, RequestIdFilter) for f in h.filters)]
    assert len(handlers) == 2 and all(type(h) is logging.StreamHandler for h in handlers)  # whatever DEBUG says
    for handler in handlers:
        monkeypatch.setattr(handler, "stream", stream)
    trial = victim.participant.current_trial()
    refused = victim.client.post(f"/p/{victim.token}/trial/{trial.index}/answer", json.dumps(
        {"token": victim.token, "choice": "A"}), content_type="application/json", HTTP_X_REQUEST_ID="req-refused-1")
    assert refused.status_code == 409 and refused["X-Request-ID"] == "req-refused-1"

    def broken(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr(Participant, "from_token", broken)
    crashing = Client(raise_request_exception=False)
    response = crashing.get(f"/p/{victim.token}/", HTTP_X_REQUEST_ID="req-crash-2")
    assert response.status_code == 500
    logged = stream.getvalue()
    refusal = next(line for line in logged.splitlines() if "[req-refused-1]" in line)
    assert " studyapp: refused trial_answer of trial 0" in refusal and "NotStarted" in refusal
    assert victim.token not in refusal  # a participant's token is a credential
    assert "[req-crash-2] django.request" in logged and "RuntimeError: a bug" in logged and "Traceback" in logged


# The fuzz: deep JSON, over-long identifiers, NUL and other control characters.

IDENTIFIER = st.text(st.characters(exclude_categories=("Cs",)), max_size=260) | st.sampled_from(
    ["W\x00", "\x00", "A" * 101, "https://www.mturk.com", "https://www.mturk.com/" + "x" * 190, "x\r\ny"])


@HYPOTHESIS
@given(depth=st.integers(9, 2500), opener=st.sampled_from(["[", '{"":']), endpoint=st.sampled_from(ENDPOINTS))
def test_deep_json_is_always_a_400(victim, depth, opener, endpoint):
    closer = "]" if opener == "[" else "}"
    raw = '{"events": [], "x": ' + opener * depth + "1" + closer * depth + "}"
    before = snapshot()
    response = post_raw(victim, endpoint, raw)
    check(response)
    assert response.status_code == 400 and snapshot() == before


@HYPOTHESIS
@given(worker=IDENTIFIER, assignment=IDENTIFIER, hit=IDENTIFIER, submit_to=IDENTIFIER, method=st.sampled_from(
    ["get", "post"]))
def test_any_platform_parameters_are_stored_or_refused_with_a_400(study, worker, assignment, hit, submit_to, method):
    params = {"workerId": worker, "assignmentId": assignment, "hitId": hit, "turkSubmitTo": submit_to,
              "consent": "yes"}
    before = Participant.objects.count()
    response = getattr(Client(), method)(f"/s/{study.slug}/", params)
    assert response.status_code < 500, response.status_code
    fields = {"worker_id": worker, "assignment_id": assignment, "hit_id": hit, "turk_submit_to": submit_to}
    storable = all(len(v) <= (200 if k == "turk_submit_to" else 100) and not any(ord(c) < 32 or ord(c) == 127
                                                                                 for c in v)
                   for k, v in fields.items())
    storable = storable and (not submit_to or submit_to.rstrip("/") in ("https://www.mturk.com",
                                                                        "https://workersandbox.mturk.com"))
    if not storable and (worker or assignment) and assignment != "ASSIGNMENT_ID_NOT_AVAILABLE" and worker:
        assert response.status_code == 400 and Participant.objects.count() == before


# Events are checked on the way in: a known type, finite numbers, bounded fields.

@pytest.mark.parametrize("event", [
    {"type": ["stall"]}, {"type": {"stall": 1}}, {"type": "no-such-type"}, {"t": 1}, "stall", None, 3,
    {"type": "stall", "ms": [1]}, {"type": "stall", "ms": {"x": 1}}, {"type": "stall", "note": "x" * 101},
    {"type": "stall", "k" * 21: 1}, {"type": "stall", **{f"f{k}": k for k in range(12)}},
])
def test_events_that_the_page_never_sends_are_refused(victim, event):
    trial = victim.participant.current_trial()
    before = snapshot()
    for endpoint, body in (("events", {"events": [event]}),
                           ("events", {"batches": [{"id": "b1", "events": [event]}]}),
                           ("answer", {"token": victim.token, "choice": "A", "events": [event]})):
        response = victim.post_json(f"/p/{victim.token}/trial/{trial.index}/{endpoint}", body)
        check(response)
        assert response.status_code == 400, (endpoint, event)
    assert snapshot() == before


@pytest.mark.parametrize("number", ["NaN", "Infinity", "-Infinity", "1e999", "-1e999"])
@pytest.mark.parametrize("endpoint", ["events", "answer"])
def test_numbers_no_database_can_store_are_refused(victim, number, endpoint):
    trial = victim.participant.current_trial()
    victim.post_json(f"/p/{victim.token}/trial/{trial.index}/start", {})
    Trial.objects.filter(pk=trial.pk).update(started_at=timezone.now() - timedelta(seconds=9))
    before = snapshot()
    raw = f'{{"token": "{victim.token}", "choice": "A", "events": [{{"type": "stall", "ms": {number}}}]}}'
    response = post_raw(victim, endpoint, raw)
    check(response)
    assert response.status_code == 400
    assert snapshot() == before
    raw = f'{{"token": "{victim.token}", "choice": "A", "extra": {number}}}'
    check(post_raw(victim, endpoint, raw))


def test_an_export_reads_events_stored_before_they_were_checked(victim, study, tmp_path):
    trial = victim.participant.current_trial()
    victim.post_json(f"/p/{victim.token}/trial/{trial.index}/start", {})
    Trial.objects.filter(pk=trial.pk).update(started_at=timezone.now() - timedelta(seconds=9))
    assert victim.answer(trial.index, "A").status_code == 200
    Trial.objects.filter(pk=trial.pk).update(client_events=[{"type": ["stall"]}, {"type": "stall", "ms": 5}])
    call_command("export_responses", study.slug, "--out", str(tmp_path / "responses.csv"))
    assert len((tmp_path / "responses.csv").read_text().splitlines()) == 2  # the header and the answered trial
