"""Simulated participants over real HTTP against the live server, with faults."""
import pytest
from django.core.management import call_command

from studyapp.importing import import_study
from studyapp.models import Participant, Trial
from tests.studyapp.conftest import COUNTS


@pytest.fixture
def live_study(transactional_db, tiny_manifest, settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    return import_study("load", tiny_manifest, COUNTS, platform="mturk")


def test_participants_with_faults_complete_with_one_answer_per_trial(live_server, live_study, capsys):
    call_command("simulate_participants", "load", "--n", "6", "--concurrency", "6", "--faults", "--seed", "4",
                 "--url", live_server.url, "--turing-rate", "0.3", "--match-rate", "0.9")
    out = capsys.readouterr().out
    assert "6 finished, 6 completed in the database (6 rows)" in out
    assert "completed participants with exactly one answer per trial: 6" in out
    assert " 500:" not in out and "latency answer" in out
    trials = Trial.objects.filter(participant__study=live_study)
    assert trials.count() == 6 * 7 and trials.filter(answered_at__isnull=True).count() == 0
    assert Participant.objects.filter(study=live_study, attention_failures=0).count() == 6
