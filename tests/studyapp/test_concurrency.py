"""Races, with real concurrent connections: one answer per trial, allocations that see each other."""
import json
import threading
from datetime import timedelta

import pytest
from django.db import connection
from django.test import Client
from django.utils import timezone

from studyapp import soundcheck
from studyapp.importing import import_study
from studyapp.models import Identity, Participant, Trial
from studyapp.refusals import NoSoundCheck
from tests.studyapp.conftest import COUNTS, Walker


@pytest.fixture
def race_study(transactional_db, tiny_manifest, settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    return import_study("race", tiny_manifest, COUNTS, platform="mturk")


def together(*jobs):
    """Runs the jobs in threads released at the same moment; returns their results."""
    barrier, results = threading.Barrier(len(jobs)), [None] * len(jobs)

    def run(k, job):
        try:
            barrier.wait()
            results[k] = job()
        finally:
            connection.close()

    threads = [threading.Thread(target=run, args=(k, job)) for k, job in enumerate(jobs)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    return results


def test_two_tabs_answering_the_same_trial_store_one_answer(race_study):
    walker = Walker(race_study, worker="TABS")
    trial = walker.start_first_trial()
    Trial.objects.filter(pk=trial.pk).update(started_at=timezone.now() - timedelta(seconds=5))
    url = f"/p/{walker.token}/trial/{trial.index}/answer"

    def answer(choice):
        return lambda: Client().post(url, json.dumps({"token": walker.token, "choice": choice}),
                                     content_type="application/json").status_code

    for _ in range(5):
        statuses = together(answer("A"), answer("B"), answer("A"))
        stored = Trial.objects.get(pk=trial.pk)
        assert stored.answered_at is not None and stored.chosen_side in ("left", "right")
        winner = "A" if stored.chosen_side == "left" else "B"
        expected = [200 if c == winner else 409 for c in ("A", "B", "A")]
        assert statuses == expected
    assert Trial.objects.filter(participant=walker.participant, answered_at__isnull=False).count() == 1


def test_two_workers_racing_for_the_last_allocations_get_consistent_ones(race_study):
    now = timezone.now()
    for round_ in range(4):
        Participant.objects.all().delete()
        enrolled = together(*[lambda k=k, round_=round_: Participant.objects.enroll(race_study, Identity(
            "mturk", worker_id=f"R{round_}-{k}", assignment_id=f"A{k}"), now) for k in range(2)])
        pairs = [set(Trial.objects.filter(participant=p, block="turing", stimulus__task="turing")
                     .values_list("stimulus__pair", flat=True)) for p in enrolled]
        # 4 task-1 pairs, 2 each: the second allocation saw the first, so nothing is shown twice.
        assert len(pairs[0]) == len(pairs[1]) == 2 and not pairs[0] & pairs[1]


def test_the_same_worker_arriving_twice_at_once_gets_one_participation(race_study):
    now = timezone.now()
    enrolled = together(*[lambda: Participant.objects.enroll(race_study, Identity("mturk", worker_id="TWICE",
                                                                        assignment_id="A1"), now)] * 3)
    assert len({p.pk for p in enrolled}) == 1
    assert Participant.objects.filter(worker_id="TWICE").count() == 1


def test_events_racing_with_answers_on_one_trial_are_all_kept(race_study):
    """4 concurrent answers and an events POST; the answer's events and the POST's both stay."""
    walker = Walker(race_study, worker="RACE")
    walker.enter()
    walker.consent()
    walker.start()
    for index in range(4):
        trial = walker.participant.current_trial()
        assert trial.index == index
        walker.page()
        walker.post_json(f"/p/{walker.token}/trial/{index}/start", {})
        Trial.objects.filter(pk=trial.pk).update(started_at=timezone.now() - timedelta(seconds=5))
        base = f"/p/{walker.token}/trial/{index}"

        def post(url, body):
            return lambda: Client().post(url, json.dumps({"token": walker.token, **body}),
                                         content_type="application/json")

        answers = [post(f"{base}/answer", {"choice": "A", "events": [{"type": "pause", "k": k}]})
                   for k in range(4)]
        responses = together(*answers, post(f"{base}/events", {"events": [{"type": "visibility"}]}))
        stored = Trial.objects.get(pk=trial.pk)
        answers = [e for e in stored.client_events if e["type"] == "pause"]
        assert len(answers) == 1, stored.client_events  # the winning answer's events, once
        # The events POST either came first (kept) or after the answer (refused: nothing lost silently).
        kept = any(e["type"] == "visibility" for e in stored.client_events)
        assert kept == (responses[4].status_code == 200), (responses[4].status_code, stored.client_events)
        assert sorted(r.status_code for r in responses[:4]) == [200, 200, 200, 200]


def test_tabs_fetching_one_clip_at_once_get_about_one_files_worth_in_all(race_study, settings):
    """The bytes a trial is sent are counted atomically, whoever asks at the same moment."""
    walker = Walker(race_study, worker="TABS")
    trial = walker.start_first_trial()
    url = f"/m/{trial.media_token}/clip.mp4"

    def fetch():
        response = Client().get(url)
        return b"".join(response.streaming_content) if response.status_code == 200 else b""

    received = together(*[fetch] * 4)
    size = (settings.MEDIA_ROOT / trial.stimulus.mp4).stat().st_size
    stored = Trial.objects.get(pk=trial.pk)
    assert sum(map(len, received)) == stored.media_bytes <= int(size * settings.MEDIA_ALLOWANCE)
    assert size in map(len, received)  # one tab got the whole clip


def test_parallel_undos_of_a_decline_restore_one_participation(race_study):
    walker = Walker(race_study, worker="UNDO")
    walker.enter()
    walker.consent(agree=False)
    url = f"/p/{walker.token}/undo-decline"
    statuses = together(*[lambda: Client().post(url).status_code for _ in range(6)])
    assert all(status in (302, 409) for status in statuses), statuses
    participant = walker.participant
    assert participant.status == Participant.CONSENTED
    assert participant.trials.count() == participant.trials_total > 0


def test_parallel_guesses_at_the_sound_check_count_as_one_attempt_each(race_study):
    walker = Walker(race_study, worker="GUESS")
    walker.enter()
    walker.consent()
    walker.post(f"/p/{walker.token}/instructions")
    for attempt in range(1, soundcheck.ATTEMPTS + 1):
        walker.page()  # draws this attempt's count
        guessers = [Participant.objects.get(worker_id="GUESS") for _ in range(5)]

        def guess(participant, heard):
            def job():
                try:
                    return participant.answer_sound_check(str(heard), timezone.now())
                except NoSoundCheck:
                    return None
            return job

        # Every count the audio can hold, guessed at once: only one guess may meet this attempt's tones.
        results = together(*[guess(p, heard) for p, heard in zip(guessers, range(soundcheck.FEWEST,
                                                                                soundcheck.MOST + 1))])
        stored = Participant.objects.get(worker_id="GUESS")
        assert sum(result is not None for result in results) == 1, results
        assert stored.sound_check_attempts == attempt
        if stored.sound_check_passed:
            break
