"""Races, with real concurrent connections: one answer per trial, allocations that see each other."""
import json
import threading
from datetime import timedelta

import pytest
from django.db import connection
from django.test import Client
from django.utils import timezone

from studyapp.importing import import_study
from studyapp.models import Identity, Participant, Trial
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
