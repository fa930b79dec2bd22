"""Hostile input over every participant endpoint: always a 4xx with a message, never a 500, nothing changed."""
import json

import pytest
from django.test import Client
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from studyapp.models import Participant, Trial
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
    trial = victim.participant.current_trial()
    before = snapshot()
    response = victim.client.post(f"/p/{victim.token}/trial/{trial.index}/{endpoint}", raw,
                                  content_type="application/json")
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
    from datetime import timedelta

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
